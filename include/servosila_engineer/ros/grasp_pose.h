// Gripper poses as ROS messages, shared by sim_camera and grasp_estimator.
#pragma once

#include <geometry_msgs/Quaternion.h>

namespace servosila_engineer
{
/// The gripper's orientation as a quaternion: the scene's rotations about y by yaw,
/// then about x by roll, then about z by pitch (degrees), as the renderer draws the
/// gripper (the scene's frame: metres, y up).
geometry_msgs::Quaternion gripperOrientation(double roll, double yaw, double pitch);

/// The robot's tool orientation (REP 103, z up) for an approach of azimuth (about z)
/// and pitch (rad, -pi/2 straight down): Rz(azimuth) * Ry(-pitch), its x axis the
/// approach, as grasp_executor reads a grasp pose (kinematics::toolOrientation).
geometry_msgs::Quaternion approachOrientation(double azimuth, double pitch);

}  // namespace servosila_engineer
