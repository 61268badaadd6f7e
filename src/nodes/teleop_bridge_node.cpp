// teleop_bridge: cmd_vel and the joint commands -> the robot's UDP packets, its telemetry -> ROS
// (TeleopBridge). runNode stops it, with its zero-speed packets, as soon as SIGINT, SIGTERM or
// rosnode kill asks.
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/teleop_bridge.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::TeleopBridge>(argc, argv, "teleop_bridge");
}
