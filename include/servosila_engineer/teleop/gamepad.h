// A game pad (Xbox 360 or compatible) turned into the robot's commands, without ROS
// or Qt: teleop_gui and gamepad_teleop share it. The reader (evdev_gamepad.h) fills a
// PadState; PadTeleop decides what to publish.
//
// The layout is the Linux joystick API's numbering of an Xbox 360 pad (xpad), which is
// also the robot's own packet (../shared/spec/servosila.md): its AXIS[4] is the right
// stick's Y, AXIS[5] the right trigger, BUTTON[5] the right bumper, BUTTON[0] / [3]
// A / Y, BUTTON[1] B, BUTTON[9] / [10] the sticks' clicks. The mapping follows it:
//  - hold LB (the dead-man) for anything to move; letting go stops everything;
//  - left stick: drive (up forward, left turns left); in arm mode, waist (left +) and
//    shoulder (up +): the left stick's click toggles arm mode, as BUTTON[9] switches
//    AXIS[0]/[1] to the waist and shoulder;
//  - right stick Y: the elbow (up +), or the neck (up +) while the right stick is
//    pressed, as BUTTON[10] does;
//  - RT raises the flippers, RB lowers them;
//  - A opens the gripper, Y closes it;
//  - B toggles the headlight.
// Velocities are signed: a joint's scale is the rad/s at full deflection, and a
// negative scale reverses it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "servosila_engineer/teleop/arm_controller.h"

namespace servosila_engineer
{
namespace teleop
{
enum PadAxis : std::size_t
{
  kPadLeftX = 0,    ///< -1 left .. 1 right
  kPadLeftY,        ///< -1 up .. 1 down (as the joystick API)
  kPadLeftTrigger,  ///< 0 released .. 1 pulled
  kPadRightX,
  kPadRightY,
  kPadRightTrigger,
  kNumPadAxes
};

enum PadButton : std::size_t
{
  kPadA = 0,
  kPadB,
  kPadX,
  kPadY,
  kPadLB,
  kPadRB,
  kPadBack,
  kPadStart,
  kPadGuide,
  kPadLeftStick,
  kPadRightStick,
  kNumPadButtons
};

/// What the pad shows now. A disconnected pad is all neutral.
struct PadState
{
  bool connected = false;
  std::array<double, kNumPadAxes> axes{};
  std::array<bool, kNumPadButtons> buttons{};
  /// Presses counted since the pad was connected: a click shorter than the caller's
  /// poll (down and up within one read) still counts once.
  std::array<std::uint32_t, kNumPadButtons> presses{};
};

struct PadTeleopConfig
{
  std::size_t deadman_button = kPadLB;
  double max_linear = 0.5;   ///< m/s at full stick
  double max_angular = 1.0;  ///< rad/s at full stick
  /// rad/s at full deflection, by Joint (the flippers: on or off, this speed).
  std::array<double, kNumJoints> joint_scale = {0.3, 0.3, 0.3, 0.3, 0.5};
  /// Of the stick's travel, per axis: |stick| <= this gives exactly 0 (applyDeadzone);
  /// it is also what "centred" means after a mode switch or a dead-man press.
  double deadzone = 0.15;
  double period = 0.1;  ///< s: an active command is published again this often
};

/// Empty if valid, else the first bad field and why.
std::string validate(const PadTeleopConfig& config);

/// What to publish after an update: each part only when its flag says so.
struct PadOutput
{
  bool twist = false;
  double linear = 0.0, angular = 0.0;  ///< m/s, rad/s (left +)
  bool joints = false;
  std::array<double, kNumJoints> joint_velocity{};  ///< rad/s, by Joint
  bool gripper = false;
  int gripper_direction = 0;      ///< 1 open, -1 close, 0 stop
  bool toggle_headlight = false;  ///< B was pressed (with the dead-man held)
};

/// The dead-man and the republishing, as DriveInput does for the GUI's controls:
///  - while the pad is connected and the dead-man is held, the commands go out at
///    once on every change and again every period;
///  - when the dead-man is let go, or the pad is unplugged, one zero of each (twist,
///    all five joints, gripper) goes out, then nothing, so other sources can take
///    over;
///  - arm mode is dropped when the pad is unplugged.
///
/// No motion from a change of meaning. Clicking a stick deflects it, and a stick can
/// be off centre when the dead-man goes down, so after such a change an axis gives
/// exactly 0 until it has been back inside the deadzone (a finite reading that
/// applyDeadzone makes 0) at least once since; from then on it works as usual. An
/// axis centred in the update of the change is not held back at all; one pushed in
/// that same update (one poll) is, as the state cannot tell it from one pushed before.
/// The changes, and the axes they hold back:
///  - the dead-man going down (also: the pad plugged in, or the first update, with it
///    held): every axis used (both of the left stick, the right stick's Y, RT);
///  - a click of the left stick (the arm-mode toggle; any click, also two within one
///    poll that leave the mode as it was): the left stick's X and Y;
///  - the right stick pressed or released (its Y between the elbow and the neck),
///    or clicked within one poll: the right stick's Y.
/// For RT (the flippers up, on above 0.5), "centred" is "at or below 0.5": a trigger
/// held at the change does nothing until it is let go. A NaN reading is never
/// centred. An axis whose meaning a change does not touch keeps working (the left
/// stick keeps driving across a right-stick click).
/// The buttons that move something get the same hold-back when the dead-man goes down
/// (issue 30: held then, they acted at once): RB (the flippers down), A and Y (the
/// gripper) give nothing until they have been let go at least once since; a press of B
/// (the headlight) in the update of the change does not toggle it. A button pressed
/// after the dead-man works at once, as always.
class PadTeleop
{
public:
  explicit PadTeleop(const PadTeleopConfig& config);

