// sim_camera: the grasp scene rendered as a camera (image_raw, camera_info, grasp_truth); the work is in
// SimCamera.
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/sim_camera.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::SimCamera>(argc, argv, "sim_camera");
}
