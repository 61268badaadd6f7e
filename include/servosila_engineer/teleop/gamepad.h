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
  double deadzone = 0.15;  ///< |stick| below this is 0; the rest is rescaled to 0..1
  double period = 0.1;     ///< s: an active command is published again this often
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
class PadTeleop
{
public:
  explicit PadTeleop(const PadTeleopConfig& config);

  /// A new state (an event) or only the clock (state unchanged) at time now (s).
  PadOutput update(const PadState& state, double now);

  bool active() const { return active_; }
  bool armMode() const { return arm_mode_; }
  const PadTeleopConfig& config() const { return config_; }
  /// The drive limits (the GUI's sliders); values < 0 or non-finite are ignored.
  void setDriveLimits(double max_linear, double max_angular);

private:
  PadOutput command(const PadState& s) const;
  /// Presses of button b since the last update (a rising edge, or the press count).
  std::uint32_t pressed(const PadState& s, std::size_t b) const;

  PadTeleopConfig config_;
  PadState last_;
  bool active_ = false;
  bool arm_mode_ = false;
  double last_sent_ = -1e9;
  PadOutput last_output_;
};

/// A stick value with the dead zone taken out: 0 inside it, rescaled to +-1 outside.
double applyDeadzone(double v, double deadzone);

}  // namespace teleop
}  // namespace servosila_engineer
