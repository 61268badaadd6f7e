// gamepad_teleop as a nodelet (GamepadTeleop), for an operator's nodelet manager.
#include <pluginlib/class_list_macros.hpp>

#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/gamepad_teleop.h"

namespace servosila_engineer
{
using GamepadTeleopNodelet = AdapterNodelet<GamepadTeleop>;
}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::GamepadTeleopNodelet, nodelet::Nodelet)
