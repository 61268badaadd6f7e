// camera_node: one V4L2 camera as a stand-alone node; the work is in CameraDriver.
#include <ros/ros.h>

#include <csignal>

#include "servosila_engineer/ros/camera_driver.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "camera");
  std::signal(SIGTERM, [](int) { ros::requestShutdown(); });
  servosila_engineer::CameraDriver driver(ros::NodeHandle(), ros::NodeHandle("~"));
  try
  {
    driver.start();
  }
  catch (const std::exception& e)
  {
    ROS_FATAL("%s", e.what());
    return 1;
  }
  ros::spin();
  driver.stop();
  return 0;
}
