#include "servosila_engineer/ros/camera_calibration_server.h"

#include <ros/package.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

#include "servosila_engineer/ros/camera_info_copy.h"

namespace servosila_engineer
{
sensor_msgs::CameraInfo toCameraInfo(const camera::Calibration& c)
{
  sensor_msgs::CameraInfo m;
  m.width = static_cast<std::uint32_t>(c.width);
  m.height = static_cast<std::uint32_t>(c.height);
  m.distortion_model = c.distortion_model;
  m.D = c.D;
  std::copy(c.K.begin(), c.K.end(), m.K.begin());
  std::copy(c.R.begin(), c.R.end(), m.R.begin());
  std::copy(c.P.begin(), c.P.end(), m.P.begin());
  return m;
}

camera::Calibration fromCameraInfo(const sensor_msgs::CameraInfo& info, const std::string& camera_name)
{
  camera::Calibration c;
  c.camera_name = camera_name;
  copyCameraInfo(info, &c);
  return c;
}

namespace
{
std::string rosHome()
{
  const char* home = std::getenv("ROS_HOME");
  if (home && *home)
    return home;
  const char* user = std::getenv("HOME");
  return std::string(user ? user : "") + "/.ros";
}
}  // namespace

CameraCalibrationServer::CameraCalibrationServer(const ros::NodeHandle& nh, const std::string& camera_name,
                                                 const std::string& url, const std::string& expected_model, int width,
                                                 int height)
    : camera_name_(camera_name), url_(url), expected_model_(expected_model), width_(width), height_(height)
{
  const std::string e = camera::resolveCalibrationUrl(url, camera_name, rosHome(), &ros::package::getPath, &path_);
  if (!e.empty())
    throw std::invalid_argument(e);
  load();
  ros::NodeHandle n(nh);
  service_ = n.advertiseService("set_camera_info", &CameraCalibrationServer::onSet, this);
}

void CameraCalibrationServer::load()
{
  std::lock_guard<std::mutex> l(mutex_);
  camera::Calibration c;
  std::string error;
  switch (camera::loadCalibrationFile(path_, &c, &error))
  {
    case camera::LoadResult::kNoFile:
      ROS_INFO("camera %s: uncalibrated (no calibration at %s; cameracalibrator.py's Commit writes it there)",
               camera_name_.c_str(), path_.c_str());
      use(camera::uncalibrated(camera_name_, width_, height_));
      return;
    case camera::LoadResult::kError:
      break;
    case camera::LoadResult::kLoaded:
      error = camera::checkCalibration(c, width_, height_);
      if (!error.empty())
        error = path_ + ": " + error;
      break;
  }
  if (!error.empty())
  {
    load_error_ = error;
    ROS_ERROR("camera %s: calibration refused: %s; the camera stays uncalibrated", camera_name_.c_str(), error.c_str());
    use(camera::uncalibrated(camera_name_, width_, height_));
    return;
  }
  if (!c.camera_name.empty() && c.camera_name != camera_name_)
    ROS_WARN("camera %s: %s was written for a camera named '%s'; used all the same", camera_name_.c_str(),
             path_.c_str(), c.camera_name.c_str());
  c.camera_name = camera_name_;
  source_ = "file";
  use(c);
  if (!c.calibrated())
  {
    ROS_INFO("camera %s: uncalibrated (%s holds a zero K)", camera_name_.c_str(), path_.c_str());
    return;
  }
  ROS_INFO("camera %s: calibrated (%s, fx %.2f fy %.2f cx %.2f cy %.2f) from %s", camera_name_.c_str(),
           c.distortion_model.c_str(), c.K[0], c.K[4], c.K[2], c.K[5], path_.c_str());
}

void CameraCalibrationServer::use(const camera::Calibration& c)
{
  calibration_ = c;
  message_ = toCameraInfo(c);
}

sensor_msgs::CameraInfoPtr CameraCalibrationServer::info(const std_msgs::Header& header, int width, int height)
{
  std::lock_guard<std::mutex> l(mutex_);
  width_ = width;
  height_ = height;
  sensor_msgs::CameraInfoPtr ci;
  if (calibration_.width == width && calibration_.height == height)
  {
    ci.reset(new sensor_msgs::CameraInfo(message_));
  }
  else
  {
    // Configured for one size, given another by the device: K would be wrong.
    ci.reset(new sensor_msgs::CameraInfo(toCameraInfo(camera::uncalibrated(camera_name_, width, height))));
    if (calibration_.calibrated())
    {
      ++size_mismatches_;
      size_error_ = "the calibration is for " + std::to_string(calibration_.width) + "x" +
                    std::to_string(calibration_.height) + ", the frames are " + std::to_string(width) + "x" +
                    std::to_string(height) + ": published uncalibrated";
      ROS_ERROR_THROTTLE(5.0, "camera %s: %s", camera_name_.c_str(), size_error_.c_str());
    }
  }
  ci->header = header;
  return ci;
}

bool CameraCalibrationServer::onSet(sensor_msgs::SetCameraInfo::Request& req, sensor_msgs::SetCameraInfo::Response& res)
{
  const camera::Calibration c = fromCameraInfo(req.camera_info, camera_name_);
  // One call at a time, so that the file ends as the calibration in use; mutex_ (which
  // the capture thread takes for every frame) is held only to change what is in use,
  // never while the file is written: a slow card must not hold up the camera.
  std::lock_guard<std::mutex> one_at_a_time(save_mutex_);
  {
    std::lock_guard<std::mutex> l(mutex_);
    const std::string why = camera::checkCalibration(c, width_, height_);
    if (!why.empty())
    {
      ++refused_;
      res.success = false;
      res.status_message = "refused, nothing saved: " + why;
      ROS_ERROR("camera %s: set_camera_info %s", camera_name_.c_str(), res.status_message.c_str());
      return true;
    }
    use(c);  // published from the next frame on
    source_ = "set_camera_info";
    load_error_.clear();
    size_error_.clear();
  }
  const std::string error = camera::saveCalibrationFile(path_, c);
  {
    std::lock_guard<std::mutex> l(mutex_);
    save_error_ = error;
  }
  res.success = error.empty();
  if (res.success)
  {
    res.status_message = "saved to " + path_;
    ROS_INFO("camera %s: new calibration (%s, fx %.2f fy %.2f) in use and saved to %s", camera_name_.c_str(),
             c.distortion_model.c_str(), c.K[0], c.K[4], path_.c_str());
  }
  else
  {
    res.status_message = error + "; the calibration is in use until the driver restarts";
    ROS_ERROR("camera %s: %s", camera_name_.c_str(), res.status_message.c_str());
  }
  return true;
}

void CameraCalibrationServer::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::lock_guard<std::mutex> l(mutex_);
  using diagnostic_msgs::DiagnosticStatus;
  const camera::Calibration& c = calibration_;
  status.add("camera_info_url", url_.empty() ? "(default)" : url_);
  status.add("file", path_);
  status.add("expected model", expected_model_.empty() ? "(any)" : expected_model_);
  status.add("set_camera_info refused", refused_);
  status.add("frames of another size than the calibration", size_mismatches_);
  if (c.calibrated())
  {
    status.add("model", c.distortion_model);
    status.addf("fx, fy (px)", "%.3f, %.3f", c.K[0], c.K[4]);
    status.addf("cx, cy (px)", "%.3f, %.3f", c.K[2], c.K[5]);
    status.add("from", source_);
  }
  if (!save_error_.empty())
    status.summaryf(DiagnosticStatus::WARN, "calibrated, NOT saved: %s", save_error_.c_str());
  else if (!size_error_.empty())
    status.summaryf(DiagnosticStatus::WARN, "uncalibrated: %s", size_error_.c_str());
  else if (!load_error_.empty())
    status.summaryf(DiagnosticStatus::WARN, "uncalibrated: refused %s", load_error_.c_str());
  else if (!c.calibrated())
    status.summary(DiagnosticStatus::OK, "uncalibrated");
  else if (!expected_model_.empty() && c.distortion_model != expected_model_)
    status.summaryf(DiagnosticStatus::WARN, "calibrated with %s, this camera's lens is %s", c.distortion_model.c_str(),
                    expected_model_.c_str());
  else
    status.summaryf(DiagnosticStatus::OK, "calibrated (%s)", c.distortion_model.c_str());
}

}  // namespace servosila_engineer
