// Benchmark of teleop_bridge (run by bench/run): this node plays the robot on a UDP
// socket and measures
//  1. command-to-wire latency: publish a Twist -> the matching control datagram is
//     received here (same process, one steady clock), N per run, several runs;
//  2. the bridge process's CPU use (utime + stime from /proc) while idle at 5 Hz and
//     while cmd_vel arrives at 100 Hz.
// Prints the figures that docs/benchmarks.md quotes.
#include <ros/ros.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <geometry_msgs/Twist.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include "servosila_engineer/protocol/packets.h"
#include "servosila_engineer/transport/udp_socket.h"

using namespace servosila_engineer;

namespace
{
double now()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double percentile(std::vector<double> v, double p)
{
  std::sort(v.begin(), v.end());
  const std::size_t i = static_cast<std::size_t>(std::ceil(p * v.size())) - 1;
  return v[std::min(i, v.size() - 1)];
}

double median(std::vector<double> v)
{
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// utime + stime of a process, seconds.
double cpuSeconds(int pid)
{
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::size_t close = s.rfind(')');
  if (close == std::string::npos)
    return -1.0;
  std::istringstream in(s.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && in >> field; ++i)
  {
    if (i == 14)
      utime = std::stoull(field);
    if (i == 15)
      stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

int pidOfNode(const std::string& node)
{
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = node;
  if (!ros::master::execute("lookupNode", args, result, payload, true))
    return -1;
  const std::string uri = payload;
  const std::size_t a = uri.find("://") + 3, b = uri.rfind(':');
  XmlRpc::XmlRpcClient client(uri.substr(a, b - a).c_str(), std::atoi(uri.substr(b + 1).c_str()), "/");
  XmlRpc::XmlRpcValue pargs, presult;
  pargs[0] = ros::this_node::getName();
  if (!client.execute("getPid", pargs, presult) || presult.getType() != XmlRpc::XmlRpcValue::TypeArray)
    return -1;
  return static_cast<int>(presult[2]);
}

// Drains the socket for `seconds`, answering like the robot (telemetry at once, then every 1 s).
void serve(transport::UdpSocket& sock, double seconds, ros::Publisher* pub, double cmd_rate)
{
  std::uint8_t buf[512];
  std::size_t len = 0;
  transport::Endpoint from;
  std::string err;
  const double end = now() + seconds;
  double next_cmd = now(), next_tel = now();  // the first telemetry at once, as mock_robot
  bool have_peer = false;
  transport::Endpoint peer;
  geometry_msgs::Twist t;
  t.linear.x = 0.3;
  while (now() < end)
  {
    if (pub && now() >= next_cmd)
    {
      // Alternating values: every message is a new command, so every one is sent
      // (the worst case; a repeated command only refreshes the watchdog).
      t.linear.x = t.linear.x == 0.3 ? 0.31 : 0.3;
      pub->publish(t);
      next_cmd += 1.0 / cmd_rate;
    }
    if (have_peer && now() >= next_tel)
    {
      const auto bytes = protocol::encodeTelemetry(protocol::TelemetryPacket{});
      sock.sendTo(peer, bytes.data(), bytes.size());
      next_tel += 1.0;
    }
    const double wait = std::min(pub ? next_cmd : end, next_tel) - now();
    if (sock.receive(buf, sizeof(buf), &len, &from, std::max(0, static_cast<int>(wait * 1000)), &err) ==
        transport::UdpSocket::RecvStatus::kData)
    {
      peer = from;
      have_peer = true;
    }
  }
}

// Command-to-wire latency: runs of n Twists, each timed until its control datagram
// arrives.
void benchLatency(transport::UdpSocket& sock, const ros::Publisher& pub, int n, int runs)
{
  std::printf("\ncommand-to-wire latency (publish Twist -> control datagram received), N = %d per run\n", n);
  std::vector<double> p50s, p99s, maxes;
  for (int run = 0; run < runs && ros::ok(); ++run)
  {
    std::vector<double> lat;
    int lost = 0;
    bool have_peer = false;
    transport::Endpoint peer;
    double next_tel = now();
    for (int i = 0; i < n && ros::ok(); ++i)
    {
      // Telemetry as the robot sends it: the bridge moves nothing with its link down.
      if (have_peer && now() >= next_tel)
      {
        const auto bytes = protocol::encodeTelemetry(protocol::TelemetryPacket{});
        sock.sendTo(peer, bytes.data(), bytes.size());
        next_tel = now() + 0.5;
      }
      geometry_msgs::Twist t;
      t.linear.x = 0.2 + 0.0002 * (i % 1000) + (run % 2 ? 0.0001 : 0.0);
      const int expected = -static_cast<int>(std::lround(t.linear.x * 72021.73913));
      const double t0 = now();
      pub.publish(t);
      bool got = false;
      while (!got && now() - t0 < 1.0)
      {
        std::uint8_t buf[512];
        std::size_t len = 0;
        transport::Endpoint from;
        std::string e;
        if (sock.receive(buf, sizeof(buf), &len, &from, 100, &e) == transport::UdpSocket::RecvStatus::kData)
        {
          const auto d = protocol::decodeControl(buf, len);
          got = d.ok() && d.value.axes[1] == expected;
          peer = from;
          have_peer = true;
        }
      }
      if (got)
        lat.push_back((now() - t0) * 1000.0);
      else
        ++lost;
      ros::WallDuration(0.003).sleep();
    }
    if (lat.empty())
      break;
    p50s.push_back(percentile(lat, 0.5));
    p99s.push_back(percentile(lat, 0.99));
    maxes.push_back(*std::max_element(lat.begin(), lat.end()));
    std::printf("  run %d: p50 %.3f ms  p99 %.3f ms  max %.3f ms  lost %d\n", run + 1, p50s.back(), p99s.back(),
                maxes.back(), lost);
    std::fflush(stdout);
  }
  if (!p50s.empty())
    std::printf("  median of %zu runs: p50 %.3f ms  p99 %.3f ms  max %.3f ms\n", p50s.size(), median(p50s),
                median(p99s), median(maxes));
}

// teleop_bridge's CPU use, idle and with cmd_vel at 100 Hz.
void benchCpu(transport::UdpSocket& sock, ros::Publisher& pub, int pid, int runs, double cpu_seconds)
{
  std::printf("\nteleop_bridge CPU use (pid %d, utime+stime over %.0f s windows, %% of one core)\n", pid, cpu_seconds);
  std::vector<double> idle, busy;
  for (int run = 0; run < runs && ros::ok(); ++run)
  {
    double c0 = cpuSeconds(pid), w0 = now();
    serve(sock, cpu_seconds, nullptr, 0.0);
    idle.push_back(100.0 * (cpuSeconds(pid) - c0) / (now() - w0));
    c0 = cpuSeconds(pid);
    w0 = now();
    serve(sock, cpu_seconds, &pub, 100.0);
    busy.push_back(100.0 * (cpuSeconds(pid) - c0) / (now() - w0));
    std::printf("  run %d: idle (5 Hz packets) %.2f %%   cmd_vel at 100 Hz, each one new %.2f %%\n", run + 1,
                idle.back(), busy.back());
    std::fflush(stdout);
  }
  std::printf("  median of %zu runs: idle %.2f %%   cmd_vel at 100 Hz %.2f %%\n", idle.size(), median(idle),
              median(busy));
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "teleop_bench");
  ros::NodeHandle nh, pnh("~");
  const int robot_port = pnh.param("robot_port", 16000);
  const int n = pnh.param("n", 1000);
  const int runs = pnh.param("runs", 3);
  const double cpu_seconds = pnh.param("cpu_seconds", 10.0);
  const std::string bridge = pnh.param<std::string>("bridge", "/teleop_bridge");

  transport::UdpSocket sock;
  transport::Endpoint local;
  transport::resolveIPv4("127.0.0.1", static_cast<std::uint16_t>(robot_port), &local);
  const std::string err = sock.open(local);
  if (!err.empty())
  {
    ROS_FATAL("teleop_bench: %s", err.c_str());
    return 1;
  }
  ros::Publisher pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 100);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const double give_up = now() + 20.0;
  while (ros::ok() && pub.getNumSubscribers() == 0 && now() < give_up)
    ros::WallDuration(0.05).sleep();
  if (pub.getNumSubscribers() == 0)
  {
    ROS_FATAL("teleop_bench: teleop_bridge never subscribed cmd_vel");
    return 1;
  }
  serve(sock, 1.0, nullptr, 0.0);  // settle

  benchLatency(sock, pub, n, runs);

  const int pid = pidOfNode(bridge);
  if (pid <= 0)
  {
    ROS_FATAL("teleop_bench: cannot find the pid of %s", bridge.c_str());
    return 1;
  }
  benchCpu(sock, pub, pid, runs, cpu_seconds);
  return 0;
}
