// One pattern for every adapter: a class T with T(nh, private_nh), start() that
// throws std::exception naming what is wrong, and stop(). AdapterNodelet<T> loads it
// into a nodelet manager (a failed start refuses the load), runNode<T> is a node's
// whole main (a failed start exits 1 with the reason).
#pragma once

#include <nodelet/nodelet.h>
#include <ros/ros.h>

#include <pthread.h>
#include <signal.h>
#include <time.h>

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
  // SIGINT (roslaunch, Ctrl-C) and SIGTERM are blocked in every thread (roscpp's and
  // the adapter's inherit the mask) and taken here by sigtimedwait: the adapter stops
  // while roscpp is still up, so what stop() publishes or logs still goes out (after
  // ros::shutdown rosconsole prints nothing), and an idle node wakes 10 times a
  // second, not 100. rosnode kill ends ros::ok() instead.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  ros::init(argc, argv, name, ros::init_options::NoSigintHandler);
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
  // rosnode kill: the adapter stops within 0.1 s of roscpp starting to shut down, not
  // after its teardown, which unregisters every topic with the master first and can
  // take a second on a loaded machine or a slow link (the bridge's zero-speed packets).
  while (ros::ok() && !ros::isShuttingDown())
  {
    const timespec poll{0, 100000000};
    const int sig = sigtimedwait(&stop_signals, nullptr, &poll);
    if (sig == SIGINT || sig == SIGTERM)
      break;
  }
  spinner.stop();  // no callback runs while the adapter stops (it joins the thread)
  adapter.stop();
  ros::shutdown();
  return 0;
}

}  // namespace servosila_engineer
