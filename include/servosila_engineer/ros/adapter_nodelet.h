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
  // SIGINT (roslaunch, Ctrl-C) and SIGTERM only raise a flag: the adapter stops while
  // roscpp is still up, so what stop() publishes or logs still goes out (after
  // ros::shutdown rosconsole prints nothing). rosnode kill ends ros::ok() instead.
  ros::init(argc, argv, name, ros::init_options::NoSigintHandler);
  static volatile std::sig_atomic_t stop_requested = 0;
  std::signal(SIGINT, [](int) { stop_requested = 1; });
  std::signal(SIGTERM, [](int) { stop_requested = 1; });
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
  ros::AsyncSpinner spinner(1);  // one thread: callbacks in order, as ros::spin() runs them
  spinner.start();
  // rosnode kill: the adapter stops as soon as roscpp starts shutting down, not after
  // its teardown, which unregisters every topic with the master first and can take a
  // second on a loaded machine or a slow link (the bridge's zero-speed packets).
  while (!stop_requested && ros::ok() && !ros::isShuttingDown())
    ros::WallDuration(0.01).sleep();
  spinner.stop();  // no callback runs while the adapter stops (it joins the thread)
  adapter.stop();
  ros::shutdown();
  return 0;
}

}  // namespace servosila_engineer
