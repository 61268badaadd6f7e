// The GUI's driving logic (no Qt, no ROS): rates, the zero on release, the e-stop latch.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "servosila_engineer/gui/drive_input.h"

using namespace servosila_engineer::gui;

namespace
{
struct Sent
{
  double t;
  Velocity v;
};

struct Rig
{
  std::vector<Sent> sent;
  double now = 0.0;
  DriveInput in{[this](const Velocity& v) { sent.push_back({now, v}); }};
  // Runs the 10 Hz clock (ticks every 10 ms, as a GUI timer might) for `seconds`.
  void run(double seconds)
  {
    const double end = now + seconds;
    while (now < end - 1e-9)
    {
      now += 0.01;
      in.tick(now);
    }
  }
};

}  // namespace

TEST(DriveInput, HeldKeyRepublishesAt10HzAndReleaseSendsOneZero)
{
  Rig r;
  r.in.setLimits(0.4, 1.2);
  r.in.setKey(DriveKey::kForward, true, r.now);
  ASSERT_EQ(r.sent.size(), 1u) << "the press goes out at once";
  EXPECT_DOUBLE_EQ(r.sent[0].v.linear, 0.4);
  r.run(1.0);
  // 10 more in the second: at 0.1, 0.2, ... 1.0.
  EXPECT_EQ(r.sent.size(), 11u);
  for (std::size_t i = 1; i < r.sent.size(); ++i)
    EXPECT_NEAR(r.sent[i].t - r.sent[i - 1].t, 0.1, 0.011);
  r.in.setKey(DriveKey::kForward, true, r.now);  // auto-repeat: nothing new
  EXPECT_EQ(r.sent.size(), 11u);
  r.in.setKey(DriveKey::kForward, false, r.now);
  ASSERT_EQ(r.sent.size(), 12u);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_DOUBLE_EQ(r.sent.back().v.angular, 0.0);
  r.run(2.0);
  EXPECT_EQ(r.sent.size(), 12u) << "silent when inactive, so other sources can drive";
}

TEST(DriveInput, KeysCombineAndJoystickScales)
{
  Rig r;
  r.in.setLimits(0.5, 1.0);
  r.in.setKey(DriveKey::kForward, true, r.now);
  r.in.setKey(DriveKey::kRight, true, r.now);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, 0.5);
  EXPECT_DOUBLE_EQ(r.sent.back().v.angular, -1.0) << "right turns clockwise";
  r.in.stop(r.now);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, 0.0);
  r.in.setJoystick(0.5, -0.5, true, r.now);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, -0.25);
  EXPECT_DOUBLE_EQ(r.sent.back().v.angular, -0.5);
  r.in.setJoystick(3.0, NAN, true, r.now);  // clamped, NaN is centre
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_DOUBLE_EQ(r.sent.back().v.angular, -1.0);
  const std::size_t n = r.sent.size();
  r.in.setJoystick(0.3, 0.3, false, r.now);  // released: re-centred, a stop
  ASSERT_EQ(r.sent.size(), n + 1);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_DOUBLE_EQ(r.sent.back().v.angular, 0.0);
}

TEST(DriveInput, ChangingALimitNeverMovesTheRobot)
{
  Rig r;
  r.in.setLimits(1.0, 2.0);
  r.run(1.0);
  EXPECT_TRUE(r.sent.empty());
  r.in.setLimits(-1.0, NAN);  // refused
  EXPECT_DOUBLE_EQ(r.in.maxLinear(), 1.0);
  EXPECT_DOUBLE_EQ(r.in.maxAngular(), 2.0);
  r.in.setKey(DriveKey::kBackward, true, r.now);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, -1.0);
  r.in.setLimits(0.2, 2.0);
  r.run(0.1);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, -0.2) << "the next command uses the new limit";
}

TEST(DriveInput, EmergencyStopLatchesUntilRearmed)
{
  Rig r;
  r.in.setKey(DriveKey::kForward, true, r.now);
  r.run(0.3);
  const std::size_t before = r.sent.size();
  r.in.emergencyStop(r.now);
  ASSERT_EQ(r.sent.size(), before + 1) << "one zero at once";
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_TRUE(r.in.emergencyStopped());
  // Nothing at all while latched: not the held key, not new keys, not the joystick,
  // not Space, not a second e-stop.
  r.run(1.0);
  r.in.setKey(DriveKey::kLeft, true, r.now);
  r.in.setJoystick(1.0, 1.0, true, r.now);
  r.in.stop(r.now);
  r.in.emergencyStop(r.now);
  r.run(1.0);
  EXPECT_EQ(r.sent.size(), before + 1);
  r.in.rearm();
  r.run(1.0);
  EXPECT_EQ(r.sent.size(), before + 1) << "re-arming does not move the robot";
  r.in.setKey(DriveKey::kForward, true, r.now);
  EXPECT_EQ(r.sent.size(), before + 2) << "a new press drives again";
  EXPECT_GT(r.sent.back().v.linear, 0.0);
}

