// Gripper poses as ROS messages, shared by sim_camera and grasp_estimator.
#pragma once

#include <geometry_msgs/Quaternion.h>

namespace servosila_engineer
{
/// The gripper's orientation as a quaternion: the scene's rotations about y by yaw,
/// then about x by roll, then about z by pitch (degrees), as the renderer draws the
/// gripper (the scene's frame: metres, y up).
geometry_msgs::Quaternion gripperOrientation(double roll, double yaw, double pitch);

}  // namespace servosila_engineer
