// A camera view's rectification (the view's "rectified" toggle): the camera's
// calibration, a plain copy of its sensor_msgs/CameraInfo (K, D, R, P, distortion
// model, size), and the maps it makes for one frame size, built once per (calibration,
// frame size) and applied with cv::remap where the frames are converted: RosLink's
// thread for a topic, GStreamer's for an RTSP stream, never the widget thread. As
// image_geometry's PinholeCameraModel rectifies: cv::initUndistortRectifyMap for
// plumb_bob and rational_polynomial, cv::fisheye::initUndistortRectifyMap for
// equidistant, with R and the left 3x3 of P. A frame of another size than the
// calibration's (an RTSP stream downscaled for the link) is rectified with the
// calibration scaled to it (scaledCalibration). An uncalibrated camera (K zero), or
// none known yet, passes its frames through, and says so. ROS-free (OpenCV inside).
#pragma once

#include <QImage>
#include <QString>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace gui
{
/// sensor_msgs/CameraInfo's calibration, ROS-free (row-major, as there).
struct CameraCalibration
{
  int width = 0, height = 0;
  std::string distortion_model;  ///< plumb_bob, rational_polynomial or equidistant
  std::vector<double> D;
  std::array<double, 9> K{}, R{};
  std::array<double, 12> P{};
  /// K[0] != 0 and a size (as image_geometry and camera_info_scaling.h read it).
  bool calibrated() const { return K[0] != 0.0 && width > 0 && height > 0; }
  bool operator==(const CameraCalibration& o) const
  {
    return width == o.width && height == o.height && distortion_model == o.distortion_model && D == o.D && K == o.K &&
           R == o.R && P == o.P;
  }
  bool operator!=(const CameraCalibration& o) const { return !(*this == o); }
};

/// The calibration for frames of width x height: ros/camera_info_scaling.h's
/// scaledCameraInfo on this struct (a centre-aligned resampling, s = new / old size per
/// axis: f' = s f, c' = (c + 0.5) s - 0.5, on K and on P's f, c and T; D and R kept;
/// uncalibrated stays so, with K = P = 0). The GUI's library is ROS-free, hence its own
/// copy; the rostest checks it against scaledCameraInfo.
CameraCalibration scaledCalibration(const CameraCalibration& calib, int width, int height);

class Rectifier
{
public:
  Rectifier();
  ~Rectifier();
  Rectifier(const Rectifier&) = delete;
  Rectifier& operator=(const Rectifier&) = delete;

  /// Any thread: the view's toggle. Off: apply() passes the frames through, silently.
  void setEnabled(bool on) { enabled_ = on; }
  bool enabled() const { return enabled_; }
  /// Any thread: the camera's calibration (each camera_info). The same one again keeps
  /// the maps; another one rebuilds them at the next frame.
  void setCalibration(const CameraCalibration& calib);
  /// Any thread: no calibration known ("no camera_info yet"), e.g. another camera.
  void clearCalibration();
  /// The converting thread: an RGB888 frame rectified, if enabled and calibrated; else
  /// the frame itself. note: "" when off, "rectified" (with the calibration's size if it
  /// was scaled), or why not ("no camera_info yet", "uncalibrated: not rectified", ...).
  QImage apply(const QImage& rgb, QString* note);
  /// How many times maps were built (each a new calibration or frame size).
  int mapBuilds() const { return builds_; }

private:
  struct Maps;
  static std::shared_ptr<const Maps> build(const CameraCalibration& calib, int width, int height,
                                           std::uint64_t generation);

  std::atomic<bool> enabled_{false};
  std::atomic<int> builds_{0};
  std::mutex mutex_;  // what follows
  bool known_ = false;
  CameraCalibration calibration_;
  std::uint64_t generation_ = 0;      // of calibration_ (and of known_)
  std::shared_ptr<const Maps> maps_;  // the last built, for its generation and size
};

}  // namespace gui
}  // namespace servosila_engineer
