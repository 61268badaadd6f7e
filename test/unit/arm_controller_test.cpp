// The arm, flippers, gripper, headlight and e-stop without ROS: unit conversion, the
// arbitration rule, limits, watchdogs, and the headlight's pulses, checked against
// mock_robot's simulation where the packet's meaning matters.
#include <gtest/gtest.h>

#include <cmath>

#include "servosila_engineer/mock/mock_robot.h"
#include "servosila_engineer/protocol/si_conversion.h"
#include "servosila_engineer/teleop/arm_controller.h"

using namespace servosila_engineer;
using teleop::ArmController;
using teleop::Joint;
using teleop::Refusal;

namespace
{
protocol::ControlPacket drive(double v, double w)
{
  return protocol::makeDrivePacket(protocol::toDriveUnits(v, w, protocol::SpeedScaling{}), protocol::DriveMapping{});
}

double deg(double rad)
{
  return rad * 180.0 / M_PI;
}

// Runs the mock with packet p for seconds s (10 ms steps); returns its telemetry.
protocol::TelemetryPacket runMock(mock::MockRobot* m, const protocol::ControlPacket& p, double* t, double s)
{
  const auto bytes = protocol::encodeControl(p);
  std::string err;
  for (double end = *t + s; *t < end; *t += 0.01)
  {
    EXPECT_TRUE(m->handleDatagram(bytes.data(), bytes.size(), *t, &err)) << err;
    m->step(*t);
  }
  return m->telemetry();
}

double countsOf(const protocol::TelemetryPacket& t, std::uint8_t id)
{
  for (std::size_t i = 0; i < t.motor_count; ++i)
    if (t.motors[i].device_id == id)
      return t.motors[i].position;
  ADD_FAILURE() << "no device " << int(id);
  return 0.0;
}

// Every joint at mid-range, read at time t: fresh positions for the limits.
void readAllAtMid(ArmController* arm, const teleop::ArmConfig& cfg, double t)
{
  for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
  {
    const auto& r = cfg.joints[i].range;
    arm->setPosition(static_cast<Joint>(i), (r.count_min + r.count_max) / 2.0, t);
  }
}

}  // namespace

TEST(ArmUnits, TheLabsRangesInRadians)
{
  const auto c = teleop::defaultArmConfig();
  EXPECT_EQ(teleop::validate(c), "");
  const auto& elbow = c.joints[static_cast<int>(Joint::kElbow)].range;
  EXPECT_NEAR(deg(teleop::radOf(elbow, 23500)), -216.9, 1e-9);
  EXPECT_NEAR(deg(teleop::radOf(elbow, 63000)), 0.0, 1e-9);
  EXPECT_NEAR(deg(teleop::radOf(elbow, (23500 + 63000) / 2.0)), -108.45, 1e-9);
  const auto& neck = c.joints[static_cast<int>(Joint::kNeck)].range;  // angle falls as counts grow
  EXPECT_NEAR(deg(teleop::radOf(neck, 7900)), 188.8, 1e-9);
  EXPECT_NEAR(deg(teleop::radLo(neck)), 0.0, 1e-9);
  EXPECT_NEAR(deg(teleop::radHi(neck)), 188.8, 1e-9);
  // About 182 counts per degree, as the lab's code says.
  const auto& waist = c.joints[static_cast<int>(Joint::kWaist)].range;
  EXPECT_NEAR((waist.count_max - waist.count_min) / (waist.deg_at_max - waist.deg_at_min), 182.1, 0.1);
  auto bad = c;
  bad.joints[0].range.count_max = bad.joints[0].range.count_min;
  EXPECT_NE(teleop::validate(bad).find("waist"), std::string::npos);
  bad = c;
  bad.joints[3].units_per_rad_s = NAN;
  EXPECT_NE(teleop::validate(bad).find("neck"), std::string::npos);
}

