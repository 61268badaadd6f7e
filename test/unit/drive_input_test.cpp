// The GUI's driving logic (no Qt, no ROS): rates, the zero on release, the e-stop latch,
// the joystick's deadzone, focus loss; the E-STOP station (confirmation, release); the
// topics' defaults.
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
  r.in.setJoystickDeadzone(0.0);  // the plain scaling (the deadzone: below)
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

TEST(DriveInput, JoystickDeadzoneIsExactlyZeroPerAxisAndRescaledOutside)
{
  Rig r;
  EXPECT_DOUBLE_EQ(r.in.joystickDeadzone(), 0.1) << "~joystick_deadzone's default";
  r.in.setLimits(0.5, 1.0);
  // A click near the centre: exactly zero on both axes (the bridge would raise any
  // residue to its 0.2 floor), and republished as a zero while held.
  r.in.setJoystick(0.07, -0.09, true, r.now);
  ASSERT_EQ(r.sent.size(), 1u);
  EXPECT_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_EQ(r.sent.back().v.angular, 0.0);
  EXPECT_FALSE(std::signbit(r.sent.back().v.linear)) << "not even -0.0";
  // Per axis: straight ahead with a small sideways wobble does not turn at all.
  r.in.setJoystick(0.08, 0.9, true, r.now);
  EXPECT_EQ(r.sent.back().v.angular, 0.0);
  EXPECT_NEAR(r.sent.back().v.linear, 0.5 * (0.9 - 0.1) / 0.9, 1e-12);
  // Just outside: a small command (no jump); the rim: the full limit.
  r.in.setJoystick(0.0, 0.1 + 0.009, true, r.now);
  EXPECT_NEAR(r.sent.back().v.linear, 0.5 * 0.01, 1e-12);
  r.in.setJoystick(-1.0, -1.0, true, r.now);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, -0.5);
  EXPECT_DOUBLE_EQ(r.sent.back().v.angular, 1.0);
  // The edge itself is inside.
  r.in.setJoystick(0.1, -0.1, true, r.now);
  EXPECT_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_EQ(r.sent.back().v.angular, 0.0);
  // Out-of-range deadzones are refused; 0 turns it off.
  r.in.setJoystickDeadzone(1.0);
  r.in.setJoystickDeadzone(-0.1);
  r.in.setJoystickDeadzone(NAN);
  EXPECT_DOUBLE_EQ(r.in.joystickDeadzone(), 0.1);
  r.in.setJoystickDeadzone(0.0);
  r.in.setJoystick(0.0, 0.05, true, r.now);
  EXPECT_DOUBLE_EQ(r.sent.back().v.linear, 0.025);
}

TEST(DriveInput, FocusLostReleasesEverythingWithOneZeroEvenWhenIdle)
{
  Rig r;
  // Idle: one zero anyway, then silence.
  r.in.focusLost(r.now);
  ASSERT_EQ(r.sent.size(), 1u);
  EXPECT_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_EQ(r.sent.back().v.angular, 0.0);
  r.run(1.0);
  EXPECT_EQ(r.sent.size(), 1u);
  // W and A held, and the joystick: one zero, and nothing the clock republishes.
  r.in.setKey(DriveKey::kForward, true, r.now);
  r.in.setKey(DriveKey::kLeft, true, r.now);
  r.in.setJoystick(0.0, 1.0, true, r.now);
  r.run(0.35);
  const std::size_t before = r.sent.size();
  r.in.focusLost(r.now);
  ASSERT_EQ(r.sent.size(), before + 1) << "exactly one zero";
  EXPECT_EQ(r.sent.back().v.linear, 0.0);
  EXPECT_EQ(r.sent.back().v.angular, 0.0);
  EXPECT_FALSE(r.in.active());
  r.run(1.0);
  EXPECT_EQ(r.sent.size(), before + 1);
  // The releases that went elsewhere come back late, or an auto-repeat's press of a
  // key that was held: nothing moves until a key goes down anew.
  r.in.setKey(DriveKey::kForward, false, r.now);
  r.in.setKey(DriveKey::kLeft, false, r.now);
  r.in.setJoystick(0.0, 0.0, false, r.now);
  r.run(0.5);
  EXPECT_EQ(r.sent.size(), before + 1);
  r.in.setKey(DriveKey::kBackward, true, r.now);
  ASSERT_EQ(r.sent.size(), before + 2);
  EXPECT_LT(r.sent.back().v.linear, 0.0);
  // E-stopped: the latch sent its zero; focus loss sends nothing more.
  r.in.emergencyStop(r.now);
  const std::size_t latched = r.sent.size();
  r.in.focusLost(r.now);
  r.run(0.5);
  EXPECT_EQ(r.sent.size(), latched);
}