  /// A new state (an event) or only the clock (state unchanged) at time now (s).
  PadOutput update(const PadState& state, double now);

  bool active() const { return active_; }
  bool armMode() const { return arm_mode_; }
  /// Whether an axis or a button is held back now, waiting to be centred or let go after
  /// a change (while the dead-man is up nothing moves anyway; this is then the state at
  /// the last change).
  bool heldBack() const;
  const PadTeleopConfig& config() const { return config_; }
  /// After an e-stop (the GUI's latch and its Re-arm): nothing moves until the dead-man
  /// has been let go and pressed again, and then, as at any dead-man press, each axis
  /// and button only once it has been centred or let go. A pad kept held through the
  /// e-stop therefore never drives by itself after the release (issue 30).
  void requireNewDeadmanPress() { wait_deadman_release_ = true; }
  bool waitingForNewDeadmanPress() const { return wait_deadman_release_; }
  /// The drive limits (the GUI's sliders); values < 0 or non-finite are ignored.
  void setDriveLimits(double max_linear, double max_angular);

private:
  PadOutput command(const PadState& s) const;
  /// Presses of button b since the last update (a rising edge, or the press count).
  std::uint32_t pressed(const PadState& s, std::size_t b) const;
  /// Holds back the axes whose meaning changes in this update (see the class), and
  /// lets go of those that are centred now. Before last_ = s.
  void holdBackChangedAxes(const PadState& s, bool deadman_down, bool left_click);
  /// Button b of s pressed, and not held back since the dead-man went down.
  bool buttonDown(const PadState& s, std::size_t b) const;
  /// Whether axis a of s is centred: inside the deadzone (sticks), not pulled (RT).
  bool centred(const PadState& s, std::size_t a) const;

  PadTeleopConfig config_;
  PadState last_;
  bool active_ = false;
  bool arm_mode_ = false;
  bool wait_deadman_release_ = false;  // requireNewDeadmanPress(): the dead-man counts as up until let go
  /// By PadAxis: true while the axis is held back (gives 0) after a change.
  std::array<bool, kNumPadAxes> held_back_{};
  /// By PadButton: true while RB, A or Y is held back (not pressed) after the dead-man
  /// went down with it held.
  std::array<bool, kNumPadButtons> button_held_back_{};
  double last_sent_ = -1e9;
  PadOutput last_output_;
};

/// A rescaled value below this (of full deflection) is 0: finer than any pad resolves
/// (evdev sticks: 1/32768), so a reading that is the deadzone up to rounding gives 0,
/// not a 1e-12 residue that the bridge would raise to its 0.2 m/s (rad/s) floor.
constexpr double kMinPadOutput = 1e-6;

/// A stick value (-1..1) with the deadzone (in [0, 1)) taken out, per axis:
///  - |v| <= deadzone: exactly +0.0 (never -0.0);
///  - outside: rescaled to 0..1 with v's sign, so the edge is 0 and full travel is
///    +-1 exactly; a result below kMinPadOutput is +0.0 too;
///  - v beyond +-1 counts as +-1; a NaN or infinite v gives 0.
/// The deadzone is a square, not a circle: each axis of a stick is zero inside its own
/// deadzone whatever the other does, so a stick pushed sideways to turn, with its Y
/// inside, turns without driving. (A radial deadzone would give each axis a share of
/// any push beyond it, which the bridge's floor then turns into 0.2 m/s.) An axis just
/// past its deadzone gives a small value, which the bridge raises to its floor: that
/// is the floor's, as for any small push.
double applyDeadzone(double v, double deadzone);

}  // namespace teleop
}  // namespace servosila_engineer