// Each joint, commanded positive, grows its angle in the mock (the defaults' signs
// and mock_robot agree), and the drive axes stay zero.
TEST(ArmRule, EachJointMovesTheWayItsVelocitySays)
{
  const auto cfg = teleop::defaultArmConfig();
  for (Joint j : {Joint::kWaist, Joint::kShoulder, Joint::kElbow, Joint::kNeck, Joint::kFlippers})
  {
    for (double v : {0.3, -0.3})
    {
      mock::MockRobot m{mock::MockConfig{}};
      ArmController arm(cfg);
      double t = 0.0;
      const auto before = runMock(&m, arm.compose(drive(0, 0), t), &t, 0.1);
      const auto& range = cfg.joints[static_cast<int>(j)].range;
      const double a0 = teleop::radOf(range, countsOf(before, range.device_id));
      for (std::size_t k = 0; k < teleop::kNumJoints; ++k)  // the mock's readings, now
        arm.setPosition(static_cast<Joint>(k), countsOf(before, cfg.joints[k].range.device_id), t);
      ASSERT_EQ(arm.setJointVelocity(teleop::jointName(j), v, t), Refusal::kNone);
      const auto p = arm.compose(drive(0, 0), t);
      arm.sent(p);
      EXPECT_FALSE(teleop::drivesTracks(p)) << teleop::jointName(j);
      const auto after = runMock(&m, p, &t, 0.5);
      const double a1 = teleop::radOf(range, countsOf(after, range.device_id));
      if (a0 == a1)  // near an end of its range already (margin and look-ahead): the other sign must move it
      {
        const double near = 3.0 * M_PI / 180.0 + std::fabs(v) * 1.0;  // margin + 1 s look-ahead
        EXPECT_TRUE((v > 0 && a0 >= teleop::radHi(range) - near) || (v < 0 && a0 <= teleop::radLo(range) + near))
            << teleop::jointName(j) << " did not move at " << deg(a0) << " deg";
        continue;
      }
      EXPECT_EQ(a1 > a0, v > 0) << teleop::jointName(j) << " v " << v << ": " << deg(a0) << " -> " << deg(a1);
      EXPECT_EQ(m.rightTrackCommand(), 0);
      EXPECT_EQ(m.leftTrackCommand(), 0);
    }
  }
}

TEST(ArmRule, TheTracksComeFirstAndNoPacketMixesModes)
{
  ArmController arm(teleop::defaultArmConfig());
  readAllAtMid(&arm, teleop::defaultArmConfig(), 0.0);
  ASSERT_EQ(arm.setJointVelocity("waist", 0.2, 0.0), Refusal::kNone);
  ASSERT_EQ(arm.setJointVelocity("neck", -0.2, 0.0), Refusal::kNone);
  ASSERT_EQ(arm.setJointVelocity("flippers", 0.2, 0.0), Refusal::kNone);
  // Driving: waist and neck wait, the flippers move, BUTTON[9] and BUTTON[10] are 0.
  auto p = arm.compose(drive(0.5, 0.0), 0.0);
  EXPECT_TRUE(teleop::drivesTracks(p));
  EXPECT_EQ(p.buttons[9], 0);
  EXPECT_EQ(p.buttons[10], 0);
  EXPECT_EQ(p.axes[4], 0);
  EXPECT_TRUE(p.axes[5] == 1 || p.buttons[5] == 1);
  auto st = arm.status(drive(0.5, 0.0), 0.0);
  EXPECT_TRUE(st.held[static_cast<int>(Joint::kWaist)]);
  EXPECT_TRUE(st.held[static_cast<int>(Joint::kNeck)]);
  EXPECT_FALSE(st.held[static_cast<int>(Joint::kFlippers)]);
  arm.sent(p);
  // The drive stops: one packet with neither button first, then arm mode.
  const auto stop = arm.compose(drive(0.0, 0.0), 0.0);
  EXPECT_FALSE(teleop::mixesModes(p, stop));
  EXPECT_EQ(stop.buttons[9], 0);
  EXPECT_EQ(stop.buttons[10], 0);
  arm.sent(stop);
  const auto armp = arm.compose(drive(0.0, 0.0), 0.0);
  EXPECT_FALSE(teleop::mixesModes(stop, armp));
  EXPECT_EQ(armp.buttons[9], 1);
  EXPECT_EQ(armp.buttons[10], 1);
  EXPECT_NE(armp.axes[0], 0) << "waist";
  EXPECT_EQ(armp.axes[1], 0) << "shoulder not commanded";
  EXPECT_NE(armp.axes[4], 0) << "neck";
  arm.sent(armp);
  // Driving again: straight back to drive mode; the waist waits again.
  const auto again = arm.compose(drive(-0.3, 0.4), 0.0);
  EXPECT_TRUE(teleop::drivesTracks(again));
  EXPECT_FALSE(teleop::mixesModes(armp, again));
  // mixesModes itself catches both kinds of mixing.
  auto bad = again;
  bad.buttons[10] = 1;
  EXPECT_TRUE(teleop::mixesModes(stop, bad));
  EXPECT_TRUE(teleop::mixesModes(again, armp));
  // The elbow moves while driving, and takes AXIS[4] before the neck alone.
  ASSERT_EQ(arm.setJointVelocity("elbow", 0.1, 0.0), Refusal::kNone);
  const auto with_elbow = arm.compose(drive(0.5, 0.0), 0.0);
  EXPECT_NE(with_elbow.axes[4], 0);
  EXPECT_EQ(with_elbow.buttons[10], 0);
}

