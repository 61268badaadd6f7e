// sim_camera: the grasp scene rendered as a camera (image_raw, camera_info, grasp_truth), as a stand-alone node; the
// work is in SimCamera.
#include <ros/ros.h>

#include "servosila_engineer/ros/sim_camera.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "sim_camera");
  servosila_engineer::SimCamera node(ros::NodeHandle(), ros::NodeHandle("~"));
  try
  {
    node.start();
  }
  catch (const std::exception& e)
  {
    ROS_FATAL("%s", e.what());
    return 1;
  }
  ros::spin();
  return 0;
}
