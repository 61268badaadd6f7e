// A camera's calibration in ROS: the camera_info it publishes with each frame, the
// `set_camera_info` service that cameracalibrator.py's Commit calls, and the file at
// `~camera_info_url`. Takes the place of camera_info_manager, which accepts any size
// and any model and publishes a calibration that does not fit the camera.
//
// - At start: the file at the URL is loaded and checked against the camera's size;
//   a file of another size, an unknown model, the wrong number of coefficients or a
//   malformed file is refused with an error naming the file, and the camera stays
//   uncalibrated. No file: uncalibrated (the real size, zero K, as image_proc expects).
// - set_camera_info: refused with a reason (nothing changes, nothing is saved) if the
//   calibration does not fit the frames the camera gives; else it is published from
//   the next frame on and saved to the URL's file. A file that cannot be written is
//   reported (success false, and in diagnostics); the calibration stays in use until
//   the driver restarts.
#pragma once

#include <ros/ros.h>

#include <mutex>
#include <string>

#include <diagnostic_updater/DiagnosticStatusWrapper.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/SetCameraInfo.h>

#include "servosila_engineer/camera/calibration.h"

namespace servosila_engineer
{
/// CameraInfo <-> Calibration (binning and ROI are not used: zero).
sensor_msgs::CameraInfo toCameraInfo(const camera::Calibration& c);
camera::Calibration fromCameraInfo(const sensor_msgs::CameraInfo& info, const std::string& camera_name);

class CameraCalibrationServer
{
public:
  /// nh: the camera's namespace (the service is nh/set_camera_info). url "" is
  /// camera_info_manager's default, file://${ROS_HOME}/camera_info/${NAME}.yaml.
  /// expected_model: the lens model this camera is calibrated with ("" any); a
  /// calibration with another one is used and diagnostics say so. width x height:
  /// the configured frame size, until frames say otherwise. Throws
  /// std::invalid_argument for a URL that cannot be resolved.
  CameraCalibrationServer(const ros::NodeHandle& nh, const std::string& camera_name, const std::string& url,
                          const std::string& expected_model, int width, int height);

  /// The camera_info of a width x height frame with this header. A calibration of
  /// another size (a device that gave another size than configured) is not
  /// published: the frame goes out uncalibrated, and diagnostics say why.
  sensor_msgs::CameraInfoPtr info(const std_msgs::Header& header, int width, int height);

  /// The "calibration" diagnostic status.
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  const std::string& path() const { return path_; }

private:
  bool onSet(sensor_msgs::SetCameraInfo::Request& req, sensor_msgs::SetCameraInfo::Response& res);
  void load();
  void use(const camera::Calibration& c);  // mutex_ held

  std::string camera_name_, url_, expected_model_, path_;
  std::mutex mutex_;
  std::mutex save_mutex_;  // one set_camera_info at a time (taken before mutex_)
  camera::Calibration calibration_;
  sensor_msgs::CameraInfo message_;  // calibration_ as a message
  int width_, height_;               // the frames' size: configured, then the last frame's
  std::string load_error_, save_error_, size_error_;
  std::string source_;  // where the calibration in use came from ("file", "set_camera_info")
  unsigned long refused_ = 0, size_mismatches_ = 0;
  ros::ServiceServer service_;
};

}  // namespace servosila_engineer
