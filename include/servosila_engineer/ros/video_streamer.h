// ROS adapter of one camera's RTSP stream (stream/rtsp_streamer.h): image_raw in
// its namespace -> H.264 -> rtsp://HOST:~port~mount. In the cameras' nodelet manager
// the frames arrive without a copy and go to GStreamer without one. Lazy end to
// end: image_raw is subscribed only while an RTSP client watches, so an unwatched
// camera stays STREAMOFF. Bitrate and max_fps change at runtime through the
// dynamic_reconfigure protocol (~set_parameters), as the camera's controls do.
#pragma once

#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <diagnostic_updater/diagnostic_updater.h>

#include "servosila_engineer/ros/camera_controls.h"
#include "servosila_engineer/ros/diagnostics_timer.h"
#include "servosila_engineer/stream/rtsp_streamer.h"

namespace servosila_engineer
{
struct VideoStreamerParams
{
  stream::ServerConfig server;
  stream::EncoderConfig encoder;
  std::string mount;  ///< default: the node's namespace ("/front_zoom", "/stereo/left")
  int max_clients = 4;
};

class VideoStreamer
{
public:
  VideoStreamer(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
  ~VideoStreamer();
  /// Reads the parameters, binds the port and mounts the stream. Throws
  /// std::runtime_error naming a bad parameter, a port in use or an unknown encoder.
  void start();
  void stop();

private:
  VideoStreamerParams readParams() const;
  void onActive(bool active);
  void followWishes();
  void onImage(const sensor_msgs::ImageConstPtr& image);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  std::string setControl(const std::string& name, std::int64_t value);
  std::vector<camera::ControlInfo> controls();

  ros::NodeHandle nh_, private_nh_;
  VideoStreamerParams params_;
  std::shared_ptr<stream::RtspServer> server_;
  std::unique_ptr<stream::RtspMount> mount_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  std::unique_ptr<CameraControlServer> controls_;
  DiagnosticsTimer diagnostics_timer_;  // one forced update per report
  std::string url_;

  // The subscription follows the mount's ActiveFn on subscriber_thread_ (only that
  // thread touches sub_ until stop() has joined it).
  std::mutex wish_mutex_;
  std::condition_variable wish_cv_;
  bool want_subscribed_ = false, stopping_ = false;
  std::thread subscriber_thread_;
  ros::Subscriber sub_;

  std::mutex diag_mutex_;
  stream::MountStats last_stats_;
  double last_time_ = 0.0;
};

}  // namespace servosila_engineer
