// TeleopBridge as a nodelet. A bad parameter makes the load fail with the reason;
// unloading it sends the zero-speed packets (AdapterNodelet's destructor stops it).
#include <pluginlib/class_list_macros.hpp>

#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/teleop_bridge.h"

namespace servosila_engineer
{
using TeleopBridgeNodelet = AdapterNodelet<TeleopBridge>;
}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::TeleopBridgeNodelet, nodelet::Nodelet)
