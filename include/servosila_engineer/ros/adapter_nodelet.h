// One pattern for every adapter: a class T with T(nh, private_nh), start() that
// throws std::exception naming what is wrong, and stop(). AdapterNodelet<T> loads it
// into a nodelet manager (a failed start refuses the load), runNode<T> is a node's
// whole main (a failed start exits 1 with the reason).
#pragma once

#include <nodelet/nodelet.h>
#include <ros/ros.h>

#include <csignal>
#include <memory>

namespace servosila_engineer
{
template <typename T>
class AdapterNodelet : public nodelet::Nodelet
{
public:
  ~AdapterNodelet() override
  {
    if (adapter_)
      adapter_->stop();
  }

private:
  void onInit() override
  {
    adapter_.reset(new T(getNodeHandle(), getPrivateNodeHandle()));
    try
    {
      adapter_->start();
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      adapter_.reset();
      throw;
    }
  }

  std::unique_ptr<T> adapter_;
};

template <typename T>
int runNode(int argc, char** argv, const char* name)
{
  ros::init(argc, argv, name);
  std::signal(SIGTERM, [](int) { ros::requestShutdown(); });
  T adapter{ros::NodeHandle(), ros::NodeHandle("~")};
  try
  {
    adapter.start();
  }
  catch (const std::exception& e)
  {
    ROS_FATAL("%s", e.what());
    return 1;
  }
  ros::spin();
  adapter.stop();
  return 0;
}

}  // namespace servosila_engineer
