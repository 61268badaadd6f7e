// PadTeleop (ROS- and device-free): the mapping, the dead-man, the republishing, the
// stop on unplug, the deadzone's exact zero and the axes held back after a mode switch
// or a dead-man press. The evdev reader is tested on a uinput pad in the V4L2 test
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

/// +0.0 exactly: not -0.0, not a residue.
bool plusZero(double v)
{
  return v == 0.0 && !std::signbit(v);
}

/// Every velocity of o is +0.0 exactly, and o was sent (not an update that sent nothing).
bool motionless(const t::PadOutput& o)
{
  for (double v : o.joint_velocity)
    if (!plusZero(v))
      return false;
  return o.twist && o.joints && plusZero(o.linear) && plusZero(o.angular);
}

/// The dead-man pressed with everything centred, as an operator does before moving a
/// stick: afterwards every axis acts at once.
t::PadState engaged(t::PadTeleop* pad, double now)
{
  const t::PadState s = withDeadman();
  pad->update(s, now);
  return s;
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
  t::PadState s = engaged(&pad, -0.2);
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
  t::PadState s = engaged(&pad, -0.1);
  s.axes[t::kPadLeftY] = -0.8;
  s.axes[t::kPadRightY] = 1.0;
  s.buttons[t::kPadY] = true;
  const t::PadOutput moving = pad.update(s, 0.0);
  ASSERT_TRUE(moving.twist);
  ASSERT_GT(moving.linear, 0.0);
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
  // The right stick pressed: the neck instead of the elbow (once the stick has been
  // centred since the press).
  s.buttons[t::kPadRightStick] = true;
  s.axes[t::kPadRightY] = 0.0;
  pad.update(s, 0.025);
  s.axes[t::kPadRightY] = -1.0;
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
  // Clicked again: drive mode, and the stick still down drives once it has been back.
  s.buttons[t::kPadLeftStick] = true;
  o = pad.update(s, 0.09);
  EXPECT_FALSE(pad.armMode());
  EXPECT_EQ(o.linear, 0.0);
  EXPECT_EQ(joint(o, t::Joint::kWaist), 0.0);
  s.axes[t::kPadLeftX] = s.axes[t::kPadLeftY] = 0.0;
  pad.update(s, 0.1);
  s.axes[t::kPadLeftY] = 1.0;
  o = pad.update(s, 0.11);
  EXPECT_DOUBLE_EQ(o.linear, -0.5);
  EXPECT_EQ(joint(o, t::Joint::kShoulder), 0.0);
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
  t::PadState s = engaged(&pad, -0.1);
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

TEST(Gamepad, TheDeadzoneIsExactlyZeroWithNoResidueAtItsEdge)
{
  for (const double dz : {0.0, 0.1, 0.15, 0.5, 0.9})
  {
    for (const double v : {0.0, -0.0, dz, -dz, dz - 1e-12, -(dz - 1e-12), dz + 1e-12, -(dz + 1e-12), dz + 1e-9,
                           std::nan(""), -std::nan(""), HUGE_VAL, -HUGE_VAL})
      EXPECT_TRUE(plusZero(t::applyDeadzone(v, dz))) << "dz " << dz << " v " << v << " -> " << t::applyDeadzone(v, dz);
    // Full travel is +-1 exactly, also a reading a little beyond it.
    EXPECT_EQ(t::applyDeadzone(1.0000001, dz), 1.0) << dz;
    EXPECT_EQ(t::applyDeadzone(-1.0000001, dz), -1.0) << dz;
    EXPECT_EQ(t::applyDeadzone(1.0, dz), 1.0) << dz;
    EXPECT_EQ(t::applyDeadzone(-1.0, dz), -1.0) << dz;
    // One count of an evdev stick past the edge is a real push, and it moves.
    EXPECT_GT(t::applyDeadzone(dz + 1.0 / 32768, dz), 0.0) << dz;
    EXPECT_LT(t::applyDeadzone(-(dz + 1.0 / 32768), dz), 0.0) << dz;
  }
}

TEST(Gamepad, NoResidueReachesTheCommandsInsideTheDeadzone)
{
  t::PadTeleopConfig c;
  c.deadzone = 0.15;
  t::PadTeleop pad(c);
  t::PadState s = engaged(&pad, 0.0);
  double now = 0.0;
  for (const double v : {0.15, -0.15, 0.15 - 1e-12, -0.15 + 1e-12, 0.15 + 1e-12, -0.15 - 1e-12, -0.0})
  {
    s.axes[t::kPadLeftX] = s.axes[t::kPadLeftY] = s.axes[t::kPadRightY] = v;
    const t::PadOutput o = pad.update(s, now += 0.2);  // past the period: published
    ASSERT_TRUE(o.twist && o.joints) << v;
    EXPECT_TRUE(motionless(o)) << v << ": " << o.linear << " m/s, " << o.angular << " rad/s";
  }
  // A diagonal: pushed full left to turn, its Y just inside (or a residue past) the
  // deadzone: the robot turns on the spot, it does not creep forward at the floor.
  s.axes[t::kPadRightY] = 0.0;
  for (const double y : {-0.15, -0.15 - 1e-12})
  {
    s.axes[t::kPadLeftX] = -1.0;
    s.axes[t::kPadLeftY] = y;
    const t::PadOutput o = pad.update(s, now += 0.2);
    EXPECT_TRUE(plusZero(o.linear)) << y << " -> " << o.linear;
    EXPECT_DOUBLE_EQ(o.angular, c.max_angular);
  }
  // The same in arm mode: the waist moves, the shoulder stays.
  s.axes[t::kPadLeftX] = s.axes[t::kPadLeftY] = 0.0;
  s.buttons[t::kPadLeftStick] = true;
  pad.update(s, now += 0.2);
  ASSERT_TRUE(pad.armMode());
  s.axes[t::kPadLeftX] = -1.0;
  s.axes[t::kPadLeftY] = 0.15 + 1e-12;
  const t::PadOutput o = pad.update(s, now += 0.2);
  EXPECT_TRUE(plusZero(joint(o, t::Joint::kShoulder))) << joint(o, t::Joint::kShoulder);
  EXPECT_DOUBLE_EQ(joint(o, t::Joint::kWaist), 0.3);
  EXPECT_TRUE(plusZero(o.linear) && plusZero(o.angular));
}

TEST(Gamepad, ClickingTheDeflectedLeftStickChangesModeButMovesNothingUntilRecentred)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  double now = 0.0;
  t::PadState s = engaged(&pad, now);
  const auto next = [&] { return pad.update(s, now += 0.2); };  // one period on: always sent
  // The click pushes the stick off centre: arm mode, and no waist or shoulder speed.
  s.buttons[t::kPadLeftStick] = true;
  s.axes[t::kPadLeftX] = -0.7;
  s.axes[t::kPadLeftY] = 0.6;
  t::PadOutput o = next();
  ASSERT_TRUE(pad.armMode());
  EXPECT_TRUE(motionless(o));
  // Still deflected, the click let go, then back only part of the way: still nothing.
  s.buttons[t::kPadLeftStick] = false;
  EXPECT_TRUE(motionless(next()));
  s.axes[t::kPadLeftX] = -0.3;
  EXPECT_TRUE(motionless(next()));
  // Back inside the deadzone, then pushed: it works, each axis as it comes back.
  s.axes[t::kPadLeftX] = -0.1;
  EXPECT_TRUE(motionless(next()));  // Y, still at 0.6, held back
  s.axes[t::kPadLeftX] = -1.0;
  o = next();
  EXPECT_DOUBLE_EQ(joint(o, t::Joint::kWaist), 0.3);
  EXPECT_TRUE(plusZero(joint(o, t::Joint::kShoulder)));
  s.axes[t::kPadLeftY] = 0.0;
  next();
  s.axes[t::kPadLeftY] = 1.0;
  EXPECT_DOUBLE_EQ(joint(next(), t::Joint::kShoulder), -0.3);
  // Back to drive mode with the stick deflected: no drive either, until recentred.
  s.presses[t::kPadLeftStick] = 1;  // a click within one poll
  o = next();
  ASSERT_FALSE(pad.armMode());
  EXPECT_TRUE(motionless(o));
  s.axes[t::kPadLeftX] = s.axes[t::kPadLeftY] = 0.0;
  next();
  s.axes[t::kPadLeftY] = -1.0;
  EXPECT_DOUBLE_EQ(next().linear, 0.5);
}

