// teleop_bridge as a stand-alone node; the work is in TeleopBridge.
#include <ros/ros.h>

#include <chrono>
#include <csignal>
#include <thread>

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
  // Zero-speed packets as soon as roscpp starts shutting down (SIGINT, SIGTERM,
  // rosnode kill), not after its teardown, which unregisters every topic with the
  // master first and can take a second on a loaded machine or a slow link.
  std::thread watcher(
      [&bridge]
      {
        while (!ros::isShuttingDown())
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        bridge.stop();
      });
  ros::spin();
  watcher.join();
  return 0;
}
