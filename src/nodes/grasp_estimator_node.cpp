// grasp_estimator: gripper poses from camera images (grasp_pose, grasp_descriptors); the work is in
// GraspEstimator.
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/grasp_estimator.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::GraspEstimator>(argc, argv, "grasp_estimator");
}
