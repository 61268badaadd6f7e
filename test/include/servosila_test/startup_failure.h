// Shared by the rostests: start-up failures, seen from outside.
//  - runProcess: a node run to its end, with its output;
//  - nodeletLoadFails: a nodelet that a manager refuses to load, and the /rosout line
//    that says why.
#pragma once

#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <nodelet/NodeletLoad.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>

#include "servosila_test/wait_for.h"

extern char** environ;

namespace servosila_test
{
/// Runs argv, capturing stdout+stderr; returns the exit status, or -1 on timeout
/// (the process is then killed), -2 if it could not start.
inline int runProcess(const std::vector<std::string>& argv, double timeout, std::string* output)
{
  int pipefd[2];
  if (pipe(pipefd) != 0)
    return -2;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, pipefd[1], 1);
  posix_spawn_file_actions_adddup2(&fa, pipefd[1], 2);
  posix_spawn_file_actions_addclose(&fa, pipefd[0]);
  std::vector<char*> args;
  for (const auto& a : argv)
    args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(pipefd[1]);
  if (rc != 0)
  {
    close(pipefd[0]);
    return -2;
  }
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  char buf[4096];
  int status = 0;
  bool done = false;
  while (!done && ros::WallTime::now() < end)
  {
    pollfd p{pipefd[0], POLLIN, 0};
    if (poll(&p, 1, 50) > 0)
    {
      const ssize_t n = read(pipefd[0], buf, sizeof(buf));
      if (n > 0)
        output->append(buf, static_cast<std::size_t>(n));
    }
    done = waitpid(pid, &status, WNOHANG) == pid;
  }
  if (!done)
  {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    close(pipefd[0]);
    return -1;
  }
  ssize_t n = 0;
  while ((n = read(pipefd[0], buf, sizeof(buf))) > 0)
    output->append(buf, static_cast<std::size_t>(n));
  close(pipefd[0]);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Asks `manager` to load a nodelet of `type` as `name` (its private parameters set
/// beforehand by set_params) and expects a refusal with a /rosout line containing
/// `needle`. "" if so, else what happened instead.
inline std::string nodeletLoadFails(const std::string& manager, const std::string& name, const std::string& type,
                                    const std::function<void()>& set_params, const std::string& needle)
{
  std::vector<std::string> logs;
  std::mutex logs_mutex;
  ros::NodeHandle nh;
  ros::Subscriber rosout = nh.subscribe<rosgraph_msgs::Log>("/rosout", 100,
                                                            [&](const rosgraph_msgs::Log::ConstPtr& m)
                                                            {
                                                              std::lock_guard<std::mutex> l(logs_mutex);
                                                              logs.push_back(m->msg);
                                                            });
  // Every node publishes /rosout: wait until this subscriber is connected to all of
  // them (the manager among them), as the master lists them.
  XmlRpc::XmlRpcValue sargs, sresult, state;
  sargs[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", sargs, sresult, state, true))
    return "getSystemState failed";
  int rosout_publishers = 0;
  for (int i = 0; i < state[0].size(); ++i)
    if (std::string(state[0][i][0]) == "/rosout")
      rosout_publishers = state[0][i][1].size();
  if (!waitFor([&] { return static_cast<int>(rosout.getNumPublishers()) >= rosout_publishers - 1; }, 10.0))
    return "/rosout: connected to " + std::to_string(rosout.getNumPublishers()) + " of " +
           std::to_string(rosout_publishers) + " publishers";
  ros::WallDuration(0.2).sleep();
  set_params();
  ros::ServiceClient load = nh.serviceClient<nodelet::NodeletLoad>(manager + "/load_nodelet");
  nodelet::NodeletLoad srv;
  srv.request.name = name;
  srv.request.type = type;
  if (!load.waitForExistence(ros::Duration(10.0)))
    return manager + "/load_nodelet is not there";
  const auto named = [&]
  {
    std::lock_guard<std::mutex> l(logs_mutex);
    return std::any_of(logs.begin(), logs.end(),
                       [&](const std::string& s) { return s.find(needle) != std::string::npos; });
  };
  // A failed load has no side effects, so if the log line was missed while the
  // manager's /rosout connection was still being made, try again.
  for (int attempt = 0; attempt < 3 && !named(); ++attempt)
  {
    if (load.call(srv) && srv.response.success)
      return name + " was loaded";
    waitFor(named, 3.0);
  }
  ros::param::del(name);
  if (!named())
    return "no /rosout message containing '" + needle + "'";
  return std::string();
}

}  // namespace servosila_test
