// The rendered rig's cameras (issue 21): a perspective camera with known intrinsics and
// lens distortion (ROS's plumb_bob or equidistant), a pose, the projection OpenCV and ROS
// use, the truth as camera_info data (K, D, R, P) and its YAML, and the Bayer GRBG mosaic
// the robot's cameras give. ROS-free.
//
// Conventions, as OpenCV and ROS: pixel coordinates (u right, v down) have the centre of
// the top-left pixel at (0, 0), so a width x height image spans [-0.5, width - 0.5] x
// [-0.5, height - 0.5]; the camera's optical frame has x right, y down, z forward (m).
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace servosila_engineer
{
namespace rig
{
enum class DistortionModel
{
  kPlumbBob,    ///< ROS "plumb_bob": OpenCV's k1, k2, p1, p2, k3 (5 coefficients)
  kEquidistant  ///< ROS "equidistant": OpenCV's fisheye k1, k2, k3, k4 (4 coefficients)
};

/// "plumb_bob" or "equidistant".
const char* distortionName(DistortionModel m);

/// A camera's intrinsics and lens: sizes and the focal lengths and principal point in
/// pixels; d the distortion coefficients (unitless) of the model.
struct CameraModel
{
  int width = 744, height = 480;
  double fx = 340.0, fy = 340.0, cx = 371.5, cy = 239.5;
  DistortionModel model = DistortionModel::kPlumbBob;
  std::vector<double> d = std::vector<double>(5, 0.0);

  cv::Matx33d K() const { return cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1); }
  /// "" if usable: size 1..8192, finite positive focal lengths, finite centre, as many
  /// coefficients as the model has, all finite.
  std::string validate() const;
  bool operator==(const CameraModel& o) const;
};

/// A rigid transform from a child frame to its parent: x_parent = R * x_child + t, t in
/// metres. A camera's pose is camera-to-world (its optical frame is the child).
struct Pose
{
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d t = cv::Vec3d(0, 0, 0);

  cv::Vec3d apply(const cv::Vec3d& x) const { return R * x + t; }
  Pose inverse() const;
  /// this * o: first o, then this (x = this.R * (o.R * y + o.t) + this.t).
  Pose operator*(const Pose& o) const;
  /// Rotation from a Rodrigues vector (rad), then translation t (m).
  static Pose fromRvec(const cv::Vec3d& rvec, const cv::Vec3d& t);
  /// Rotation Rz(yaw) * Ry(pitch) * Rx(roll), angles in radians, then translation t (m).
  static Pose fromRpy(double roll, double pitch, double yaw, const cv::Vec3d& t);
  /// The Rodrigues vector of R (rad).
  cv::Vec3d rvec() const;
};

/// Projects points in the camera's optical frame (m, z > 0) into its distorted image
/// (pixels), as cv::projectPoints or cv::fisheye::projectPoints do. "" on success.
std::string projectPoints(const CameraModel& camera, const std::vector<cv::Point3d>& points,
                          std::vector<cv::Point2d>* pixels);

/// Undistorts pixels into normalized image coordinates (x/z, y/z) of the optical frame,
/// iterating until the point re-distorts onto the pixel. "" on success; an error if the
/// inverse did not converge within max_residual_px (pixels) anywhere.
std::string undistortToNormalized(const CameraModel& camera, const std::vector<cv::Point2f>& pixels,
                                  std::vector<cv::Point2f>* normalized, double max_residual_px = 1e-3);

/// ROS camera_info as camera_calibration_parsers writes it: K (pixels), D, R (the
/// rectifying rotation, rectified-from-camera), P (3x4, the rectified projection, P(0,3)
/// = -fx' * baseline for a right camera, in pixels * metres).
struct CameraInfo
{
  std::string camera_name;
  int width = 0, height = 0;
  std::string distortion_model;
  std::vector<double> d;
  cv::Matx33d K = cv::Matx33d::eye();
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Matx34d P = cv::Matx34d::zeros();
};

/// A single camera's truth: R = I, P = [K | 0].
CameraInfo monoCameraInfo(const CameraModel& camera, const std::string& name);
/// The YAML of camera_calibration_parsers (image_width, image_height, camera_name,
/// camera_matrix, distortion_model, distortion_coefficients, rectification_matrix,
/// projection_matrix).
std::string cameraInfoYaml(const CameraInfo& info);
/// Writes cameraInfoYaml(info) to path; "" on success.
std::string writeCameraInfoYaml(const CameraInfo& info, const std::string& path);

/// The Bayer GRBG mosaic of a packed RGB image (CV_8UC3, R G B order): row 0 is
/// G R G R ..., row 1 B G B G ... (OpenCV calls this layout BayerGB: cv::COLOR_BayerGB2RGB
/// demosaics it). Empty if rgb is not CV_8UC3.
cv::Mat toBayerGrbg(const cv::Mat& rgb);

}  // namespace rig
}  // namespace servosila_engineer
