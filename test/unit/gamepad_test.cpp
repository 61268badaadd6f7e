// PadTeleop (ROS- and device-free): the mapping, the dead-man, the republishing and
// the stop on unplug. The evdev reader is tested on a uinput pad in the V4L2 test
// machine (test/v4l2/evdev_gamepad_test.cpp).
#include <gtest/gtest.h>

#include <cmath>

#include "servosila_engineer/teleop/gamepad.h"

namespace t = servosila_engineer::teleop;

namespace
{
t::PadState connected()
{
  t::PadState s;
  s.connected = true;
  return s;
}

t::PadState withDeadman()
{
  t::PadState s = connected();
  s.buttons[t::kPadLB] = true;
  return s;
}

double joint(const t::PadOutput& o, t::Joint j)
{
  return o.joint_velocity[static_cast<std::size_t>(j)];
}

bool allZero(const t::PadOutput& o)
{
  for (double v : o.joint_velocity)
    if (v != 0.0)
      return false;
  return o.linear == 0.0 && o.angular == 0.0 && o.gripper_direction == 0;
}
}  // namespace

TEST(Gamepad, DeadzoneRescalesTheRest)
{
  EXPECT_EQ(t::applyDeadzone(0.1, 0.15), 0.0);
  EXPECT_EQ(t::applyDeadzone(-0.15, 0.15), 0.0);
  EXPECT_DOUBLE_EQ(t::applyDeadzone(1.0, 0.15), 1.0);
  EXPECT_DOUBLE_EQ(t::applyDeadzone(-1.0, 0.15), -1.0);
  EXPECT_NEAR(t::applyDeadzone(0.575, 0.15), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(t::applyDeadzone(3.0, 0.15), 1.0);
  EXPECT_EQ(t::applyDeadzone(std::nan(""), 0.15), 0.0);
}

TEST(Gamepad, NothingMovesWithoutTheDeadman)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  t::PadState s = connected();
  s.axes[t::kPadLeftY] = -1.0;
  s.axes[t::kPadRightY] = -1.0;
  s.axes[t::kPadRightTrigger] = 1.0;
  s.buttons[t::kPadA] = true;
  s.buttons[t::kPadB] = true;
  for (double now = 0.0; now < 1.0; now += 0.05)
  {
    const t::PadOutput o = pad.update(s, now);
    EXPECT_FALSE(o.twist || o.joints || o.gripper || o.toggle_headlight) << now;
  }
  EXPECT_FALSE(pad.active());
}

TEST(Gamepad, LeftStickDrivesAndReleasingTheDeadmanStops)
{
  t::PadTeleopConfig c;
  c.max_linear = 0.4;
  c.max_angular = 0.8;
  t::PadTeleop pad(c);
  t::PadState s = withDeadman();
  s.axes[t::kPadLeftY] = -1.0;  // up: forward
  s.axes[t::kPadLeftX] = -1.0;  // left: turn left (+)
  t::PadOutput o = pad.update(s, 0.0);
  ASSERT_TRUE(o.twist);
  EXPECT_DOUBLE_EQ(o.linear, 0.4);
  EXPECT_DOUBLE_EQ(o.angular, 0.8);
  EXPECT_EQ(joint(o, t::Joint::kWaist), 0.0);  // drive mode: the left stick is the tracks'
  // Republished every period while held, not faster.
  EXPECT_FALSE(pad.update(s, 0.05).twist);
  EXPECT_TRUE(pad.update(s, 0.1).twist);
  // Released: one zero of everything, then nothing.
  s.buttons[t::kPadLB] = false;
  o = pad.update(s, 0.12);
  EXPECT_TRUE(o.twist && o.joints && o.gripper);
  EXPECT_TRUE(allZero(o));
  EXPECT_FALSE(pad.update(s, 0.3).twist);
  EXPECT_FALSE(pad.update(s, 0.6).joints);
}

TEST(Gamepad, UnpluggingWhileMovingStopsEverything)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  t::PadState s = withDeadman();
  s.axes[t::kPadLeftY] = -0.8;
  s.axes[t::kPadRightY] = 1.0;
  s.buttons[t::kPadY] = true;
  ASSERT_TRUE(pad.update(s, 0.0).twist);
  const t::PadOutput o = pad.update(t::PadState(), 0.05);  // what the reader gives after ENODEV
  EXPECT_TRUE(o.twist && o.joints && o.gripper);
  EXPECT_TRUE(allZero(o));
  EXPECT_FALSE(pad.active());
}

