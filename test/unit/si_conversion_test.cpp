// SI <-> API units, floors, saturation, non-finite input, the drive packet. No roscore.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "servosila_engineer/protocol/si_conversion.h"

using namespace servosila_engineer::protocol;

TEST(SiConversion, PaperScales)
{
  SpeedScaling s;
  const DriveUnits u = toDriveUnits(0.3, 0.5, s);
  EXPECT_EQ(u.linear, 21607);  // 0.3 * 72021.73913 = 21606.52
  EXPECT_EQ(u.angular, 12000);
  EXPECT_FALSE(u.floored);
  EXPECT_FALSE(u.saturated);
  EXPECT_FALSE(u.non_finite);
  // Table 4: 24000 units -> 0.3333 m/s.
  EXPECT_NEAR(linearSpeedOf(24000, s), 0.3333, 1e-4);
  EXPECT_NEAR(angularSpeedOf(20000, s), 0.8333, 1e-4);
}

TEST(SiConversion, ZeroStaysZero)
{
  const DriveUnits u = toDriveUnits(0.0, -0.0, SpeedScaling{});
  EXPECT_EQ(u.linear, 0);
  EXPECT_EQ(u.angular, 0);
  EXPECT_TRUE(u.isStop());
  EXPECT_FALSE(u.floored);
}

TEST(SiConversion, FloorsKeepSign)
{
  SpeedScaling s;
  DriveUnits u = toDriveUnits(0.05, -0.01, s);
  EXPECT_TRUE(u.floored);
  EXPECT_EQ(u.linear, std::lround(0.2 * s.linear_scale));
  EXPECT_EQ(u.angular, -std::lround(0.2 * s.angular_scale));
  u = toDriveUnits(-1e-9, 0.0, s);
  EXPECT_EQ(u.linear, -std::lround(0.2 * s.linear_scale));
  EXPECT_EQ(u.angular, 0);
  // Exactly at the floor is not raised.
  u = toDriveUnits(0.2, 0.2, s);
  EXPECT_FALSE(u.floored);
}

TEST(SiConversion, FloorsConfigurableAndDisabled)
{
  SpeedScaling s;
  s.min_linear = 0.0;
  s.min_angular = 0.5;
  const DriveUnits u = toDriveUnits(0.05, 0.1, s);
  EXPECT_EQ(u.linear, std::lround(0.05 * s.linear_scale));
  EXPECT_EQ(u.angular, std::lround(0.5 * s.angular_scale));
}

TEST(SiConversion, SaturationKeepsTurnRadius)
{
  SpeedScaling s;
  // 1 m/s and 1 rad/s: linear 72022 units is over the range, angular 24000 is not.
  const DriveUnits u = toDriveUnits(1.0, 1.0, s);
  EXPECT_TRUE(u.saturated);
  EXPECT_EQ(u.linear, kMaxAxisValue);
  const double radius_in = 1.0 / 1.0;
  const double radius_out = linearSpeedOf(u.linear, s) / angularSpeedOf(u.angular, s);
  EXPECT_NEAR(radius_out, radius_in, 1e-3);
  // Angular over range, negative.
  const DriveUnits v = toDriveUnits(0.3, -5.0, s);
  EXPECT_EQ(v.angular, -kMaxAxisValue);
  EXPECT_NEAR(linearSpeedOf(v.linear, s) / angularSpeedOf(v.angular, s), 0.3 / -5.0, 1e-3);
  // Never -32768, so a sign flip cannot overflow.
  const DriveUnits w = toDriveUnits(-100.0, 0.0, s);
  EXPECT_EQ(w.linear, -kMaxAxisValue);
}

