// gamepad_teleop: an Xbox 360 or compatible pad (evdev, hot-pluggable) driving the
// robot without the GUI, with the mapping, dead-man, deadzone and hold-back after a
// mode switch of teleop/gamepad.h. Publishes in its namespace, on topics of its own:
//  - joy_vel (geometry_msgs/Twist: linear.x m/s, angular.z rad/s);
//  - joy_joint_velocity_cmd (sensor_msgs/JointState: all five joints, rad/s);
//  - joy_gripper_cmd (std_msgs/Int8: 1 open, -1 close, 0 stop);
//  - headlight (std_msgs/Bool, toggled from the bridge's latched headlight_state).
// Own topics, not the bridge's cmd_vel: the bridge arbitrates its sources as twist_mux
// does (config/teleop.yaml's ~topics: this pad is the source "gamepad", priority 100,
// above teleop_gui's gui_vel and autonomy's cmd_vel), and two sources on one topic
// would interleave. Remap them (joy_vel:=cmd_vel, ...) for a bridge with no ~topics.
// The pad runs in a thread of its own. Parameters: ~device ("" = the first pad
// found), ~deadman_button, ~max_linear, ~max_angular, ~joint_scale/<joint>,
// ~deadzone, ~rate.
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <diagnostic_updater/diagnostic_updater.h>
#include <std_msgs/Bool.h>

#include "servosila_engineer/teleop/gamepad.h"

namespace servosila_engineer
{
struct GamepadTeleopParams
{
  std::string device;
  teleop::PadTeleopConfig pad;
};

class GamepadTeleop
{
public:
  GamepadTeleop(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
  ~GamepadTeleop();
  /// Throws std::runtime_error naming a bad parameter.
  void start();
  /// Stops the pad's thread; if it was moving anything, one zero of everything.
  void stop();

private:
  GamepadTeleopParams readParams() const;
  void run();
  void publish(const teleop::PadOutput& out);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, private_nh_;
  GamepadTeleopParams params_;
  ros::Publisher twist_pub_, joints_pub_, gripper_pub_, light_pub_;
  ros::Subscriber light_state_sub_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> light_known_{false}, light_on_{false};

  std::mutex status_mutex_;  // what diagnose() reports, written by the pad's thread
  std::string pad_name_, pad_error_;
  bool connected_ = false, active_ = false, arm_mode_ = false, held_back_ = false;
  std::uint64_t plugs_ = 0, unplugs_ = 0, toggles_ = 0;
};

}  // namespace servosila_engineer
