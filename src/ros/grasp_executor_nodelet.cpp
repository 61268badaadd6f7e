// GraspExecutor as a nodelet (servosila_engineer/GraspExecutor).
#include <pluginlib/class_list_macros.hpp>

#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/grasp_executor.h"

namespace servosila_engineer
{
using GraspExecutorNodelet = AdapterNodelet<GraspExecutor>;
}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::GraspExecutorNodelet, nodelet::Nodelet)
