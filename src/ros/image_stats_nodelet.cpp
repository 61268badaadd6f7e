// servosila_engineer/ImageStats: watches image topics and reports, per topic, the
// frames received, their rate, the latency from the header stamp (the capture time)
// to receipt, and, for the V4L2 test producer's frames, how many are missing from
// its counter, how many are not pixel-exact and how many came twice. In the cameras' nodelet manager it
// sees each frame without a copy, so it measures the drivers rather than the
// transport; in a manager of its own it measures what any subscriber gets.
//
// Parameters: ~topics (list of image topics), ~test_pattern (bool, false),
// ~check_every (8: every 8th test frame is compared byte for byte, the others by
// their counter header; 0: headers only), ~queue_size (20). Reports on /diagnostics, one status per topic, named
// "<node>: <topic>", with cumulative counts and the latency percentiles of the last
// 300 frames.
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <pluginlib/class_list_macros.hpp>

#include <algorithm>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <sensor_msgs/Image.h>

#include "servosila_engineer/camera/v4l2_output.h"
#include "servosila_engineer/ros/params.h"

namespace servosila_engineer
{
class ImageStatsNodelet : public nodelet::Nodelet
{
private:
  struct Topic
  {
    std::string name;
    ros::Subscriber sub;
    std::mutex mutex;
    std::uint64_t frames = 0, missing = 0, bad = 0, repeated = 0;
    std::int64_t last_counter = -1;
    double first_stamp = 0.0, last_stamp = 0.0;
    std::deque<double> latency;  // s, the last 300
  };

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    std::vector<std::string> topics;
    int queue = 20;
    try
    {
      readParam(pnh, "topics", &topics, "a list of image topics");
      readParam(pnh, "test_pattern", &test_pattern_, "a boolean");
      readParam(pnh, "queue_size", &queue, "an integer");
      readParam(pnh, "check_every", &check_every_, "an integer");
      if (check_every_ < 0)
        badParam(pnh, "check_every", "must be >= 0");
      if (topics.empty())
        badParam(pnh, "topics", "no image topics given");
      if (queue < 1 || queue > 1000)
        badParam(pnh, "queue_size", "must be in 1..1000");
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      throw;
    }
    updater_.reset(new diagnostic_updater::Updater(nh, pnh, pnh.getNamespace()));
    updater_->setHardwareID("none");
    for (const auto& t : topics)
    {
      std::unique_ptr<Topic> topic(new Topic);
      Topic* raw = topic.get();
      topic->name = nh.resolveName(t);
      topic->sub = nh.subscribe<sensor_msgs::Image>(
          t, static_cast<std::uint32_t>(queue), [this, raw](const sensor_msgs::ImageConstPtr& m) { onImage(raw, m); });
      updater_->add(topic->name, [raw](diagnostic_updater::DiagnosticStatusWrapper& s) { report(raw, s); });
      topics_.push_back(std::move(topic));
    }
    timer_ = nh.createWallTimer(ros::WallDuration(0.1), [this](const ros::WallTimerEvent&) { updater_->update(); });
  }

  void onImage(Topic* t, const sensor_msgs::ImageConstPtr& m)
  {
    const double now = ros::Time::now().toSec();
    const double stamp = m->header.stamp.toSec();
    std::int64_t counter = -1;
    bool bad = false;
    if (test_pattern_)
    {
      // The counter header of every frame; every check_every-th frame byte for byte.
      if (m->data.size() >= 8)
      {
        std::uint32_t a = 0, b = 0;
        std::memcpy(&a, m->data.data(), 4);
        std::memcpy(&b, m->data.data() + 4, 4);
        counter = a == b ? a : -1;
      }
      if (counter >= 0 && check_every_ > 0 && counter % check_every_ == 0)
        counter = camera::checkTestFrame(m->data.data(), m->data.size());
      bad = counter < 0;
    }
    std::lock_guard<std::mutex> l(t->mutex);
    if (t->frames == 0)
      t->first_stamp = stamp;
    ++t->frames;
    t->last_stamp = stamp;
    t->latency.push_back(now - stamp);
    if (t->latency.size() > 300)
      t->latency.pop_front();
    if (bad)
      ++t->bad;
    if (counter >= 0)
    {
      if (t->last_counter >= 0 && counter > t->last_counter + 1)
        t->missing += static_cast<std::uint64_t>(counter - t->last_counter - 1);
      if (counter == t->last_counter)
        ++t->repeated;  // the same frame published again
      t->last_counter = counter;
    }
  }

  static void report(Topic* t, diagnostic_updater::DiagnosticStatusWrapper& s)
  {
    std::lock_guard<std::mutex> l(t->mutex);
    std::vector<double> lat(t->latency.begin(), t->latency.end());
    std::sort(lat.begin(), lat.end());
    auto pct = [&](double p) { return lat.empty() ? 0.0 : lat[static_cast<std::size_t>(p * (lat.size() - 1))]; };
    const double span = t->last_stamp - t->first_stamp;
    s.summary(t->frames > 0 ? diagnostic_msgs::DiagnosticStatus::OK : diagnostic_msgs::DiagnosticStatus::WARN,
              t->frames > 0 ? "receiving" : "no frames yet");
    s.add("frames", t->frames);
    s.addf("first stamp", "%.6f", t->first_stamp);
    s.addf("last stamp", "%.6f", t->last_stamp);
    s.addf("rate (Hz)", "%.3f", t->frames > 1 && span > 0 ? static_cast<double>(t->frames - 1) / span : 0.0);
    s.addf("latency p50 (ms)", "%.3f", 1e3 * pct(0.5));
    s.addf("latency p99 (ms)", "%.3f", 1e3 * pct(0.99));
    s.add("missing", t->missing);
    s.add("bad", t->bad);
    s.add("repeated", t->repeated);
  }

  bool test_pattern_ = false;
  int check_every_ = 8;
  std::vector<std::unique_ptr<Topic>> topics_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer timer_;
};

}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::ImageStatsNodelet, nodelet::Nodelet)