TEST(ArmRule, ScaleAndSaturation)
{
  auto cfg = teleop::defaultArmConfig();
  ArmController arm(cfg);
  readAllAtMid(&arm, cfg, 0.0);
  arm.sent(arm.compose(drive(0, 0), 0.0));
  ASSERT_EQ(arm.setJointVelocity("shoulder", 0.1, 0.0), Refusal::kNone);
  auto p = arm.compose(drive(0, 0), 0.0);
  EXPECT_EQ(p.axes[1], -5700);  // invert: counts grow with a negative axis
  ASSERT_EQ(arm.setJointVelocity("shoulder", 100.0, 0.0), Refusal::kNone);
  p = arm.compose(drive(0, 0), 0.0);
  EXPECT_EQ(p.axes[1], -32767);
}

TEST(ArmLimits, NoMotionTowardAnEndWithinTheMargin)
{
  const auto cfg = teleop::defaultArmConfig();
  ArmController arm(cfg);
  readAllAtMid(&arm, cfg, 0.0);
  // Elbow at 1 degree below its upper end (0 deg = 63000 counts), margin 3 deg.
  arm.setPosition(Joint::kElbow, 63000 - 182.1, 0.0);
  ASSERT_EQ(arm.setJointVelocity("elbow", 0.2, 0.0), Refusal::kNone);
  EXPECT_EQ(arm.compose(drive(0, 0), 0.0).axes[4], 0) << "toward the end: refused";
  EXPECT_TRUE(arm.status(drive(0, 0), 0.0).at_limit[static_cast<int>(Joint::kElbow)]);
  ASSERT_EQ(arm.setJointVelocity("elbow", -0.2, 0.0), Refusal::kNone);
  EXPECT_NE(arm.compose(drive(0, 0), 0.0).axes[4], 0) << "away from the end: allowed";
  EXPECT_FALSE(arm.status(drive(0, 0), 0.0).at_limit[static_cast<int>(Joint::kElbow)]);
  // The neck's angle falls as counts grow: its lower end (0 deg) is at 42000 counts.
  arm.setPosition(Joint::kNeck, 42000, 0.0);
  ASSERT_EQ(arm.setJointVelocity("neck", -0.2, 0.0), Refusal::kNone);
  ASSERT_EQ(arm.setJointVelocity("elbow", 0.0, 0.0), Refusal::kNone);
  EXPECT_EQ(arm.compose(drive(0, 0), 0.0).axes[4], 0);
  ASSERT_EQ(arm.setJointVelocity("neck", 0.2, 0.0), Refusal::kNone);
  EXPECT_NE(arm.compose(drive(0, 0), 0.0).axes[4], 0);
}

// Closed loop with the mock: a joint driven into its end stops within the margin,
// and the mock never reaches its hard end.
TEST(ArmLimits, ClosedLoopWithTheMockStopsBeforeTheEnd)
{
  const auto cfg = teleop::defaultArmConfig();
  mock::MockRobot m{mock::MockConfig{}};
  ArmController arm(cfg);
  double t = 0.0;
  const auto& range = cfg.joints[static_cast<int>(Joint::kShoulder)].range;
  arm.setPosition(Joint::kShoulder, countsOf(m.telemetry(), range.device_id), t);
  for (int i = 0; i < 1000; ++i)  // 20 s at 50 Hz: far more than the way to the end
  {
    ASSERT_EQ(arm.setJointVelocity("shoulder", 0.5, t), Refusal::kNone);
    const auto p = arm.compose(drive(0, 0), t);
    arm.sent(p);
    const auto tel = runMock(&m, p, &t, 0.02);
    arm.setPosition(Joint::kShoulder, countsOf(tel, range.device_id), t);
  }
  const double a = deg(teleop::radOf(range, countsOf(m.telemetry(), range.device_id)));
  EXPECT_LT(a, 114.2 - 3.0 + 0.5) << "past the margin";
  EXPECT_GT(a, 114.2 - 3.0 - 1.0) << "stopped too early";
  EXPECT_TRUE(arm.status(drive(0, 0), t).at_limit[static_cast<int>(Joint::kShoulder)]);
}