TEST(ArmInput, FocusLostSendsOneZeroOfEveryJointAndTheGripperEvenWhenIdle)
{
  ArmRig r;
  r.in.focusLost(r.now);
  ASSERT_EQ(r.joints.size(), 1u);
  EXPECT_TRUE(allZero(r.joints.back().second));
  ASSERT_EQ(r.gripper.size(), 1u);
  EXPECT_EQ(r.gripper.back().second, 0);
  r.run(1.0);
  EXPECT_EQ(r.joints.size(), 1u);
  EXPECT_EQ(r.gripper.size(), 1u);
  // Held: the shoulder and the gripper; focus lost: one zero of all five and one 0.
  r.in.setHold(tj::Joint::kShoulder, 1, r.now);
  r.in.setGripperHold(-1, r.now);
  r.run(0.25);
  const std::size_t j = r.joints.size(), g = r.gripper.size();
  r.in.focusLost(r.now);
  ASSERT_EQ(r.joints.size(), j + 1);
  ASSERT_EQ(r.joints.back().second.size(), 5u);
  EXPECT_TRUE(allZero(r.joints.back().second));
  ASSERT_EQ(r.gripper.size(), g + 1);
  EXPECT_EQ(r.gripper.back().second, 0);
  EXPECT_FALSE(r.in.jointsActive());
  EXPECT_EQ(r.in.gripperCommand(), 0);
  r.run(1.0);
  // A late let-go changes nothing; a new hold moves.
  r.in.setHold(tj::Joint::kShoulder, 0, r.now);
  r.in.setGripperHold(0, r.now);
  r.run(0.3);
  EXPECT_EQ(r.joints.size(), j + 1);
  EXPECT_EQ(r.gripper.size(), g + 1);
  r.in.setHold(tj::Joint::kNeck, -1, r.now);
  EXPECT_EQ(r.joints.size(), j + 2);
  // E-stopped: nothing more.
  r.in.emergencyStop(r.now);
  const std::size_t jl = r.joints.size(), gl = r.gripper.size();
  r.in.focusLost(r.now);
  EXPECT_EQ(r.joints.size(), jl);
  EXPECT_EQ(r.gripper.size(), gl);
}

// EStopStation: the GUI's E-STOP against the bridge's e_stop_state.
#include "servosila_engineer/gui/estop_station.h"

namespace
{
struct StationRig
{
  std::vector<double> engages;  // times of "true on e_stop"
  int releases = 0;
  std::uint64_t asked = 0;  // the generation of the last release asked for
  double now = 0.0;
  EStopStation st{[this] { engages.push_back(now); },
                  [this](std::uint64_t generation)
                  {
                    ++releases;
                    asked = generation;
                  }};
  // The answer to the last release asked for.
  void answer(bool ok, const std::string& message) { st.releaseDone(asked, ok, message); }
  void run(double seconds)
  {
    const double end = now + seconds;
    while (now < end - 1e-9)
    {
      now += 0.02;  // the window's 20 ms timer
      st.tick(now);
    }
  }
};
using S = EStopStation::State;
}  // namespace

TEST(EStopStation, EngageResendsEveryTenthUntilConfirmedAndSaysNotConfirmedAfterHalfASecond)
{
  StationRig r;
  EXPECT_EQ(r.st.state(), S::kReady);
  EXPECT_FALSE(r.st.latched());
  r.st.engage(r.now);
  ASSERT_EQ(r.engages.size(), 1u) << "at once";
  EXPECT_EQ(r.st.state(), S::kEngaging);
  EXPECT_TRUE(r.st.latched());
  r.st.bridgeState(false);  // the bridge's latched state from before the press
  EXPECT_EQ(r.st.state(), S::kEngaging);
  r.run(0.44);
  EXPECT_EQ(r.st.state(), S::kEngaging);
  r.run(0.1);
  EXPECT_EQ(r.st.state(), S::kNotConfirmed);
  r.run(0.46);  // 1 s in all: re-sent every 0.1 s all along
  EXPECT_GE(r.engages.size(), 10u);
  EXPECT_LE(r.engages.size(), 11u);
  for (std::size_t i = 1; i < r.engages.size(); ++i)
    EXPECT_NEAR(r.engages[i] - r.engages[i - 1], 0.1, 0.021);
  // Escape again: re-sent, the timeout not restarted.
  r.st.engage(r.now);
  EXPECT_EQ(r.st.state(), S::kNotConfirmed);
  // A release is not offered before the bridge confirms.
  EXPECT_FALSE(r.st.requestRelease(r.now + 5.0));
  EXPECT_EQ(r.releases, 0);
  // Confirmed: latched, no more re-sending.
  r.st.bridgeState(true);
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_TRUE(r.st.engagedHere());
  const std::size_t n = r.engages.size();
  r.run(1.0);
  EXPECT_EQ(r.engages.size(), n);
}