TEST(Gamepad, PressingOrReleasingTheDeflectedRightStickMovesNeitherElbowNorNeck)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  t::PadState s = engaged(&pad, 0.0);
  s.axes[t::kPadRightY] = -1.0;
  s.axes[t::kPadLeftY] = -1.0;  // driving meanwhile
  t::PadOutput o = pad.update(s, 0.02);
  ASSERT_DOUBLE_EQ(joint(o, t::Joint::kElbow), 0.3);
  // Pressed while up: the neck is selected and does not move, nor does the elbow.
  s.buttons[t::kPadRightStick] = true;
  o = pad.update(s, 0.04);
  EXPECT_TRUE(plusZero(joint(o, t::Joint::kNeck)) && plusZero(joint(o, t::Joint::kElbow)));
  EXPECT_DOUBLE_EQ(o.linear, 0.5) << "the left stick's meaning did not change: it keeps driving";
  EXPECT_TRUE(plusZero(joint(pad.update(s, 0.3), t::Joint::kNeck)));
  // Recentred (still pressed), then up: the neck.
  s.axes[t::kPadRightY] = 0.05;
  pad.update(s, 0.32);
  s.axes[t::kPadRightY] = -1.0;
  EXPECT_DOUBLE_EQ(joint(pad.update(s, 0.34), t::Joint::kNeck), 0.3);
  // Released while up: the elbow is selected again and waits for the centre too.
  s.buttons[t::kPadRightStick] = false;
  o = pad.update(s, 0.36);
  EXPECT_TRUE(plusZero(joint(o, t::Joint::kNeck)) && plusZero(joint(o, t::Joint::kElbow)));
  s.axes[t::kPadRightY] = 0.0;
  pad.update(s, 0.38);
  s.axes[t::kPadRightY] = 1.0;
  EXPECT_DOUBLE_EQ(joint(pad.update(s, 0.4), t::Joint::kElbow), -0.3);
}

