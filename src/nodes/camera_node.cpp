// camera_node: one V4L2 camera as a stand-alone node; the work is in CameraDriver.
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/camera_driver.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::CameraDriver>(argc, argv, "camera");
}