TEST(DriveInput, SpaceSendsOneZeroEvenWhenIdle)
{
  Rig r;
  r.in.stop(r.now);
  ASSERT_EQ(r.sent.size(), 1u);
  EXPECT_DOUBLE_EQ(r.sent[0].v.linear, 0.0);
  r.run(1.0);
  EXPECT_EQ(r.sent.size(), 1u);
}

// ArmInput: the arm panel's holds -> joint_velocity_cmd and gripper_cmd.
#include "servosila_engineer/gui/arm_input.h"

namespace
{
namespace tj = servosila_engineer::teleop;
struct ArmRig
{
  std::vector<std::pair<double, JointVelocities>> joints;
  std::vector<std::pair<double, int>> gripper;
  double now = 0.0;
  ArmInput in{[this](const JointVelocities& v) {
                joints.push_back({now, v});
              },
              [this](int d) {
                gripper.push_back({now, d});
              }};
  void run(double seconds)
  {
    const double end = now + seconds;
    while (now < end - 1e-9)
    {
      now += 0.01;
      in.tick(now);
    }
  }
};
bool allZero(const JointVelocities& v)
{
  for (double x : v)
    if (x != 0.0)
      return false;
  return true;
}
}  // namespace

TEST(ArmInput, AHeldJointRepublishesAt10HzAndLettingGoSendsOneZero)
{
  ArmRig r;
  r.in.setSpeed(0.25);
  r.in.setHold(tj::Joint::kShoulder, -1, r.now);
  ASSERT_EQ(r.joints.size(), 1u);
  EXPECT_DOUBLE_EQ(r.joints[0].second[static_cast<std::size_t>(tj::Joint::kShoulder)], -0.25);
  EXPECT_EQ(r.joints[0].second[static_cast<std::size_t>(tj::Joint::kWaist)], 0.0);
  r.run(1.0);
  EXPECT_EQ(r.joints.size(), 11u);                // 0.1 .. 1.0
  r.in.setHold(tj::Joint::kShoulder, -1, r.now);  // a key's auto-repeat: nothing new
  EXPECT_EQ(r.joints.size(), 11u);
  // A second joint at once: both in the same message.
  r.in.setHold(tj::Joint::kFlippers, 1, r.now);
  ASSERT_EQ(r.joints.size(), 12u);
  EXPECT_DOUBLE_EQ(r.joints.back().second[static_cast<std::size_t>(tj::Joint::kFlippers)], 0.25);
  EXPECT_DOUBLE_EQ(r.joints.back().second[static_cast<std::size_t>(tj::Joint::kShoulder)], -0.25);
  r.in.setHold(tj::Joint::kShoulder, 0, r.now);
  r.in.setHold(tj::Joint::kFlippers, 0, r.now);
  ASSERT_EQ(r.joints.size(), 14u);
  EXPECT_TRUE(allZero(r.joints.back().second));
  r.run(1.0);
  EXPECT_EQ(r.joints.size(), 14u) << "silent when nothing is held";
  EXPECT_TRUE(r.gripper.empty()) << "the joints never touch the gripper";
}

TEST(ArmInput, GripperAndTheEStopLatch)
{
  ArmRig r;
  r.in.setGripperHold(1, r.now);
  r.run(0.35);
  ASSERT_EQ(r.gripper.size(), 4u);  // at once, then 0.1, 0.2, 0.3
  EXPECT_EQ(r.gripper.back().second, 1);
  r.in.setHold(tj::Joint::kElbow, 1, r.now);
  r.in.emergencyStop(r.now);
  EXPECT_EQ(r.gripper.back().second, 0);
  EXPECT_TRUE(allZero(r.joints.back().second));
  const std::size_t j = r.joints.size(), g = r.gripper.size();
  r.in.setHold(tj::Joint::kWaist, 1, r.now);
  r.in.setGripperHold(-1, r.now);
  r.run(0.5);
  EXPECT_EQ(r.joints.size(), j) << "nothing while e-stopped";
  EXPECT_EQ(r.gripper.size(), g);
  r.in.rearm();
  r.run(0.5);
  EXPECT_EQ(r.joints.size(), j) << "re-arming moves nothing by itself";
  r.in.setHold(tj::Joint::kWaist, 1, r.now);
  EXPECT_EQ(r.joints.size(), j + 1);
}
