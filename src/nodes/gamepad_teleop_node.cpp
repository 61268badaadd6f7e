// gamepad_teleop: a game pad -> cmd_vel and the joint commands (GamepadTeleop).
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/gamepad_teleop.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::GamepadTeleop>(argc, argv, "gamepad_teleop");
}