// The neck moves with the elbow (AXIS[4] without BUTTON[10]): the elbow stops where it
// would take the neck past the neck's margin, though the elbow itself is far from its.
TEST(ArmLimits, TheElbowStopsForTheNeckItCarries)
{
  const auto cfg = teleop::defaultArmConfig();
  ArmController arm(cfg);
  arm.sent(arm.compose(drive(0, 0), 0.0));
  arm.setPosition(Joint::kElbow, (23500 + 63000) / 2.0, 0.0);  // mid-range
  arm.setPosition(Joint::kNeck, 42000 - 2 * 180.6, 0.0);       // 2 deg above its lower end (0 deg)
  // Elbow up (counts grow): the neck's counts grow too, its angle falls: refused.
  ASSERT_EQ(arm.setJointVelocity("elbow", 0.2, 0.0), Refusal::kNone);
  EXPECT_EQ(arm.compose(drive(0, 0), 0.0).axes[4], 0);
  EXPECT_TRUE(arm.status(drive(0, 0), 0.0).at_limit[static_cast<int>(Joint::kElbow)]);
  // Elbow down: the neck's angle grows, away from its end: allowed.
  ASSERT_EQ(arm.setJointVelocity("elbow", -0.2, 0.0), Refusal::kNone);
  EXPECT_NE(arm.compose(drive(0, 0), 0.0).axes[4], 0);
  // With the neck in mid-range the elbow goes up.
  arm.setPosition(Joint::kNeck, (7900 + 42000) / 2.0, 0.0);
  ASSERT_EQ(arm.setJointVelocity("elbow", 0.2, 0.0), Refusal::kNone);
  EXPECT_NE(arm.compose(drive(0, 0), 0.0).axes[4], 0);
}

// The stop comes one telemetry interval ahead: with readings 1 s apart a joint at
// 11.5 deg/s stops 11.5 deg before the margin, with readings 0.1 s apart it goes on.
TEST(ArmLimits, LooksOneTelemetryIntervalAhead)
{
  const auto cfg = teleop::defaultArmConfig();
  const auto& range = cfg.joints[static_cast<int>(Joint::kShoulder)].range;
  const double per_deg = (range.count_max - range.count_min) / (range.deg_at_max - range.deg_at_min);
  const double at100 = range.count_min + (100.0 - range.deg_at_min) * per_deg;  // 11.2 deg before the margin
  for (double interval : {1.0, 0.1})
  {
    ArmController arm(cfg);
    arm.sent(arm.compose(drive(0, 0), 0.0));
    arm.setPosition(Joint::kShoulder, at100 - 1.0, 0.0);
    arm.setPosition(Joint::kShoulder, at100, interval);
    ASSERT_EQ(arm.setJointVelocity("shoulder", 0.2, interval), Refusal::kNone);
    const auto p = arm.compose(drive(0, 0), interval);
    if (interval > 0.5)
      EXPECT_EQ(p.axes[1], 0) << "readings 1 s apart: it would pass the margin before the next one";
    else
      EXPECT_NE(p.axes[1], 0) << "readings 0.1 s apart: there is time";
  }
}

TEST(ArmWatchdog, EachCommandHasItsOwn)
{
  ArmController arm(teleop::defaultArmConfig());
  readAllAtMid(&arm, teleop::defaultArmConfig(), 0.0);
  arm.sent(arm.compose(drive(0, 0), 0.0));
  ASSERT_EQ(arm.setJointVelocity("waist", 0.2, 0.0), Refusal::kNone);
  ASSERT_EQ(arm.setGripper(1, 0.3), Refusal::kNone);
  EXPECT_TRUE(arm.checkTimeouts(0.4).empty());
  EXPECT_EQ(arm.checkTimeouts(0.5), std::vector<std::string>{"waist"});
  auto p = arm.compose(drive(0, 0), 0.0);
  EXPECT_EQ(p.axes[0], 0);
  EXPECT_EQ(p.buttons[9], 0);
  EXPECT_EQ(p.buttons[0], 1) << "the gripper's command is younger";
  EXPECT_EQ(arm.checkTimeouts(0.8), std::vector<std::string>{"gripper"});
  EXPECT_EQ(arm.compose(drive(0, 0), 0.0), protocol::ControlPacket{});
}

