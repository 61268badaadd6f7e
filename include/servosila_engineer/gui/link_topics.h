// The names teleop_gui's ROS side uses, from its parameters (ROS-free, so that the
// defaults are tested without a master). The bridge arbitrates its sources by topic:
// the window's keys, joystick and arm panel are the "gui" source, the GUI's game pad
// the `gamepad` one (the joy_* topics, gamepad_teleop's too: run one of the two).
//  - cmd_vel (~cmd_vel_topic): gui_vel.
//  - joint, gripper (~joint_topic, ~gripper_topic): gui_joint_velocity_cmd and
//    gui_gripper_cmd beside cmd_vel (/robot/gui_vel -> /robot/gui_gripper_cmd).
//  - pad_cmd_vel, pad_joint, pad_gripper (~pad_cmd_vel_topic, ~pad_joint_topic,
//    ~pad_gripper_topic): joy_vel, joy_joint_velocity_cmd and joy_gripper_cmd beside
//    cmd_vel.
//  - e_stop, e_stop_state, active_source, headlight, headlight_state: beside cmd_vel,
//    not configurable (the bridge's own names, not arbitrated).
//  - bridge (~bridge): the bridge node, teleop_bridge; a relative name is in cmd_vel's
//    namespace (/robot/gui_vel -> /robot/teleop_bridge). Its ~release service and its
//    ~e_stop_heartbeat_timeout parameter are under it.
#pragma once

#include <string>

namespace servosila_engineer
{
namespace gui
{
struct LinkTopics
{
  std::string cmd_vel = "gui_vel";
  std::string telemetry = "telemetry";
  std::string joint, gripper;                       ///< "": beside cmd_vel
  std::string pad_cmd_vel, pad_joint, pad_gripper;  ///< "": beside cmd_vel
  std::string bridge = "teleop_bridge";             ///< relative: in cmd_vel's namespace
};

/// `name` in the namespace of `topic`: (/robot/gui_vel, e_stop) -> /robot/e_stop. An
/// absolute name stays as it is.
std::string siblingTopic(const std::string& topic, const std::string& name);
/// Empty names replaced by their defaults, the bridge's name resolved beside cmd_vel.
LinkTopics resolved(LinkTopics topics);
/// The bridge's ~release service and ~e_stop_heartbeat_timeout parameter.
inline std::string releaseService(const LinkTopics& t)
{
  return t.bridge + "/release";
}
inline std::string heartbeatParameter(const LinkTopics& t)
{
  return t.bridge + "/e_stop_heartbeat_timeout";
}

}  // namespace gui
}  // namespace servosila_engineer
