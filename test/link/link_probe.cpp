// link_probe: the operator's side of the link test (test/link/run_link_test), in C++
// so that cmd_vel goes out from roscpp (UDPROS where the bridge asks for it, as from
// teleop_gui) and the video frames are read without Python's cost.
//   link_probe --cmd-log FILE [--rate 10] [--duration S] [--wait S] [--subscribers N]
//              [--video-log FILE --topics /a/image_raw,/b/image_raw,...]
//              [--raw-topic /rear/image_raw --raw-switch FILE --raw-log FILE]
//              [--net-log FILE --net-dev IFACE]
// cmd_vel: a Twist at --rate Hz, linear.x cycling through 100 values 0.210 + 0.002 k
//   m/s, so that consecutive commands differ and the mock's record names each; the log
//   has "k,publish time,linear.x" per message. Waits for --subscribers subscribers.
// video: per frame "camera index,header.stamp,receive time,frame number (-1: no
//   code),bytes" (frame numbers from camera/frame_code.h's blocks).
// raw: subscribes --raw-topic while --raw-switch exists (checked every 50 ms), and
//   logs "receive time,header.stamp,bytes" per message: the raw-topic baseline.
// net: "time,rx_bytes,tx_bytes" of IFACE every 0.5 s (sysfs of this namespace).
// Times are the wall clock (both namespaces share it). Ends after --duration s.
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sys/stat.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "servosila_engineer/camera/frame_code.h"

namespace
{
double wallNow()
{
  return ros::WallTime::now().toSec();
}

std::vector<std::string> split(const std::string& s)
{
  std::vector<std::string> r;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
  {
    if (!item.empty())
      r.push_back(item);
  }
  return r;
}

std::uint64_t readCounter(const std::string& path)
{
  std::ifstream f(path);
  std::uint64_t v = 0;
  f >> v;
  return v;
}

}  // namespace

struct Options
{
  std::string cmd_log, video_log, topics, raw_topic, raw_switch, raw_log, net_log, net_dev;
  double rate = 10.0, duration = 120.0, wait = 120.0;
  int subscribers = 1;
};

// false (after saying why) on an unknown option or a value out of range.
bool parseOptions(int argc, char** argv, Options* o)
{
  for (int i = 1; i + 1 < argc; i += 2)
  {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--cmd-log")
      o->cmd_log = v;
    else if (a == "--rate")
      o->rate = std::stod(v);
    else if (a == "--duration")
      o->duration = std::stod(v);
    else if (a == "--wait")
      o->wait = std::stod(v);
    else if (a == "--subscribers")
      o->subscribers = std::stoi(v);
    else if (a == "--video-log")
      o->video_log = v;
    else if (a == "--topics")
      o->topics = v;
    else if (a == "--raw-topic")
      o->raw_topic = v;
    else if (a == "--raw-switch")
      o->raw_switch = v;
    else if (a == "--raw-log")
      o->raw_log = v;
    else if (a == "--net-log")
      o->net_log = v;
    else if (a == "--net-dev")
      o->net_dev = v;
    else
    {
      std::fprintf(stderr, "link_probe: unknown option %s\n", a.c_str());
      return false;
    }
  }
  if (!(o->rate > 0 && o->rate <= 100 && o->duration > 0 && o->duration <= 1800 && o->wait > 0 && o->wait <= 600))
  {
    std::fprintf(stderr, "link_probe: rate in (0, 100] Hz, duration in (0, 1800] s, wait in (0, 600] s\n");
    return false;
  }
  return true;
}