TEST(Gamepad, ArmModeAndTheJointsAsTheRobotsPadHasThem)
{
  t::PadTeleopConfig c;
  c.joint_scale = {0.1, 0.2, 0.3, 0.4, 0.5};
  t::PadTeleop pad(c);
  t::PadState s = withDeadman();
  // The left stick's click toggles arm mode: the left stick is now waist / shoulder.
  s.buttons[t::kPadLeftStick] = true;
  pad.update(s, 0.0);
  s.buttons[t::kPadLeftStick] = false;
  pad.update(s, 0.01);
  EXPECT_TRUE(pad.armMode());
  s.axes[t::kPadLeftX] = -1.0;   // left: waist +
  s.axes[t::kPadLeftY] = 1.0;    // down: shoulder -
  s.axes[t::kPadRightY] = -1.0;  // up: elbow +
  t::PadOutput o = pad.update(s, 0.02);
  ASSERT_TRUE(o.twist && o.joints);
  EXPECT_EQ(o.linear, 0.0);
  EXPECT_EQ(o.angular, 0.0);
  EXPECT_DOUBLE_EQ(joint(o, t::Joint::kWaist), 0.1);
  EXPECT_DOUBLE_EQ(joint(o, t::Joint::kShoulder), -0.2);
  EXPECT_DOUBLE_EQ(joint(o, t::Joint::kElbow), 0.3);
  EXPECT_EQ(joint(o, t::Joint::kNeck), 0.0);
  // The right stick pressed: the neck instead of the elbow.
  s.buttons[t::kPadRightStick] = true;
  o = pad.update(s, 0.03);
  EXPECT_EQ(joint(o, t::Joint::kElbow), 0.0);
  EXPECT_DOUBLE_EQ(joint(o, t::Joint::kNeck), 0.4);
  // Flippers: RT up (+), RB down (-), both: nothing.
  s.axes[t::kPadRightTrigger] = 1.0;
  EXPECT_DOUBLE_EQ(joint(pad.update(s, 0.04), t::Joint::kFlippers), 0.5);
  s.buttons[t::kPadRB] = true;
  EXPECT_EQ(joint(pad.update(s, 0.05), t::Joint::kFlippers), 0.0);
  s.axes[t::kPadRightTrigger] = 0.0;
  EXPECT_DOUBLE_EQ(joint(pad.update(s, 0.06), t::Joint::kFlippers), -0.5);
  // Gripper: A opens, Y closes.
  s.buttons[t::kPadA] = true;
  EXPECT_EQ(pad.update(s, 0.07).gripper_direction, 1);
  s.buttons[t::kPadA] = false;
  s.buttons[t::kPadY] = true;
  EXPECT_EQ(pad.update(s, 0.08).gripper_direction, -1);
  // Clicked again: drive mode.
  s.buttons[t::kPadLeftStick] = true;
  o = pad.update(s, 0.09);
  EXPECT_FALSE(pad.armMode());
  EXPECT_DOUBLE_EQ(o.linear, -0.5);
  EXPECT_EQ(joint(o, t::Joint::kWaist), 0.0);
}

TEST(Gamepad, UnpluggingLeavesArmModeAndTheHeadlightTogglesOncePerPress)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  t::PadState s = withDeadman();
  s.buttons[t::kPadLeftStick] = true;
  pad.update(s, 0.0);
  EXPECT_TRUE(pad.armMode());
  pad.update(t::PadState(), 0.1);
  EXPECT_FALSE(pad.armMode());

  s = withDeadman();
  pad.update(s, 0.2);
  s.buttons[t::kPadB] = true;
  EXPECT_TRUE(pad.update(s, 0.3).toggle_headlight);
  EXPECT_FALSE(pad.update(s, 0.4).toggle_headlight);  // held: no second toggle
  s.buttons[t::kPadB] = false;
  EXPECT_FALSE(pad.update(s, 0.5).toggle_headlight);
  // Without the dead-man a press toggles nothing.
  s.buttons[t::kPadLB] = false;
  s.buttons[t::kPadB] = true;
  EXPECT_FALSE(pad.update(s, 0.6).toggle_headlight);
}

TEST(Gamepad, ANegativeScaleReversesAJointAndBadConfigsAreNamed)
{
  t::PadTeleopConfig c;
  c.joint_scale[static_cast<std::size_t>(t::Joint::kElbow)] = -0.3;
  EXPECT_EQ(t::validate(c), "");
  t::PadTeleop pad(c);
  t::PadState s = withDeadman();
  s.axes[t::kPadRightY] = -1.0;
  EXPECT_DOUBLE_EQ(joint(pad.update(s, 0.0), t::Joint::kElbow), -0.3);

  c.deadzone = 1.0;
  EXPECT_NE(t::validate(c).find("deadzone"), std::string::npos);
  c = t::PadTeleopConfig();
  c.deadman_button = 11;
  EXPECT_NE(t::validate(c).find("deadman_button"), std::string::npos);
  c = t::PadTeleopConfig();
  c.joint_scale[static_cast<std::size_t>(t::Joint::kNeck)] = std::nan("");
  EXPECT_NE(t::validate(c).find("joint_scale/neck"), std::string::npos);
}

TEST(Gamepad, AClickShorterThanOnePollStillCounts)
{
  // Down and up between two polls: the reader's press count is all that shows it.
  t::PadTeleop pad{t::PadTeleopConfig()};
  t::PadState s = withDeadman();
  pad.update(s, 0.0);
  s.presses[t::kPadLeftStick] = 1;
  pad.update(s, 0.02);
  EXPECT_TRUE(pad.armMode());
  s.presses[t::kPadB] = 1;
  EXPECT_TRUE(pad.update(s, 0.04).toggle_headlight);
  EXPECT_FALSE(pad.update(s, 0.06).toggle_headlight);
  // Two clicks within one poll: the mode is back where it was.
  s.presses[t::kPadLeftStick] = 3;
  pad.update(s, 0.08);
  EXPECT_TRUE(pad.armMode());
  s.presses[t::kPadLeftStick] = 4;
  pad.update(s, 0.1);
  EXPECT_FALSE(pad.armMode());
}
