// grasp_executor: grasp poses -> the arm there and back through the bridge (GraspExecutor).
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/grasp_executor.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::GraspExecutor>(argc, argv, "grasp_executor");
}