namespace
{
// Video: one subscriber per operator image topic.
std::vector<ros::Subscriber> subscribeVideo(ros::NodeHandle& nh, const std::string& topics, std::mutex& video_mutex,
                                            std::FILE* video)
{
  std::vector<ros::Subscriber> subs;
  const std::vector<std::string> topic_list = split(topics);
  for (std::size_t i = 0; i < topic_list.size(); ++i)
  {
    subs.push_back(nh.subscribe<sensor_msgs::Image>(
        topic_list[i], 2,
        [&video_mutex, video, i](const sensor_msgs::ImageConstPtr& m)
        {
          const double t = wallNow();
          std::int64_t n = -1;
          if (m->encoding == "rgb8" && m->step >= m->width * 3)
            n = servosila_engineer::camera::readFrameCode(m->data.data(), m->width, m->height, m->step);
          std::lock_guard<std::mutex> lock(video_mutex);
          if (video)
          {
            std::fprintf(video, "%zu,%.6f,%.6f,%lld,%zu\n", i, m->header.stamp.toSec(), t, static_cast<long long>(n),
                         m->data.size());
            std::fflush(video);
          }
        }));
  }
  return subs;
}

// false (and says so) when fewer than `subscribers` subscribe to pub within `wait` s.
bool waitForSubscribers(const ros::Publisher& pub, int subscribers, double wait)
{
  const double deadline = wallNow() + wait;
  while (static_cast<int>(pub.getNumSubscribers()) < subscribers)
  {
    if (wallNow() > deadline)
    {
      std::fprintf(stderr, "link_probe: %u of %d subscribers to cmd_vel within %.0f s\n", pub.getNumSubscribers(),
                   subscribers, wait);
      return false;
    }
    ros::WallDuration(0.05).sleep();
  }
  return true;
}

// One "time,rx_bytes,tx_bytes" line of net_dev's counters.
void logNetCounters(std::FILE* net, const std::string& net_dev, double now)
{
  const std::string base = "/sys/class/net/" + net_dev + "/statistics/";
  std::fprintf(net, "%.6f,%llu,%llu\n", now, static_cast<unsigned long long>(readCounter(base + "rx_bytes")),
               static_cast<unsigned long long>(readCounter(base + "tx_bytes")));
  std::fflush(net);
}

// The raw-topic baseline: subscribed while the switch file exists.
template <class Callback>
void followRawSwitch(ros::NodeHandle& nh, const Options& o, const Callback& raw_cb, ros::Subscriber* raw_sub)
{
  struct stat st;
  const bool on = stat(o.raw_switch.c_str(), &st) == 0;
  if (on && !*raw_sub)
    *raw_sub = nh.subscribe<sensor_msgs::Image>(o.raw_topic, 2, raw_cb);
  else if (!on && *raw_sub)
    raw_sub->shutdown();
}
}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "link_probe", ros::init_options::NoSigintHandler);
  Options o;
  if (!parseOptions(argc, argv, &o))
    return 2;
  const std::string &cmd_log = o.cmd_log, &video_log = o.video_log, &topics = o.topics, &raw_topic = o.raw_topic,
                    &raw_log = o.raw_log, &net_log = o.net_log, &net_dev = o.net_dev;
  const double rate = o.rate, duration = o.duration, wait = o.wait;
  const int subscribers = o.subscribers;
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();

  std::mutex video_mutex;
  std::FILE* video = video_log.empty() ? nullptr : std::fopen(video_log.c_str(), "w");
  const std::vector<ros::Subscriber> subs = subscribeVideo(nh, topics, video_mutex, video);
  // The raw-topic baseline, while the switch file exists.
  std::FILE* raw = raw_log.empty() ? nullptr : std::fopen(raw_log.c_str(), "w");
  ros::Subscriber raw_sub;
  auto raw_cb = [&](const sensor_msgs::ImageConstPtr& m)
  {
    std::lock_guard<std::mutex> lock(video_mutex);
    if (raw)
    {
      std::fprintf(raw, "%.6f,%.6f,%zu\n", wallNow(), m->header.stamp.toSec(), m->data.size());
      std::fflush(raw);
    }
  };
  std::FILE* net = net_log.empty() ? nullptr : std::fopen(net_log.c_str(), "w");

  ros::Publisher pub;
  std::FILE* cmd = nullptr;
  if (!cmd_log.empty())
  {
    pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
    cmd = std::fopen(cmd_log.c_str(), "w");
    if (!waitForSubscribers(pub, subscribers, wait))
      return 1;
  }
  std::printf("link_probe: connected\n");
  std::fflush(stdout);
  const double start = wallNow();
  const long count = static_cast<long>(duration * rate);
  double next_net = start, next_switch = start;
  geometry_msgs::Twist msg;
  for (long k = 0; k < count && ros::ok(); ++k)
  {
    const double target = start + k / rate;
    while (wallNow() < target)
    {
      const double now = wallNow();
      if (net && now >= next_net)
      {
        logNetCounters(net, net_dev, now);
        next_net += 0.5;
      }
      if (!raw_topic.empty() && now >= next_switch)
      {
        followRawSwitch(nh, o, raw_cb, &raw_sub);
        next_switch += 0.05;
      }
      ros::WallDuration(0.002).sleep();
    }
    if (cmd)
    {
      msg.linear.x = 0.210 + 0.002 * (k % 100);
      const double t = wallNow();
      pub.publish(msg);
      std::fprintf(cmd, "%ld,%.6f,%.4f\n", k, t, msg.linear.x);
      std::fflush(cmd);
    }
  }
  std::printf("link_probe: done\n");
  std::fflush(stdout);
  // No orderly unregistration: the master may be gone already.
  std::_Exit(0);
}
