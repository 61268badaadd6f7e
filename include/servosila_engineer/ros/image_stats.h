// The ROS-free core of servosila_engineer/ImageStats (src/ros/image_stats_nodelet.cpp):
// one image topic's counts. Needs no roscore: the messages come in as they are, with
// the time they were received (s); the nodelet only subscribes and reports.
#pragma once

#include <cstdint>
#include <deque>
#include <mutex>
#include <string>

#include <sensor_msgs/Image.h>

namespace servosila_engineer
{
/// Counts of one topic since construction (a copy: see ImageTopicStats::counts).
struct ImageTopicCounts
{
  std::uint64_t frames = 0;                    ///< images taken (refused ones not included)
  std::uint64_t refused = 0;                   ///< images whose header does not describe their data (image::checkImage)
  std::uint64_t missing = 0;                   ///< test pattern: frames missing from the producer's counter
  std::uint64_t bad = 0;                       ///< test pattern: frames not pixel-exact, or without a counter
  std::uint64_t repeated = 0;                  ///< test pattern: the same frame twice
  double first_stamp = 0.0, last_stamp = 0.0;  ///< s, of the frames taken
  double latency_p50 = 0.0, latency_p99 = 0.0;  ///< s from the header stamp to receipt, of the last 300 taken
  std::string last_refusal;                     ///< why the last refused image was refused ("" if none was)
};

class ImageTopicStats
{
public:
  /// test_pattern: the frames are the V4L2 test producer's (camera/v4l2_output.h): their
  /// counter is read and every check_every-th frame compared byte for byte (0: none).
  ImageTopicStats(bool test_pattern, int check_every) : test_pattern_(test_pattern), check_every_(check_every) {}

  /// One message, received at `now` (s, the clock of its header stamps). "" if it is
  /// taken, else why it is refused: its header does not describe its data (sizes,
  /// step, data size, encoding: image::checkImage). A refused image is counted in
  /// `refused` and nothing else. Thread-safe.
  std::string onImage(const sensor_msgs::Image& image, double now);
  ImageTopicCounts counts() const;

private:
  const bool test_pattern_;
  const int check_every_;
  mutable std::mutex mutex_;
  ImageTopicCounts c_;
  std::int64_t last_counter_ = -1;
  std::deque<double> latency_;  // s, the last 300
};

}  // namespace servosila_engineer