TEST(Gamepad, ADeadmanPressWithAStickOffCentreMovesNothingUntilRecentred)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  t::PadState s = connected();
  s.axes[t::kPadLeftY] = -1.0;
  s.axes[t::kPadLeftX] = 0.5;
  s.axes[t::kPadRightY] = -0.9;
  pad.update(s, 0.0);
  s.buttons[t::kPadLB] = true;
  t::PadOutput o = pad.update(s, 0.1);
  ASSERT_TRUE(pad.active());
  EXPECT_TRUE(o.twist && o.joints);
  EXPECT_TRUE(motionless(o));
  EXPECT_TRUE(motionless(pad.update(s, 0.3)));
  // A NaN reading is no centre.
  s.axes[t::kPadLeftY] = std::nan("");
  EXPECT_TRUE(motionless(pad.update(s, 0.4)));
  s.axes[t::kPadLeftY] = -1.0;
  EXPECT_TRUE(motionless(pad.update(s, 0.5)));
  // The left stick's Y back and pushed again drives; X, still at 0.5, does not turn.
  s.axes[t::kPadLeftY] = 0.0;
  pad.update(s, 0.6);
  s.axes[t::kPadLeftY] = -1.0;
  o = pad.update(s, 0.7);
  EXPECT_DOUBLE_EQ(o.linear, 0.5);
  EXPECT_TRUE(plusZero(o.angular));
  EXPECT_TRUE(plusZero(joint(o, t::Joint::kElbow)));
  s.axes[t::kPadLeftX] = s.axes[t::kPadRightY] = 0.0;
  pad.update(s, 0.8);
  s.axes[t::kPadLeftX] = 1.0;
  s.axes[t::kPadRightY] = -1.0;
  o = pad.update(s, 0.9);
  EXPECT_DOUBLE_EQ(o.angular, -1.0);
  EXPECT_DOUBLE_EQ(joint(o, t::Joint::kElbow), 0.3);
  // Plugged in with the dead-man already held and the stick pushed: the same.
  pad.update(t::PadState(), 1.0);
  s.axes[t::kPadLeftY] = -1.0;
  EXPECT_TRUE(motionless(pad.update(s, 1.1)));
  // And the first update of all.
  t::PadTeleop fresh{t::PadTeleopConfig()};
  EXPECT_TRUE(motionless(fresh.update(s, 0.0)));
}

