// CameraDriver as a nodelet: four of them share one manager (and the frames they
// publish reach nodelets in the same manager without a copy).
#include <pluginlib/class_list_macros.hpp>

#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/camera_driver.h"

namespace servosila_engineer
{
using CameraNodelet = AdapterNodelet<CameraDriver>;
}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::CameraNodelet, nodelet::Nodelet)
