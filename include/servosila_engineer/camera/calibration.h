// A camera's calibration as camera_info carries it (K, D, R, P and the image size),
// its YAML file (the layout camera_calibration_parsers and cameracalibrator.py write)
// and the checks a driver makes before it publishes one. ROS-free: the camera
// driver turns it into a sensor_msgs/CameraInfo.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace camera
{
/// The distortion models a calibration may use, as camera_info names them.
constexpr const char* kPlumbBob = "plumb_bob";                      ///< k1 k2 p1 p2 k3 (5)
constexpr const char* kRationalPolynomial = "rational_polynomial";  ///< k1 k2 p1 p2 k3 k4 k5 k6 (8)
constexpr const char* kEquidistant = "equidistant";                 ///< fisheye k1 k2 k3 k4 (4)

/// How many coefficients a model takes (0: an unknown model).
std::size_t distortionCoefficients(const std::string& model);

struct Calibration
{
  std::string camera_name;
  int width = 0, height = 0;  ///< px
  std::string distortion_model;
  std::vector<double> D;
  std::array<double, 9> K{};   ///< row-major, px
  std::array<double, 9> R{};   ///< row-major rectification rotation
  std::array<double, 12> P{};  ///< row-major 3x4 projection, px (P[3] = -fx' * baseline for a right camera)
  /// True when K says something: image_proc's rule (K[0] == 0 means uncalibrated).
  bool calibrated() const { return K[0] != 0.0; }
};

/// The calibration image_proc expects of an uncalibrated camera: the real size, K,
/// R, P and D all zero (no model).
Calibration uncalibrated(const std::string& camera_name, int width, int height);

/// "" if c can be published for a width x height camera, else what is wrong: another
/// size, an unknown model or the wrong number of coefficients for it, a number that
/// is not finite, fx or fy not positive, P without its focal lengths.
std::string checkCalibration(const Calibration& c, int width, int height);

/// Parses a calibration YAML text. "" on success, else what is wrong and where
/// (`where` names the source in the message: a path or a URL).
std::string parseCalibrationYaml(const std::string& text, const std::string& where, Calibration* out);

/// The YAML text of c in camera_calibration_parsers' layout, every number with 17
/// significant digits so that a load gives back exactly the same doubles.
std::string calibrationToYaml(const Calibration& c);

enum class LoadResult
{
  kLoaded,
  kNoFile,  ///< nothing at the path: the camera is not calibrated yet
  kError,   ///< a file that cannot be read or parsed: *error says why
};
LoadResult loadCalibrationFile(const std::string& path, Calibration* out, std::string* error);

/// Writes c to path, creating missing folders; through a temporary file and a rename
/// so a reader never sees half a file. "" on success, else why (naming the path).
std::string saveCalibrationFile(const std::string& path, const Calibration& c);

/// Resolves a camera_info URL as camera_info_manager does: "" becomes
/// file://${ROS_HOME}/camera_info/${NAME}.yaml; ${NAME} and ${ROS_HOME} are replaced;
/// file:///abs/path and package://pkg/rel/path (package_path resolves pkg to its
/// folder, "" if unknown) give a path. "" on success, else why.
std::string resolveCalibrationUrl(const std::string& url, const std::string& camera_name, const std::string& ros_home,
                                  const std::function<std::string(const std::string&)>& package_path,
                                  std::string* path);

}  // namespace camera
}  // namespace servosila_engineer
