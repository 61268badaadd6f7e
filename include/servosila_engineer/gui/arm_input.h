// The operator's arm controls turned into joint_velocity_cmd and gripper_cmd, the way
// DriveInput does it for cmd_vel. ROS- and Qt-free: the GUI feeds it holds (a button
// or a key down = -1 or +1, up = 0) and a clock, and publishes what it returns.
//  - While any joint is held, all five velocities (rad/s, the held ones at +-speed,
//    the others 0) go out at once on every change and again every period, so the
//    bridge's per-joint watchdog stays fed.
//  - When the last joint is let go, one zero of all five, then nothing.
//  - The gripper likewise: its direction while held and every period; one 0 after.
//  - stop() lets go of everything (one zero of what was moving); while
//    emergencyStopped(), holds are ignored until rearm().
//  - focusLost() (the window lost the keyboard and the mouse's buttons) lets go of
//    everything and sends one zero of all five joints and one gripper 0, whether or
//    not anything was held: a release that went to another window must not leave a
//    joint moving, and the bridge hears that this station let go.
#pragma once

#include <array>
#include <functional>

#include "servosila_engineer/teleop/arm_controller.h"

namespace servosila_engineer
{
namespace gui
{
using JointVelocities = std::array<double, teleop::kNumJoints>;  ///< rad/s, by teleop::Joint

class ArmInput
{
public:
  using JointSink = std::function<void(const JointVelocities&)>;
  using GripperSink = std::function<void(int)>;
  ArmInput(JointSink joints, GripperSink gripper, double period = 0.1);

  /// |rad/s| of a held joint (> 0; others are ignored).
  void setSpeed(double rad_s);
  double speed() const { return speed_; }
  /// direction: +1 (the angle grows), -1, or 0 (let go); others count as 0.
  void setHold(teleop::Joint joint, int direction, double now);
  /// +1 open, -1 close, 0 let go.
  void setGripperHold(int direction, double now);
  void tick(double now);
  void stop(double now);
  /// Every hold let go, one zero of all five joints and one gripper 0 (nothing while
  /// e-stopped). A later let-go changes nothing; only a new hold moves again.
  void focusLost(double now);
  void emergencyStop(double now);
  void rearm();
  bool emergencyStopped() const { return estop_; }

  JointVelocities command() const;
  int gripperCommand() const { return estop_ ? 0 : gripper_; }
  bool jointsActive() const;

private:
  void update(double now, bool changed);

  JointSink joint_sink_;
  GripperSink gripper_sink_;
  double period_;
  double speed_ = 0.3;
  std::array<int, teleop::kNumJoints> hold_{};
  int gripper_ = 0;
  bool estop_ = false;
  bool joints_were_active_ = false, gripper_was_active_ = false;
  double joints_sent_ = -1e9, gripper_sent_ = -1e9;
};

}  // namespace gui
}  // namespace servosila_engineer
