// square_drive: the demo's scripted drive. Publishes cmd_vel for a square (drive a
// side, turn 90 degrees left, four times), prints the robot's telemetry as it
// arrives and the bridge's dead-reckoned pose after every leg, then stops and exits.
#include <ros/ros.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>

#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>

#include "servosila_engineer/Telemetry.h"

namespace
{
std::mutex g_mutex;
nav_msgs::Odometry g_odom;
bool g_have_odom = false;

double yawOf(const nav_msgs::Odometry& o)
{
  const auto& q = o.pose.pose.orientation;
  double roll = 0, pitch = 0, yaw = 0;
  tf2::Matrix3x3(tf2::Quaternion(q.x, q.y, q.z, q.w)).getRPY(roll, pitch, yaw);
  return yaw;
}

void printPose(const char* what)
{
  std::lock_guard<std::mutex> lock(g_mutex);
  if (!g_have_odom)
  {
    std::printf("%-22s (no odom yet)\n", what);
    return;
  }
  std::printf("%-22s odom x=%+.3f m  y=%+.3f m  yaw=%+7.2f deg\n", what, g_odom.pose.pose.position.x,
              g_odom.pose.pose.position.y, yawOf(g_odom) * 180.0 / M_PI);
  std::fflush(stdout);
}

void onTelemetry(const servosila_engineer::Telemetry::ConstPtr& t)
{
  int right = 0, left = 0;
  long right_pos = 0, left_pos = 0;
  for (const auto& m : t->motors)
  {
    if (m.device_id == 8)
    {
      right = m.speed;
      right_pos = m.position;
    }
    else if (m.device_id == 9)
    {
      left = m.speed;
      left_pos = m.position;
    }
  }
  std::printf("  telemetry tick %8llu ms: %zu motors, right_track speed %+6d pos %ld, left_track speed %+6d pos %ld\n",
              static_cast<unsigned long long>(t->tick), t->motors.size(), right, right_pos, left, left_pos);
  std::fflush(stdout);
}

void onOdom(const nav_msgs::Odometry::ConstPtr& o)
{
  std::lock_guard<std::mutex> lock(g_mutex);
  g_odom = *o;
  g_have_odom = true;
}

// Publishes (v, w) at rate for exactly `seconds`: the last wait is cut short, so a
// leg is not stretched to the next publish tick.
bool drive(ros::Publisher& pub, double v, double w, double seconds, double rate)
{
  geometry_msgs::Twist t;
  t.linear.x = v;
  t.angular.z = w;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::ok())
  {
    pub.publish(t);
    const double left = (end - ros::WallTime::now()).toSec();
    if (left <= 0.0)
    {
      break;
    }
    ros::WallDuration(std::min(left, 1.0 / rate)).sleep();
    if (ros::WallTime::now() >= end)
    {
      break;
    }
  }
  return ros::ok();
}

}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "square_drive");
  ros::NodeHandle nh, pnh("~");
  const double side = pnh.param("side", 1.0);
  const double speed = pnh.param("speed", 0.3);
  const double turn_speed = pnh.param("turn_speed", 0.6);
  const double rate = pnh.param("rate", 10.0);
  const double wait = pnh.param("wait_for_bridge", 10.0);
  if (!(side > 0 && speed > 0 && turn_speed > 0 && rate > 0 && rate <= 100))
  {
    ROS_FATAL("square_drive: ~side, ~speed, ~turn_speed must be > 0 and ~rate in (0, 100]");
    return 1;
  }
  ros::Publisher pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
  ros::Subscriber odom_sub = nh.subscribe("odom", 10, onOdom);
  ros::Subscriber tel_sub = nh.subscribe("telemetry", 10, onTelemetry);
  ros::AsyncSpinner spinner(1);
  spinner.start();

  const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(wait);
  while (ros::ok() && pub.getNumSubscribers() == 0 && ros::WallTime::now() < give_up)
  {
    ros::WallDuration(0.05).sleep();
  }
  if (pub.getNumSubscribers() == 0)
  {
    ROS_FATAL("square_drive: nobody subscribes cmd_vel after %.1f s: is teleop_bridge running?", wait);
    return 1;
  }
  std::printf("square_drive: %.2f m sides at %.2f m/s, 90 deg left turns at %.2f rad/s\n", side, speed, turn_speed);
  printPose("start");
  char label[64];
  for (int leg = 1; leg <= 4 && ros::ok(); ++leg)
  {
    drive(pub, speed, 0.0, side / speed, rate);
    std::snprintf(label, sizeof(label), "side %d done", leg);
    printPose(label);
    drive(pub, 0.0, turn_speed, 0.5 * M_PI / turn_speed, rate);
    std::snprintf(label, sizeof(label), "turn %d done", leg);
    printPose(label);
  }
  drive(pub, 0.0, 0.0, 1.5, rate);  // a stop, and time for the last telemetry
  double x = 0, y = 0;
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    x = g_odom.pose.pose.position.x;
    y = g_odom.pose.pose.position.y;
  }
  printPose("finished");
  std::printf("square_drive: closing error %.3f m (dead reckoning of the commanded speeds)\n", std::hypot(x, y));
  std::fflush(stdout);
  spinner.stop();
  return 0;
}
