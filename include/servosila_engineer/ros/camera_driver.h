// ROS adapter of one camera: parameters -> CaptureConfig, a capture thread blocked
// in poll() on its FrameSource, an image_transport CameraPublisher (image_raw +
// camera_info), camera_info_manager, lazy streaming, reconnects and diagnostics.
// The capture itself is the ROS-free camera core (camera/).
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/update_functions.h>
#include <image_transport/image_transport.h>

#include "servosila_engineer/camera/frame_source.h"
#include "servosila_engineer/ros/camera_calibration_server.h"
#include "servosila_engineer/ros/camera_controls.h"
#include "servosila_engineer/ros/diagnostics_timer.h"

namespace servosila_engineer
{
struct CameraParams
{
  camera::CaptureConfig capture;
  std::string pixel_format = "YUYV";
  std::string encoding;  // derived from pixel_format unless set
  std::string frame_id = "camera";
  std::string camera_name = "camera";
  std::string camera_info_url;
  std::string distortion_model;  // the lens model the calibration should use ("": any); diagnostics compare
  std::string replay_file;       // if set, replay raw frames from this file instead of V4L2
  bool lazy = true;
  double reconnect_interval = 1.0;  // s
  int realtime_priority = 0;        // SCHED_FIFO priority of the capture thread, 1..99; 0: normal scheduling
  double stall_timeout = 0.0;       // s without a frame while streaming before a reopen; 0: 4 periods, >= 0.1 s
  std::map<std::string, int> controls;
  std::string stereo_peer;       // camera namespace of the other stereo camera ("left" or "/stereo/left")
  double max_stereo_skew = 0.0;  // s; 0: half a frame period
  bool to_uyvy = false;          // encoding yuv422 for a YUYV camera: byte pairs swapped in the one pass over the frame
  std::string io_method = "auto";  // auto, userptr (zero-copy) or mmap (+ one copy); see capture.io_method
};

class CameraDriver
{
public:
  CameraDriver(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
  ~CameraDriver();
  CameraDriver(const CameraDriver&) = delete;
  CameraDriver& operator=(const CameraDriver&) = delete;

  /// Reads and validates the parameters and starts the capture thread. A device
  /// that cannot be opened is not an error here: the thread keeps retrying and
  /// diagnostics say why. Throws std::runtime_error naming a bad parameter.
  void start();
  void stop();

private:
  enum class State
  {
    kDisconnected,
    kIdle,
    kStreaming
  };
  CameraParams readParams() const;
  void setUpDiagnostics();  ///< the updater, its tasks and the timer that publishes them
  void captureLoop();
  // captureLoop's phases. openSource and startStreaming return false after a failure
  // (reported, and waited out for reconnect_interval).
  bool openSource(bool* ever_opened);
  void idle();  ///< nobody subscribes: stop streaming, sleep until someone does
  bool startStreaming();
  void grabFrame(int timeout_ms, bool* first_frame);
  void connectionChanged();
  bool wanted() const;
  void publish(const std::uint8_t* data, std::size_t size, const camera::FrameInfo& info);
  void setState(State s, const std::string& why);
  void applyControls();
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void diagnoseSkew(diagnostic_updater::DiagnosticStatusWrapper& status);
  void measureSkew(double stamp);
  void closeSource();
  std::string setControl(const std::string& name, std::int64_t value);
  std::vector<camera::ControlInfo> queryControls();
  static const char* stateName(State s);

  ros::NodeHandle nh_, private_nh_;
  CameraParams params_;
  class MessagePool;
  void publishColor(const sensor_msgs::Image& raw);
  void publishMono(const sensor_msgs::Image& raw);
  /// raw as rgb8 (color) or mono8 from pool onto pub; false (logged) if it cannot be converted.
  bool publishConverted(const sensor_msgs::Image& raw, MessagePool* pool, image_transport::Publisher* pub, bool color);

  std::unique_ptr<camera::FrameSource> source_;
  std::shared_ptr<MessagePool> messages_;  // the copy path's recycled messages
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::CameraPublisher pub_;
  // image_color (rgb8), for a colour encoding other than rgb8: converted only while
  // it has subscribers, so stock tools (cv_bridge) can show every camera.
  image_transport::Publisher color_pub_;
  bool has_color_ = false;
  std::shared_ptr<MessagePool> color_messages_;
  std::atomic<std::uint64_t> color_published_{0};
  std::atomic<double> color_time_{0.0};  // s, the last conversion
  // image_mono (mono8), image_proc's name: what rectify and cameracalibrator.py take.
  image_transport::Publisher mono_pub_;
  bool has_mono_ = false;
  std::shared_ptr<MessagePool> mono_messages_;
  std::atomic<std::uint64_t> mono_published_{0};
  std::unique_ptr<CameraCalibrationServer> calibration_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  std::unique_ptr<diagnostic_updater::FrequencyStatus> frequency_;
  double min_freq_ = 0.0, max_freq_ = 0.0;
  DiagnosticsTimer diagnostics_timer_;  // one forced update per report
  std::unique_ptr<CameraControlServer> controls_;
  // Held by the capture thread while it opens or closes the device and by control
  // calls from ROS callbacks, so a control never goes to a closed (or reused) fd.
  std::mutex device_mutex_;
  std::string board_key_, peer_key_;

  std::thread thread_;
  std::atomic<bool> running_{false};
  std::mutex mutex_;  // guards state_, last_error_, wake_ waits
  std::condition_variable wake_;
  State state_ = State::kDisconnected;
  std::string last_error_;
  std::atomic<std::uint64_t> reconnects_{0}, published_{0};
  std::atomic<double> last_stamp_{0.0};
  std::atomic<std::uint64_t> dropped_{0}, error_buffers_{0}, short_buffers_{0}, gaps_{0};
  std::atomic<std::uint64_t> oversized_buffers_{0}, dequeue_stamped_{0};
  std::atomic<std::uint64_t> last_gap_{0};  // from << 32 | to
  std::atomic<double> last_gap_interval_{0.0}, max_dequeue_interval_{0.0};
  // The longest publish() of a frame (copy, CameraInfo, in-process delivery) since the
  // last diagnostics, s: written by the capture thread, taken by diagnose().
  std::atomic<double> max_publish_time_{0.0};
  std::atomic<std::uint64_t> last_copied_{0}, bytes_copied_{0}, held_waits_{0};
  std::atomic<int> io_method_{0};  // 0: not open, 1: mmap, 2: userptr

  struct SkewWindow
  {
    std::uint64_t pairs = 0;
    double sum_abs = 0.0, max_abs = 0.0, last = 0.0;
  };
  std::mutex skew_mutex_;
  SkewWindow skew_;
  double previous_stamp_ = 0.0;  // capture thread only
};

}  // namespace servosila_engineer
