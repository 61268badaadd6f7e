// teleop_bridge as a stand-alone node; the work is in TeleopBridge.
#include <ros/ros.h>

#include <csignal>

#include "servosila_engineer/ros/teleop_bridge.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "teleop_bridge");
  // SIGINT is roscpp's; SIGTERM (systemd, docker, roslaunch's escalation) too gets
  // the orderly shutdown with its zero-speed packets.
  std::signal(SIGTERM, [](int) { ros::requestShutdown(); });
  servosila_engineer::TeleopBridge bridge(ros::NodeHandle(), ros::NodeHandle("~"));
  try
  {
    bridge.start();
  }
  catch (const std::exception& e)
  {
    ROS_FATAL("%s", e.what());
    return 1;
  }
  ros::spin();
  bridge.stop();  // zero-speed packets after SIGINT or rosnode kill
  return 0;
}
