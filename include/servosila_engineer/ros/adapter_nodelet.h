// One pattern for every adapter: a class T with T(nh, private_nh), start() that
// throws std::exception naming what is wrong, and stop(). AdapterNodelet<T> loads it
// into a nodelet manager (a failed start refuses the load), runNode<T> is a node's
// whole main (a failed start exits 1 with the reason).
#pragma once

#include <nodelet/nodelet.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <boost/make_shared.hpp>

#include <pthread.h>
#include <signal.h>
#include <time.h>

#include <atomic>
#include <csignal>
#include <memory>
#include <thread>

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

namespace detail
{
// A callback that does nothing: queued to wake a thread waiting in callAvailable().
class WakeCallback : public ros::CallbackInterface
{
public:
  CallResult call() override { return Success; }
};
}  // namespace detail

template <typename T>
int runNode(int argc, char** argv, const char* name)
{
  // SIGINT (roslaunch, Ctrl-C) and SIGTERM are blocked in every thread (roscpp's and
  // the adapter's inherit the mask) and taken here by sigtimedwait: the adapter stops
  // while roscpp is still up, so what stop() publishes or logs still goes out (after
  // ros::shutdown rosconsole prints nothing). SIGUSR1 is the callback thread telling
  // this one that roscpp is shutting down (rosnode kill).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGUSR1);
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
  // One callback thread, as ros::spin() runs them (in order). It waits on the queue for
  // up to 1 s, not ros::spin()'s 0.1 s: a callback wakes it at once, and so does
  // ros::shutdown() (it disables the queue). An idle node thus wakes only in roscpp's
  // own threads, not in ours.
  ros::CallbackQueue* queue = ros::getGlobalCallbackQueue();
  std::atomic<bool> stopping{false};
  const pthread_t main_thread = pthread_self();
  std::thread callbacks(
      [&]
      {
        while (!stopping && ros::ok() && !ros::isShuttingDown())
          queue->callAvailable(ros::WallDuration(1.0));
        if (!stopping)
          pthread_kill(main_thread, SIGUSR1);  // rosnode kill: the adapter stops now, not after teardown
      });
  // rosnode kill: the adapter stops as soon as roscpp starts to shut down, not after its
  // teardown, which unregisters every topic with the master first and can take a second
  // on a loaded machine or a slow link (the bridge's zero-speed packets). The 1 s
  // timeout is only a safety net.
  while (ros::ok() && !ros::isShuttingDown())
  {
    const timespec wait{1, 0};
    const int sig = sigtimedwait(&stop_signals, nullptr, &wait);
    if (sig == SIGINT || sig == SIGTERM || sig == SIGUSR1)
      break;
  }
  stopping = true;
  queue->addCallback(boost::make_shared<detail::WakeCallback>());
  callbacks.join();  // no callback runs while the adapter stops
  adapter.stop();
  ros::shutdown();
  return 0;
}

}  // namespace servosila_engineer