TEST(EStopStation, ReleaseIsTheBridgesAndAFailureStaysLatched)
{
  StationRig r;
  r.st.engage(r.now);
  r.st.bridgeState(true);
  // A double click on E-STOP does not undo itself.
  r.run(0.3);
  EXPECT_FALSE(r.st.requestRelease(r.now));
  EXPECT_EQ(r.releases, 0);
  r.run(1.0);
  ASSERT_TRUE(r.st.requestRelease(r.now));
  EXPECT_EQ(r.releases, 1);
  EXPECT_EQ(r.st.state(), S::kReleasing);
  EXPECT_TRUE(r.st.latched());
  EXPECT_FALSE(r.st.requestRelease(r.now)) << "one at a time";
  EXPECT_EQ(r.releases, 1);
  // The bridge refuses: latched, with its reason.
  r.answer(false, "refused: a source is still commanding");
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_EQ(r.st.error(), "refused: a source is still commanding");
  r.answer(true, "");  // an answer nobody asked for: ignored
  EXPECT_EQ(r.st.state(), S::kLatched);
  // Again; the bridge's false may come before or after the answer.
  ASSERT_TRUE(r.st.requestRelease(r.now));
  r.st.bridgeState(false);
  EXPECT_EQ(r.st.state(), S::kReleasing);
  r.answer(true, "e-stop released");
  EXPECT_EQ(r.st.state(), S::kReady);
  EXPECT_FALSE(r.st.latched());
  EXPECT_TRUE(r.st.error().empty());
  const std::size_t n = r.engages.size();
  r.run(1.0);
  EXPECT_EQ(r.engages.size(), n) << "released: nothing sent";
  // A failure without a message still says something.
  r.st.bridgeState(true);
  ASSERT_TRUE(r.st.requestRelease(r.now));
  r.answer(false, "");
  EXPECT_FALSE(r.st.error().empty());
}

TEST(EStopStation, TheBridgeEngagedElsewhereLatchesAndItsReleaseUnlatches)
{
  StationRig r;
  r.st.bridgeState(true);  // move_base's operator, or the heartbeat's silence
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_FALSE(r.st.engagedHere());
  EXPECT_TRUE(r.st.requestRelease(r.now)) << "no guard: this station did not just engage";
  r.answer(true, "");
  EXPECT_EQ(r.st.state(), S::kReady);
  // Engaged here and confirmed, then released by another station: this one follows
  // the bridge (its state is the robot's).
  r.st.engage(r.now);
  r.st.bridgeState(true);
  r.st.bridgeState(false);
  EXPECT_EQ(r.st.state(), S::kReady);
  EXPECT_TRUE(r.engages.size() == 1u);
  // Engaging while the bridge already says engaged: confirmed at once.
  r.st.bridgeState(true);
  r.answer(true, "");
  r.st.engage(r.now);
  EXPECT_EQ(r.st.state(), S::kLatched);
}

TEST(EStopStation, AnEngageDuringAReleaseWinsOverItsAnswer)
{
  StationRig r;
  r.st.bridgeState(true);
  ASSERT_TRUE(r.st.requestRelease(r.now));
  r.st.engage(r.now);  // Escape while the release is on its way
  EXPECT_EQ(r.st.state(), S::kEngaging) << "the bridge's engaged may be undone by the release";
  r.answer(true, "e-stop released");
  EXPECT_TRUE(r.st.latched());
  // The bridge did release: its false, and the re-sending engages it again.
  r.st.bridgeState(false);
  EXPECT_TRUE(r.st.latched());
  const std::size_t n = r.engages.size();
  r.run(0.25);
  EXPECT_GE(r.engages.size(), n + 2) << "re-sent";
  r.st.bridgeState(true);
  EXPECT_EQ(r.st.state(), S::kLatched);
  // The same with a refused release: the bridge stayed engaged, which confirms.
  r.run(2.0);
  ASSERT_TRUE(r.st.requestRelease(r.now));
  r.st.engage(r.now);
  r.answer(false, "refused");
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_TRUE(r.st.error().empty()) << "the engage since is what counts";
}

