// The operator's side of a camera stream: one RTSP URL (~url) -> image_raw
// (sensor_msgs/Image, rgb8) + camera_info in the node's namespace, stamped with the
// capture time the stream carries (stream/frame_stamp.h), so rviz, image_view and
// rosbag on the operator's machine see the camera's own times. Lazy: it connects only
// while image_raw or camera_info has a subscriber (~lazy). It reconnects by itself.
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>

#include <camera_info_manager/camera_info_manager.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <image_transport/image_transport.h>

#include "servosila_engineer/ros/diagnostics_timer.h"
#include "servosila_engineer/stream/stream_receiver.h"

namespace servosila_engineer
{
struct StreamClientParams
{
  stream::ReceiverConfig receiver;
  std::string frame_id;         ///< default: from the URL's path, /stereo/left -> stereo_left_optical_frame
  std::string camera_name;      ///< default: the same without _optical_frame
  std::string camera_info_url;  ///< camera_info_manager URL; empty: K = 0, the size of the frames
  std::string auth_file;        ///< read by stream::clientCredentials; the password never on the parameter server
  bool lazy = true;
};

/// frame_id for a stream URL's path: rtsp://h:8554/stereo/left -> stereo_left_optical_frame.
std::string frameIdForUrl(const std::string& url);

class StreamClient
{
public:
  StreamClient(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
  ~StreamClient();
  /// Reads the parameters and starts (or waits for a subscriber, if lazy). Throws
  /// std::runtime_error naming a bad parameter or a missing GStreamer element.
  void start();
  void stop();

private:
  StreamClientParams readParams() const;
  void connectionChanged();
  void logSummary(const stream::ReceiverStats& s) const;
  void onFrame(const stream::DecodedFrame& f);
  void onState(stream::ReceiverState s, const std::string& why);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  std::uint64_t backwardsHere() const;  // frames onFrame dropped (no stamp, arrival time not later)

  ros::NodeHandle nh_, private_nh_;
  StreamClientParams params_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::CameraPublisher pub_;
  std::unique_ptr<camera_info_manager::CameraInfoManager> info_manager_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  DiagnosticsTimer diagnostics_timer_;  // one forced update per report

  std::mutex receiver_mutex_;
  std::unique_ptr<stream::StreamReceiver> receiver_;

  mutable std::mutex stats_mutex_;
  std::uint64_t published_ = 0, unstamped_ = 0, bytes_ = 0;
  std::uint64_t backwards_ = 0;           // dropped here: a stamp not after last_stamp_
  ros::Time last_stamp_;                  // the last header.stamp published
  std::uint64_t reported_backwards_ = 0;  // frames dropped backwards at the last report
  // Frames the receivers already stopped (lazy: one per subscription) dropped, so the
  // diagnostics' drop counts cover the node's life, not only the current connection.
  std::uint64_t damaged_earlier_ = 0, backwards_earlier_ = 0;
  double latency_sum_ = 0.0, latency_max_ = 0.0;
  std::uint64_t latency_n_ = 0;
  std::uint64_t window_published_ = 0, window_bytes_ = 0;
  double window_start_ = 0.0;
  stream::ReceiverState state_ = stream::ReceiverState::kStopped;
  std::string state_why_;
};

}  // namespace servosila_engineer
