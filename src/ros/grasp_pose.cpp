#include "servosila_engineer/ros/grasp_pose.h"

#include <cmath>

#include <tf2/LinearMath/Quaternion.h>

namespace servosila_engineer
{
geometry_msgs::Quaternion gripperOrientation(double roll, double yaw, double pitch)
{
  const double deg = M_PI / 180.0;
  const tf2::Quaternion q = tf2::Quaternion(tf2::Vector3(0, 1, 0), yaw * deg) *
                            tf2::Quaternion(tf2::Vector3(1, 0, 0), roll * deg) *
                            tf2::Quaternion(tf2::Vector3(0, 0, 1), pitch * deg);
  geometry_msgs::Quaternion m;
  m.x = q.x();
  m.y = q.y();
  m.z = q.z();
  m.w = q.w();
  return m;
}

}  // namespace servosila_engineer
