// Shared by the camera rostests on real devices: the latest status of every
// diagnostic name, and the loopback frame producer as a child process (so a test can
// "unplug" a camera by stopping it).
#pragma once

#include <ros/ros.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>

extern char** environ;

namespace servosila_test
{
struct Diag
{
  int level = -1;
  std::string message;
  std::map<std::string, std::string> values;
};

class DiagnosticsWatch
{
public:
  explicit DiagnosticsWatch(ros::NodeHandle nh)
  {
    sub_ = nh.subscribe("/diagnostics", 50, &DiagnosticsWatch::onDiagnostics, this);
  }
  Diag get(const std::string& name)
  {
    std::lock_guard<std::mutex> l(mutex_);
    return diag_[name];
  }
  void forget(const std::string& name)
  {
    std::lock_guard<std::mutex> l(mutex_);
    diag_.erase(name);
  }

private:
  void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& s : m->status)
    {
      Diag d;
      d.level = static_cast<unsigned char>(s.level);
      d.message = s.message;
      for (const auto& kv : s.values)
        d.values[kv.key] = kv.value;
      diag_[s.name] = d;
    }
  }
  // Declared last, so destroyed first: its callback (on a spinner thread) can run
  // until the subscription is gone, and must not find mutex_ and diag_ destroyed.
  std::mutex mutex_;
  std::map<std::string, Diag> diag_;
  ros::Subscriber sub_;
};

/// v4l2_test_producer writing test frames into a v4l2loopback device.
class Producer
{
public:
  /// priority > 0: the producer runs at that SCHED_FIFO priority (a camera's clock).
  Producer(std::string exe, std::string device, std::string format, int width, int height, double fps, int priority = 0)
      : argv_{std::move(exe),          "--device", std::move(device),     "--format",
              std::move(format),       "--width",  std::to_string(width), "--height",
              std::to_string(height),  "--fps",    std::to_string(fps),   "--priority",
              std::to_string(priority)}
  {
  }
  ~Producer() { stop(); }
  Producer(const Producer&) = delete;
  Producer& operator=(const Producer&) = delete;

  /// True if the child was started.
  bool start()
  {
    stop();
    std::vector<char*> args;
    for (const auto& a : argv_)
      args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    return posix_spawn(&pid_, args[0], nullptr, nullptr, args.data(), environ) == 0;
  }
  void stop()
  {
    if (pid_ > 0)
    {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
      pid_ = 0;
    }
  }

private:
  std::vector<std::string> argv_;
  pid_t pid_ = 0;
};

}  // namespace servosila_test
