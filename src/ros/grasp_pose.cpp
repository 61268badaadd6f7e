#include "servosila_engineer/ros/grasp_pose.h"

#include <cmath>

#include <tf2/LinearMath/Quaternion.h>

namespace servosila_engineer
{
namespace
{
geometry_msgs::Quaternion toMsg(const tf2::Quaternion& q)
{
  geometry_msgs::Quaternion m;
  m.x = q.x();
  m.y = q.y();
  m.z = q.z();
  m.w = q.w();
  return m;
}
}  // namespace

geometry_msgs::Quaternion gripperOrientation(double roll, double yaw, double pitch)
{
  const double deg = M_PI / 180.0;
  return toMsg(tf2::Quaternion(tf2::Vector3(0, 1, 0), yaw * deg) * tf2::Quaternion(tf2::Vector3(1, 0, 0), roll * deg) *
               tf2::Quaternion(tf2::Vector3(0, 0, 1), pitch * deg));
}

geometry_msgs::Quaternion approachOrientation(double azimuth, double pitch)
{
  return toMsg(tf2::Quaternion(tf2::Vector3(0, 0, 1), azimuth) * tf2::Quaternion(tf2::Vector3(0, 1, 0), -pitch));
}

}  // namespace servosila_engineer