// A bridge that takes the ~release call and never answers: after 3 s it counts as
// refused, still latched; the late answer is dropped, also once another release is
// on its way.
TEST(EStopStation, AReleaseThatNeverAnswersTimesOutIntoARefusalAndStaysLatched)
{
  StationRig r;
  r.st.setReleaseName("/robot/teleop_bridge/release");
  r.st.engage(r.now);
  r.st.bridgeState(true);
  r.run(1.5);  // past the guard
  ASSERT_TRUE(r.st.requestRelease(r.now));
  const std::uint64_t first = r.asked;
  r.run(2.9);
  EXPECT_EQ(r.st.state(), S::kReleasing) << "not before 3 s";
  r.run(0.2);
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_TRUE(r.st.engagedHere());
  EXPECT_EQ(r.st.error(), "no answer from /robot/teleop_bridge/release within 3 s");
  EXPECT_TRUE(r.st.canRequestRelease()) << "it may be asked again";
  // The late answer changes nothing: still latched, the timeout's reason kept.
  r.st.releaseDone(first, true, "e-stop released");
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_TRUE(r.st.engagedHere());
  EXPECT_EQ(r.st.error(), "no answer from /robot/teleop_bridge/release within 3 s");
  // Asked again: the first one's late answer is not this one's.
  ASSERT_TRUE(r.st.requestRelease(r.now));
  EXPECT_NE(r.asked, first);
  r.st.releaseDone(first, true, "e-stop released");
  EXPECT_EQ(r.st.state(), S::kReleasing) << "an older release's answer";
  r.answer(false, "refused: a source is still commanding");
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_EQ(r.st.error(), "refused: a source is still commanding");
  // If the bridge does release later (the call went through after all), its state
  // says so, and that is followed: unlatched, the old reason gone.
  r.st.bridgeState(false);
  EXPECT_EQ(r.st.state(), S::kReady);
  EXPECT_TRUE(r.st.error().empty());
  const std::size_t n = r.engages.size();
  r.run(1.0);
  EXPECT_EQ(r.engages.size(), n) << "released: nothing sent";
}

// Engaged elsewhere, a release asked, then E-STOP here, and the release never
// answers: the timeout says nothing (the engage is what counts), the station keeps
// re-sending until the bridge's own word confirms (the hung release may yet go
// through, and then the re-sending engages the bridge again).
TEST(EStopStation, AnEngageDuringAReleaseThatNeverAnswersKeepsResendingUntilConfirmed)
{
  StationRig r;
  r.st.bridgeState(true);
  ASSERT_TRUE(r.st.requestRelease(r.now));
  r.st.engage(r.now);
  ASSERT_EQ(r.engages.size(), 1u) << "at once";
  r.run(3.5);
  EXPECT_EQ(r.st.state(), S::kNotConfirmed);
  EXPECT_TRUE(r.st.error().empty());
  EXPECT_GE(r.engages.size(), 30u) << "re-sent all along";
  r.st.bridgeState(false);  // the hung release went through after all
  EXPECT_TRUE(r.st.latched());
  r.st.bridgeState(true);  // and the re-sent true engaged it again
  EXPECT_EQ(r.st.state(), S::kLatched);
  EXPECT_TRUE(r.st.engagedHere());
}

// The topics' defaults: the bridge's "gui" and `gamepad` sources.
#include "servosila_engineer/gui/link_topics.h"

TEST(LinkTopics, DefaultsAreTheGuiAndPadSourcesBesideCmdVel)
{
  const LinkTopics t = resolved(LinkTopics());
  EXPECT_EQ(t.cmd_vel, "gui_vel");
  EXPECT_EQ(t.joint, "gui_joint_velocity_cmd");
  EXPECT_EQ(t.gripper, "gui_gripper_cmd");
  EXPECT_EQ(t.pad_cmd_vel, "joy_vel");
  EXPECT_EQ(t.pad_joint, "joy_joint_velocity_cmd");
  EXPECT_EQ(t.pad_gripper, "joy_gripper_cmd");
  EXPECT_EQ(t.telemetry, "telemetry");
  EXPECT_EQ(t.bridge, "teleop_bridge");
  EXPECT_EQ(releaseService(t), "teleop_bridge/release");
  EXPECT_EQ(heartbeatParameter(t), "teleop_bridge/e_stop_heartbeat_timeout");
  EXPECT_EQ(siblingTopic(t.cmd_vel, "e_stop"), "e_stop");

  LinkTopics r;
  r.cmd_vel = " /robot/gui_vel ";
  r.gripper = "/elsewhere/grip";
  const LinkTopics rr = resolved(r);
  EXPECT_EQ(rr.cmd_vel, "/robot/gui_vel");
  EXPECT_EQ(rr.joint, "/robot/gui_joint_velocity_cmd");
  EXPECT_EQ(rr.gripper, "/elsewhere/grip");
  EXPECT_EQ(rr.pad_cmd_vel, "/robot/joy_vel");
  EXPECT_EQ(rr.bridge, "/robot/teleop_bridge");
  EXPECT_EQ(siblingTopic(rr.cmd_vel, "e_stop_state"), "/robot/e_stop_state");
  r.bridge = "/base/bridge";
  EXPECT_EQ(resolved(r).bridge, "/base/bridge") << "absolute: as it is";
  r.cmd_vel = "";
  EXPECT_EQ(resolved(r).cmd_vel, "gui_vel") << "empty: the default";
  EXPECT_EQ(siblingTopic("~gui_vel", "e_stop"), "~e_stop");
}