TEST(SiConversion, HugeFiniteValuesSaturateCleanly)
{
  SpeedScaling s;
  const double big = std::numeric_limits<double>::max();
  DriveUnits u = toDriveUnits(big, 1.0, s);
  EXPECT_EQ(u.linear, kMaxAxisValue);
  EXPECT_EQ(u.angular, 0);
  u = toDriveUnits(-big, big, s);
  EXPECT_LE(std::abs(u.linear), kMaxAxisValue);
  EXPECT_LE(std::abs(u.angular), kMaxAxisValue);
  EXPECT_TRUE(u.saturated);
  u = toDriveUnits(std::numeric_limits<double>::denorm_min(), 0.0, s);
  EXPECT_EQ(u.linear, std::lround(0.2 * s.linear_scale));
}

TEST(SiConversion, NonFiniteMeansStop)
{
  SpeedScaling s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (auto vw : {std::make_pair(nan, 0.0), std::make_pair(0.3, nan), std::make_pair(inf, 0.0),
                  std::make_pair(0.0, -inf), std::make_pair(nan, inf)})
  {
    const DriveUnits u = toDriveUnits(vw.first, vw.second, s);
    EXPECT_TRUE(u.non_finite);
    EXPECT_TRUE(u.isStop());
  }
}

TEST(SiConversion, DrivePacketSignsAndZeros)
{
  DriveMapping m;
  DriveUnits u;
  u.linear = 1000;   // forward
  u.angular = 2000;  // left
  ControlPacket p = makeDrivePacket(u, m);
  EXPECT_EQ(p.frame_type, 1);
  EXPECT_EQ(p.axes[1], -1000);  // negative = forward
  EXPECT_EQ(p.axes[0], -2000);  // negative = left
  for (std::size_t i = 2; i < kNumAxes; ++i)
    EXPECT_EQ(p.axes[i], 0) << i;
  for (std::size_t i = 0; i < kNumButtons; ++i)
    EXPECT_EQ(p.buttons[i], 0) << i;
  EXPECT_EQ(p.video_bitrate, 0.0);
  const DriveUnits back = driveUnitsOf(p, m);
  EXPECT_EQ(back.linear, 1000);
  EXPECT_EQ(back.angular, 2000);

  m.invert_linear = false;
  m.invert_angular = false;
  m.axis_linear = 3;
  m.axis_angular = 2;
  m.frame_type = 5;
  p = makeDrivePacket(u, m);
  EXPECT_EQ(p.frame_type, 5);
  EXPECT_EQ(p.axes[3], 1000);
  EXPECT_EQ(p.axes[2], 2000);
  EXPECT_EQ(p.axes[0], 0);
  EXPECT_EQ(p.axes[1], 0);
}

TEST(SiConversion, NegatingMostNegativeDoesNotOverflow)
{
  ControlPacket p;
  p.axes[1] = -32768;
  const DriveUnits u = driveUnitsOf(p, DriveMapping{});
  EXPECT_EQ(u.linear, 32767);
}

TEST(SiConversion, Validation)
{
  SpeedScaling s;
  EXPECT_EQ(validate(s), "");
  s.linear_scale = 0;
  EXPECT_NE(validate(s).find("linear_scale"), std::string::npos);
  s = SpeedScaling{};
  s.angular_scale = std::nan("");
  EXPECT_NE(validate(s).find("angular_scale"), std::string::npos);
  s = SpeedScaling{};
  s.min_linear = -1;
  EXPECT_NE(validate(s).find("min_linear"), std::string::npos);
  s = SpeedScaling{};
  s.min_angular = 11;  // a floor above any real speed would send every command at full speed
  EXPECT_NE(validate(s).find("min_angular"), std::string::npos);
  s = SpeedScaling{};
  s.linear_scale = 2e9;
  EXPECT_NE(validate(s).find("linear_scale"), std::string::npos);
  DriveMapping m;
  EXPECT_EQ(validate(m), "");
  m.axis_linear = 16;
  EXPECT_NE(validate(m).find("axis_linear"), std::string::npos);
  m = DriveMapping{};
  m.axis_angular = 1;
  EXPECT_NE(validate(m).find("differ"), std::string::npos);
}
