// servosila_engineer/ImageStats: watches image topics and reports, per topic, the
// frames received, their rate, the latency from the header stamp (the capture time)
// to receipt, and, for the V4L2 test producer's frames, how many are missing from
// its counter, how many are not pixel-exact and how many came twice. In the cameras' nodelet manager it
// sees each frame without a copy, so it measures the drivers rather than the
// transport; in a manager of its own it measures what any subscriber gets. An image
// whose header does not describe its data (sizes, step, data size or encoding:
// image::checkImage) is refused: counted ("refused"), named in a throttled WARN, and
// not counted as a frame.
//
// Parameters: ~topics (list of image topics), ~test_pattern (bool, false),
// ~check_every (8: every 8th test frame is compared byte for byte, the others by
// their counter header; 0: headers only), ~queue_size (20), ~diagnostic_period (1 s:
// one report per period, at least 0.1 s). Reports on /diagnostics, one status per topic, named
// "<node>: <topic>", with cumulative counts and the latency percentiles of the last
// 300 frames.
//
// The counting is ImageTopicStats (ros/image_stats.h), ROS-free.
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
#include "servosila_engineer/image/convert.h"
#include "servosila_engineer/ros/diagnostics_timer.h"
#include "servosila_engineer/ros/image_stats.h"
#include "servosila_engineer/ros/params.h"

namespace servosila_engineer
{
std::string ImageTopicStats::onImage(const sensor_msgs::Image& m, double now)
{
  std::string why = image::checkImage(m.width, m.height, m.step, m.data.size(), m.encoding);
  if (!why.empty())
  {
    std::lock_guard<std::mutex> l(mutex_);
    ++c_.refused;
    c_.last_refusal = why;
    return why;
  }
  const double stamp = m.header.stamp.toSec();
  std::int64_t counter = -1;
  bool bad = false;
  if (test_pattern_)
  {
    // The counter header of every frame; every check_every-th frame byte for byte.
    if (m.data.size() >= 8)
    {
      std::uint32_t a = 0, b = 0;
      std::memcpy(&a, m.data.data(), 4);
      std::memcpy(&b, m.data.data() + 4, 4);
      counter = a == b ? a : -1;
    }
    if (counter >= 0 && check_every_ > 0 && counter % check_every_ == 0)
      counter = camera::checkTestFrame(m.data.data(), m.data.size());
    bad = counter < 0;
  }
  std::lock_guard<std::mutex> l(mutex_);
  if (c_.frames == 0)
    c_.first_stamp = stamp;
  ++c_.frames;
  c_.last_stamp = stamp;
  latency_.push_back(now - stamp);
  if (latency_.size() > 300)
    latency_.pop_front();
  if (bad)
    ++c_.bad;
  if (counter >= 0)
  {
    if (last_counter_ >= 0 && counter > last_counter_ + 1)
      c_.missing += static_cast<std::uint64_t>(counter - last_counter_ - 1);
    if (counter == last_counter_)
      ++c_.repeated;  // the same frame published again
    last_counter_ = counter;
  }
  return std::string();
}

ImageTopicCounts ImageTopicStats::counts() const
{
  std::lock_guard<std::mutex> l(mutex_);
  ImageTopicCounts c = c_;
  std::vector<double> lat(latency_.begin(), latency_.end());
  std::sort(lat.begin(), lat.end());
  auto pct = [&](double p) { return lat.empty() ? 0.0 : lat[static_cast<std::size_t>(p * (lat.size() - 1))]; };
  c.latency_p50 = pct(0.5);
  c.latency_p99 = pct(0.99);
  return c;
}

class ImageStatsNodelet : public nodelet::Nodelet
{
private:
  struct Topic
  {
    Topic(bool test_pattern, int check_every) : stats(test_pattern, check_every) {}
    std::string name;
    ros::Subscriber sub;
    ImageTopicStats stats;
    std::uint64_t reported_refused = 0;  // refused at the last report (the updater's thread only)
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
      std::unique_ptr<Topic> topic(new Topic(test_pattern_, check_every_));
      Topic* raw = topic.get();
      topic->name = nh.resolveName(t);
      topic->sub = nh.subscribe<sensor_msgs::Image>(
          t, static_cast<std::uint32_t>(queue),
          [this, raw](const sensor_msgs::ImageConstPtr& m)
          {
            const std::string why = raw->stats.onImage(*m, ros::Time::now().toSec());
            if (!why.empty())
              NODELET_WARN_THROTTLE(5.0, "%s: image refused: %s", raw->name.c_str(), why.c_str());
          });
      updater_->add(topic->name, [raw](diagnostic_updater::DiagnosticStatusWrapper& s) { report(raw, s); });
      topics_.push_back(std::move(topic));
    }
    // One forced update per ~diagnostic_period (ros/diagnostics_timer.h), not a 10 Hz poll.
    timer_.start(nh, updater_.get());
  }

  static void report(Topic* t, diagnostic_updater::DiagnosticStatusWrapper& s)
  {
    const ImageTopicCounts c = t->stats.counts();
    const double span = c.last_stamp - c.first_stamp;
    const std::uint64_t refused_now = c.refused - t->reported_refused;
    t->reported_refused = c.refused;
    if (refused_now > 0)
      s.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "%llu image(s) refused since the last report: %s",
                 static_cast<unsigned long long>(refused_now), c.last_refusal.c_str());
    else
      s.summary(c.frames > 0 ? diagnostic_msgs::DiagnosticStatus::OK : diagnostic_msgs::DiagnosticStatus::WARN,
                c.frames > 0 ? "receiving" : "no frames yet");
    s.add("frames", c.frames);
    s.addf("first stamp", "%.6f", c.first_stamp);
    s.addf("last stamp", "%.6f", c.last_stamp);
    s.addf("rate (Hz)", "%.3f", c.frames > 1 && span > 0 ? static_cast<double>(c.frames - 1) / span : 0.0);
    s.addf("latency p50 (ms)", "%.3f", 1e3 * c.latency_p50);
    s.addf("latency p99 (ms)", "%.3f", 1e3 * c.latency_p99);
    s.add("missing", c.missing);
    s.add("bad", c.bad);
    s.add("repeated", c.repeated);
    s.add("refused", c.refused);
    s.add("last refusal", c.last_refusal.empty() ? std::string("-") : c.last_refusal);
  }

  bool test_pattern_ = false;
  int check_every_ = 8;
  std::vector<std::unique_ptr<Topic>> topics_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  DiagnosticsTimer timer_;  // one forced update per report
};

}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::ImageStatsNodelet, nodelet::Nodelet)
