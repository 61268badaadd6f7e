// grasp_estimator: gripper poses from camera images (grasp_pose, grasp_descriptors), as a stand-alone node; the work is
// in GraspEstimator.
#include <ros/ros.h>

#include "servosila_engineer/ros/grasp_estimator.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "grasp_estimator");
  servosila_engineer::GraspEstimator node(ros::NodeHandle(), ros::NodeHandle("~"));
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
