// The operator's driving controls turned into cmd_vel, the way rqt_robot_steering does
// it, plus a latched e-stop. ROS- and Qt-free: the GUI feeds it events and a 10 Hz
// clock, and publishes what it returns.
//  - While a control is active (the joystick held, or a drive key down), the command
//    goes out at once on every change and again every 0.1 s.
//  - When the last control goes inactive, one zero goes out, then nothing, so that other
//    sources can take over.
//  - stop() (Space) releases every control and sends one zero, even if this GUI was
//    not driving.
//  - focusLost() (the window lost the keyboard): the same as stop(), so that a control
//    whose release went to another window cannot keep the robot driving.
//  - emergencyStop() (the big button, Escape): one zero at once, then nothing at all,
//    whatever the controls do, until rearm().
//  - Changing a limit never publishes by itself; it scales the next commands.
//  - The joystick has a deadzone per axis (a fraction of its radius): inside it that
//    axis commands exactly 0, outside it the rest of the axis is rescaled to [0, 1].
//    Per axis, not radial: the bridge raises any non-zero speed to its floor (0.2 m/s,
//    0.2 rad/s), so a small sideways residue while pushing straight ahead would turn
//    the robot at 0.2 rad/s.
#pragma once

#include <functional>

namespace servosila_engineer
{
namespace gui
{
struct Velocity
{
  double linear = 0.0;   ///< m/s, forward +
  double angular = 0.0;  ///< rad/s, left (counter-clockwise) +
};

enum class DriveKey
{
  kForward,
  kBackward,
  kLeft,
  kRight
};

/// ~joystick_deadzone's default: 0.1 of the joystick's radius.
constexpr double kDefaultJoystickDeadzone = 0.1;

class DriveInput
{
public:
  using Sink = std::function<void(const Velocity&)>;
  /// sink receives every command to publish; period is the republish period (s).
  explicit DriveInput(Sink sink, double period = 0.1);

  /// Limits (>= 0; others are ignored). They never publish by themselves.
  void setLimits(double max_linear, double max_angular);
  double maxLinear() const { return max_linear_; }
  double maxAngular() const { return max_angular_; }
  /// The joystick's deadzone per axis, in [0, 1) of its radius (others are ignored).
  void setJoystickDeadzone(double fraction);
  double joystickDeadzone() const { return deadzone_; }

  /// The joystick: x right +, y up (forward) +, each clamped to [-1, 1]; held false
  /// re-centres it (a release), which is a stop.
  void setJoystick(double x, double y, bool held, double now);
  /// A drive key pressed (down) or released.
  void setKey(DriveKey key, bool down, double now);
  /// Space: every control released, one zero.
  void stop(double now);
  /// The window lost the keyboard: every control released and one zero, even if none
  /// was active (nothing while e-stopped). A later release changes nothing, and only a
  /// new press or drag drives again.
  void focusLost(double now) { stop(now); }
  void emergencyStop(double now);
  void rearm();
  bool emergencyStopped() const { return estop_; }

  /// The clock (10 Hz or faster): republishes an active command when it is due.
  void tick(double now);

  /// What the controls ask for now (zero when inactive or e-stopped).
  Velocity command() const;
  /// A control is active (and the e-stop not latched).
  bool active() const;

private:
  void update(double now, bool changed);
  void send(const Velocity& v, double now);

  Sink sink_;
  double period_;
  double max_linear_ = 0.5, max_angular_ = 1.0;
  double deadzone_ = kDefaultJoystickDeadzone;
  double jx_ = 0.0, jy_ = 0.0;
  bool joystick_held_ = false;
  bool keys_[4] = {false, false, false, false};
  bool estop_ = false;
  bool was_active_ = false;
  double last_sent_ = -1e9;
};

}  // namespace gui
}  // namespace servosila_engineer