TEST(Gamepad, ATriggerHeldAtTheDeadmanPressRaisesNothingUntilLetGo)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  double now = 0.0;
  t::PadState s = connected();
  // The flippers' speed after one period (so always sent): +0.0 exactly, or as commanded.
  const auto flippers = [&]
  {
    const t::PadOutput o = pad.update(s, now += 0.2);
    EXPECT_TRUE(o.joints) << now;
    return joint(o, t::Joint::kFlippers);
  };
  s.axes[t::kPadRightTrigger] = 1.0;
  pad.update(s, now);
  s.buttons[t::kPadLB] = true;
  EXPECT_TRUE(plusZero(flippers()));
  EXPECT_TRUE(plusZero(flippers()));
  s.axes[t::kPadRightTrigger] = 0.6;  // eased, still past the 0.5 threshold
  EXPECT_TRUE(plusZero(flippers()));
  s.axes[t::kPadRightTrigger] = std::nan("");  // no release either
  EXPECT_TRUE(plusZero(flippers()));
  s.axes[t::kPadRightTrigger] = 1.0;
  EXPECT_TRUE(plusZero(flippers()));
  s.axes[t::kPadRightTrigger] = 0.3;  // let go
  EXPECT_TRUE(plusZero(flippers()));
  s.axes[t::kPadRightTrigger] = 1.0;
  EXPECT_DOUBLE_EQ(flippers(), 0.5);
  // RB (the flippers down), held at the dead-man press, lowers nothing either (issue
  // 30: it acted at once) until it has been let go; pressed again, it lowers.
  s = connected();
  s.buttons[t::kPadRB] = true;
  pad.update(s, now += 0.2);
  s.buttons[t::kPadLB] = true;
  EXPECT_TRUE(plusZero(flippers()));
  EXPECT_TRUE(plusZero(flippers()));
  EXPECT_TRUE(pad.heldBack());
  s.buttons[t::kPadRB] = false;
  EXPECT_TRUE(plusZero(flippers()));
  s.buttons[t::kPadRB] = true;
  EXPECT_DOUBLE_EQ(flippers(), -0.5);
}

TEST(Gamepad, GripperButtonsAndTheHeadlightHeldAtTheDeadmanPressDoNothingUntilPressedAgain)
{
  for (const std::size_t button : {t::kPadA, t::kPadY})
  {
    t::PadTeleop pad{t::PadTeleopConfig()};
    double now = 0.0;
    t::PadState s = connected();
    s.buttons[button] = true;
    pad.update(s, now);
    s.buttons[t::kPadLB] = true;
    for (int i = 0; i < 3; ++i)
    {
      const t::PadOutput o = pad.update(s, now += 0.2);
      EXPECT_TRUE(o.gripper) << button;
      EXPECT_EQ(o.gripper_direction, 0) << "button " << button << " held at the dead-man press moved the gripper";
    }
    s.buttons[button] = false;
    EXPECT_EQ(pad.update(s, now += 0.2).gripper_direction, 0);
    s.buttons[button] = true;
    EXPECT_EQ(pad.update(s, now += 0.2).gripper_direction, button == t::kPadA ? 1 : -1) << "a fresh press works";
  }
  // B pressed in the same poll as the dead-man: no toggle; a press after it toggles.
  t::PadTeleop pad{t::PadTeleopConfig()};
  t::PadState s = withDeadman();
  s.buttons[t::kPadB] = true;
  s.presses[t::kPadB] = 1;
  EXPECT_FALSE(pad.update(s, 0.0).toggle_headlight);
  s.buttons[t::kPadB] = false;
  pad.update(s, 0.1);
  s.buttons[t::kPadB] = true;
  s.presses[t::kPadB] = 2;
  EXPECT_TRUE(pad.update(s, 0.2).toggle_headlight);
}

// The GUI's Re-arm (issue 30): a pad whose dead-man and stick were held through the
// e-stop moves nothing after the release until the dead-man is let go and pressed
// again, and the stick then only once it has been centred.
TEST(Gamepad, AfterAnEStopOnlyAFreshDeadmanPressWithTheSticksCentredMoves)
{
  t::PadTeleop pad{t::PadTeleopConfig()};
  double now = 0.0;
  engaged(&pad, now);
  t::PadState s = withDeadman();
  s.axes[t::kPadLeftY] = -1.0;  // full forward
  EXPECT_GT(pad.update(s, now += 0.1).linear, 0.0);
  pad.requireNewDeadmanPress();  // latched, then re-armed
  for (int i = 0; i < 5; ++i)
    EXPECT_FALSE(pad.update(s, now += 0.1).linear > 0.0) << "the held pad drove after the release";
  EXPECT_FALSE(pad.active());
  EXPECT_TRUE(pad.waitingForNewDeadmanPress());
  s.buttons[t::kPadLB] = false;  // let go
  EXPECT_TRUE(allZero(pad.update(s, now += 0.1)));
  EXPECT_FALSE(pad.waitingForNewDeadmanPress());
  s.buttons[t::kPadLB] = true;  // pressed again, the stick still forward: held back
  EXPECT_TRUE(plusZero(pad.update(s, now += 0.2).linear));
  s.axes[t::kPadLeftY] = 0.0;  // centred
  pad.update(s, now += 0.2);
  s.axes[t::kPadLeftY] = -1.0;
  EXPECT_GT(pad.update(s, now += 0.2).linear, 0.0) << "a fresh press with the stick centred drives";
}