TEST(ArmBadInput, UnknownNamesAndNonFiniteValues)
{
  ArmController arm(teleop::defaultArmConfig());
  readAllAtMid(&arm, teleop::defaultArmConfig(), 0.0);
  arm.sent(arm.compose(drive(0, 0), 0.0));
  EXPECT_EQ(arm.setJointVelocity("wrist", 0.2, 0.0), Refusal::kUnknownJoint);
  ASSERT_EQ(arm.setJointVelocity("shoulder", 0.2, 0.0), Refusal::kNone);
  EXPECT_NE(arm.compose(drive(0, 0), 0.0).axes[1], 0);
  EXPECT_EQ(arm.setJointVelocity("shoulder", NAN, 0.0), Refusal::kNonFinite);
  EXPECT_EQ(arm.compose(drive(0, 0), 0.0).axes[1], 0) << "a NaN stops that joint";
  EXPECT_EQ(arm.setJointVelocity("elbow", INFINITY, 0.0), Refusal::kNonFinite);
  EXPECT_EQ(arm.compose(drive(0, 0), 0.0).axes[4], 0);
}

TEST(ArmEStop, EverythingZeroUntilReleased)
{
  ArmController arm(teleop::defaultArmConfig());
  readAllAtMid(&arm, teleop::defaultArmConfig(), 0.0);
  arm.sent(arm.compose(drive(0, 0), 0.0));
  ASSERT_EQ(arm.setJointVelocity("elbow", 0.2, 0.0), Refusal::kNone);
  arm.setHeadlight(true);
  arm.engage();
  const auto p = arm.compose(drive(0.5, 0.3), 0.0);
  EXPECT_EQ(p, protocol::ControlPacket{}) << "all zero, whatever the drive says";
  EXPECT_EQ(arm.setJointVelocity("elbow", 0.2, 0.1), Refusal::kEStop);
  EXPECT_EQ(arm.setGripper(-1, 0.1), Refusal::kEStop);
  arm.sent(p);
  EXPECT_FALSE(arm.headlightOn()) << "no pulse during the e-stop";
  arm.release();
  auto q = arm.compose(drive(0, 0), 0.0);
  EXPECT_EQ(q.axes[4], 0) << "release restores no command";
  EXPECT_EQ(q.buttons[1], 1) << "the headlight pulse, now";
}

// The headlight's state is tracked from the pulses sent; the mock toggles on each
// rising edge, so a pulse is one packet with BUTTON[1] and then one without.
TEST(ArmHeadlight, PulsesUntilTheTrackedStateAgrees)
{
  ArmController arm(teleop::defaultArmConfig());
  mock::MockRobot m{mock::MockConfig{}};
  double t = 0.0;
  auto send = [&]
  {
    const auto p = arm.compose(drive(0, 0), 0.0);
    arm.sent(p);
    runMock(&m, p, &t, 0.01);
    return p.buttons[1];
  };
  EXPECT_EQ(send(), 0);
  arm.setHeadlight(true);
  EXPECT_EQ(send(), 1);
  EXPECT_TRUE(arm.headlightOn());
  EXPECT_TRUE(m.headlight());
  EXPECT_EQ(send(), 0);
  EXPECT_EQ(send(), 0);
  arm.setHeadlight(false);
  arm.setHeadlight(true);  // changed its mind before a packet went out: no pulse
  EXPECT_EQ(send(), 0);
  arm.setHeadlight(false);
  EXPECT_EQ(send(), 1);
  EXPECT_FALSE(arm.headlightOn());
  EXPECT_FALSE(m.headlight());
  arm.setHeadlight(true);  // right after a pulse: one packet without the button first
  EXPECT_EQ(send(), 0) << "one packet without the button between two pulses";
  EXPECT_EQ(send(), 1);
  EXPECT_TRUE(m.headlight());
  arm.setHeadlight(false);
  EXPECT_EQ(send(), 0);
  EXPECT_EQ(send(), 1);
  EXPECT_FALSE(m.headlight());
  EXPECT_EQ(arm.headlightPulses(), 4u);
  EXPECT_EQ(m.headlightToggles(), 4u);
}
