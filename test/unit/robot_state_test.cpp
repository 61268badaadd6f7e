// The bridge's bookkeeping without ROS: telemetry -> joint states (the joints'
// device ids and the tracks' from the config, not hard-coded), the send schedule,
// which sent packets move the tracks, and DriveConfig's checks.
#include <gtest/gtest.h>

#include <cmath>

#include "servosila_engineer/teleop/drive_controller.h"
#include "servosila_engineer/teleop/robot_state.h"

using namespace servosila_engineer;
using teleop::Joint;

namespace
{
protocol::TelemetryPacket packet(std::uint64_t tick, const std::vector<std::pair<int, std::uint32_t>>& positions,
                                 std::int16_t speed = 0)
{
  protocol::TelemetryPacket t;
  t.tick = tick;
  for (const auto& p : positions)
  {
    protocol::MotorState& m = t.motors[t.motor_count++];
    m.device_id = static_cast<std::uint8_t>(p.first);
    m.position = p.second;
    m.speed = speed;
  }
  return t;
}

double at(const teleop::JointSample& s, const std::string& name, bool velocity = false)
{
  for (std::size_t i = 0; i < s.name.size(); ++i)
    if (s.name[i] == name)
      return velocity ? s.velocity[i] : s.position[i];
  return NAN;
}

}  // namespace

TEST(JointStateTracker, JointsInRadiansWithVelocitiesFromTheTick)
{
  const auto arm = teleop::defaultArmConfig();
  teleop::JointStateTracker tracker(arm, teleop::TrackConfig{});
  std::vector<teleop::JointReading> readings;
  const auto a = tracker.update(packet(1000, {{4, 63000}, {6, 40500}}), &readings);
  EXPECT_NEAR(at(a, "elbow"), 0.0, 1e-12);
  EXPECT_NEAR(at(a, "shoulder"), -16.4 * M_PI / 180.0, 1e-12);
  EXPECT_TRUE(std::isnan(at(a, "waist"))) << "not in the packet: left out";
  EXPECT_EQ(at(a, "elbow", true), 0.0) << "one reading: no velocity yet";
  ASSERT_EQ(readings.size(), 2u);
  EXPECT_EQ(readings[0].joint, Joint::kShoulder);
  EXPECT_EQ(readings[0].counts, 40500);
  // 1822 counts (10 deg of the elbow) in 500 ms of ticks: 20 deg/s.
  const double per_deg = (63000.0 - 23500.0) / 216.9;
  const auto b = tracker.update(packet(1500, {{4, static_cast<std::uint32_t>(63000 - 10 * per_deg)}}), nullptr);
  EXPECT_NEAR(at(b, "elbow", true), -20.0 * M_PI / 180.0, 1e-3);
  const auto c = tracker.update(packet(1500, {{4, 60000}}), nullptr);
  EXPECT_EQ(at(c, "elbow", true), 0.0) << "the tick did not advance";
}

TEST(JointStateTracker, TracksFromTheirConfiguredIdsAcrossTheWrap)
{
  teleop::TrackConfig t;
  t.right_id = 3;  // not the lab's 8 and 9: the ids are configuration
  t.left_id = 7;
  t.sprocket_radius = 0.1;
  t.travel_per_count = 0.001;
  auto arm = teleop::defaultArmConfig();
  for (auto& j : arm.joints)
    j.range.device_id = 0;  // no joint on 3 or 7
  teleop::JointStateTracker tracker(arm, t);
  tracker.update(packet(0, {{3, 0xFFFFFF00u}, {7, 100}}, 0), nullptr);
  const auto s = tracker.update(packet(100, {{3, 0x100u}, {7, 50}}, 7202), nullptr);
  EXPECT_NEAR(at(s, teleop::JointStateTracker::kRightTrack), 0.512 / 0.1, 1e-9) << "512 counts across the wrap";
  EXPECT_NEAR(at(s, teleop::JointStateTracker::kLeftTrack), -0.05 / 0.1, 1e-9);
  EXPECT_NEAR(at(s, teleop::JointStateTracker::kLeftTrack, true), 7202 / 72021.73913 / 0.1, 1e-9);
  teleop::TrackConfig same;
  same.left_id = same.right_id;
  EXPECT_NE(teleop::validate(same).find("left_track_id"), std::string::npos);
}

TEST(SendSchedule, FixedRateNoBurstAfterAStallAndAnEarlySendMovesTheSlot)
{
  teleop::SendSchedule s(0.2);
  s.start(10.0);
  EXPECT_TRUE(s.due(10.0));
  s.sentOnSchedule(10.03);  // woke 30 ms late: the next slot stays at 10.2
  EXPECT_NEAR(s.next(), 10.2, 1e-12);
  s.sentOnSchedule(11.0);  // a stall of 0.8 s: one packet, then from now
  EXPECT_NEAR(s.next(), 11.2, 1e-12);
  s.sentNow(11.1);  // a change went out at once
  EXPECT_NEAR(s.next(), 11.3, 1e-12);
  EXPECT_FALSE(s.due(11.25));
}

TEST(TracksFollow, OnlyDriveModePacketsMoveTheTracks)
{
  protocol::ControlPacket p;
  p.axes[1] = -5000;
  EXPECT_TRUE(teleop::tracksFollow(p));
  p.buttons[9] = 1;
  EXPECT_FALSE(teleop::tracksFollow(p)) << "arm mode: AXIS[1] is the shoulder";
}

TEST(DriveConfig, ValidateNamesTheField)
{
  teleop::DriveConfig c;
  EXPECT_EQ(teleop::validate(c), "");
  c.cmd_timeout = 0.0;
  EXPECT_EQ(teleop::validate(c).rfind("cmd_timeout = 0", 0), 0u) << teleop::validate(c);
  c.cmd_timeout = NAN;
  EXPECT_NE(teleop::validate(c).find("cmd_timeout"), std::string::npos);
  c = teleop::DriveConfig{};
  c.scaling.linear_scale = -1;
  EXPECT_NE(teleop::validate(c).find("linear_scale"), std::string::npos);
  c = teleop::DriveConfig{};
  c.mapping.axis_angular = c.mapping.axis_linear;
  EXPECT_NE(teleop::validate(c), "");
}

// Telemetry in the robot's order (issue 30): a reordered or repeated datagram is
// refused; a tick far back is a restarted robot.
TEST(TelemetryOrder, RefusesOlderTicksAndTakesARestart)
{
  teleop::TelemetryOrder order(3000);
  using V = teleop::TelemetryOrder::Verdict;
  EXPECT_EQ(order.offer(5000), V::kTaken) << "the first";
  EXPECT_EQ(order.offer(5200), V::kTaken);
  EXPECT_EQ(order.offer(5000), V::kRefused) << "reordered: older positions made fresh again";
  EXPECT_EQ(order.offer(5200), V::kRefused) << "repeated";
  EXPECT_EQ(order.last(), 5200u);
  EXPECT_EQ(order.offer(5400), V::kTaken);
  EXPECT_EQ(order.offer(2400), V::kRefused) << "3 s back is still a reorder";
  EXPECT_EQ(order.offer(200), V::kRestart) << "5.2 s back: the robot restarted";
  EXPECT_EQ(order.offer(400), V::kTaken);
  EXPECT_EQ(order.refused(), 3u);
  EXPECT_EQ(order.restarts(), 1u);
}
