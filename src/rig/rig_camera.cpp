#include "servosila_engineer/rig/rig_camera.h"

#include <opencv2/calib3d.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace servosila_engineer
{
namespace rig
{
namespace
{
std::size_t coefficientCount(DistortionModel m)
{
  return m == DistortionModel::kPlumbBob ? 5 : 4;
}

std::string number(double v)
{
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

void matrixYaml(std::ostringstream& os, const char* key, int rows, int cols, const double* data)
{
  os << key << ":\n  rows: " << rows << "\n  cols: " << cols << "\n  data: [";
  for (int i = 0; i < rows * cols; ++i)
    os << (i ? ", " : "") << number(data[i]);
  os << "]\n";
}
}  // namespace

const char* distortionName(DistortionModel m)
{
  return m == DistortionModel::kPlumbBob ? "plumb_bob" : "equidistant";
}

std::string CameraModel::validate() const
{
  if (width < 1 || height < 1 || width > 8192 || height > 8192)
    return "camera size " + std::to_string(width) + "x" + std::to_string(height) + " is out of range 1..8192";
  if (!(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0))
    return "camera focal lengths must be finite and positive (fx " + number(fx) + ", fy " + number(fy) + ")";
  if (!(std::isfinite(cx) && std::isfinite(cy)))
    return "camera principal point must be finite";
  if (d.size() != coefficientCount(model))
    return std::string(distortionName(model)) + " takes " + std::to_string(coefficientCount(model)) +
           " distortion coefficients, not " + std::to_string(d.size());
  for (double v : d)
    if (!std::isfinite(v))
      return "distortion coefficients must be finite";
  return std::string();
}

bool CameraModel::operator==(const CameraModel& o) const
{
  return width == o.width && height == o.height && fx == o.fx && fy == o.fy && cx == o.cx && cy == o.cy &&
         model == o.model && d == o.d;
}

Pose Pose::inverse() const
{
  Pose p;
  p.R = R.t();
  p.t = -(p.R * t);
  return p;
}

Pose Pose::operator*(const Pose& o) const
{
  Pose p;
  p.R = R * o.R;
  p.t = R * o.t + t;
  return p;
}

Pose Pose::fromRvec(const cv::Vec3d& rvec, const cv::Vec3d& t)
{
  Pose p;
  cv::Rodrigues(rvec, p.R);
  p.t = t;
  return p;
}

Pose Pose::fromRpy(double roll, double pitch, double yaw, const cv::Vec3d& t)
{
  const double cr = std::cos(roll), sr = std::sin(roll), cp = std::cos(pitch), sp = std::sin(pitch);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const cv::Matx33d rx(1, 0, 0, 0, cr, -sr, 0, sr, cr), ry(cp, 0, sp, 0, 1, 0, -sp, 0, cp),
      rz(cy, -sy, 0, sy, cy, 0, 0, 0, 1);
  Pose p;
  p.R = rz * ry * rx;
  p.t = t;
  return p;
}

cv::Vec3d Pose::rvec() const
{
  cv::Vec3d r;
  cv::Rodrigues(R, r);
  return r;
}

std::string projectPoints(const CameraModel& camera, const std::vector<cv::Point3d>& points,
                          std::vector<cv::Point2d>* pixels)
{
  std::string e = camera.validate();
  if (!e.empty())
    return e;
  pixels->clear();
  if (points.empty())
    return std::string();
  for (const auto& p : points)
    if (!(p.z > 0))
      return "a point to project is not in front of the camera (z <= 0)";
  const cv::Vec3d zero(0, 0, 0);
  if (camera.model == DistortionModel::kPlumbBob)
    cv::projectPoints(points, zero, zero, camera.K(), camera.d, *pixels);
  else
    cv::fisheye::projectPoints(points, *pixels, zero, zero, camera.K(), camera.d);
  return std::string();
}

std::string undistortToNormalized(const CameraModel& camera, const std::vector<cv::Point2f>& pixels,
                                  std::vector<cv::Point2f>* normalized, double max_residual_px)
{
  std::string e = camera.validate();
  if (!e.empty())
    return e;
  normalized->clear();
  if (pixels.empty())
    return std::string();
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT, 40, 0);
  if (camera.model == DistortionModel::kPlumbBob)
    cv::undistortPoints(pixels, *normalized, camera.K(), camera.d, cv::noArray(), cv::noArray(), criteria);
  else
    cv::fisheye::undistortPoints(pixels, *normalized, camera.K(), camera.d, cv::noArray(), cv::noArray(), criteria);
  // Check the inverse: the undistorted points distort back onto the pixels.
  std::vector<cv::Point3d> rays(normalized->size());
  for (std::size_t i = 0; i < rays.size(); ++i)
  {
    const cv::Point2f& q = (*normalized)[i];
    if (!(std::isfinite(q.x) && std::isfinite(q.y)))
      return "the lens model has no inverse at pixel (" + number(pixels[i].x) + ", " + number(pixels[i].y) + ")";
    rays[i] = cv::Point3d(q.x, q.y, 1.0);
  }
  std::vector<cv::Point2d> back;
  e = projectPoints(camera, rays, &back);
  if (!e.empty())
    return e;
  for (std::size_t i = 0; i < back.size(); ++i)
  {
    const double r = std::hypot(back[i].x - pixels[i].x, back[i].y - pixels[i].y);
    if (!(r <= max_residual_px))
      return "the lens model's inverse did not converge at pixel (" + number(pixels[i].x) + ", " + number(pixels[i].y) +
             "): " + number(r) + " px off (is the distortion monotonic over the image?)";
  }
  return std::string();
}

CameraInfo monoCameraInfo(const CameraModel& camera, const std::string& name)
{
  CameraInfo info;
  info.camera_name = name;
  info.width = camera.width;
  info.height = camera.height;
  info.distortion_model = distortionName(camera.model);
  info.d = camera.d;
  info.K = camera.K();
  info.R = cv::Matx33d::eye();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      info.P(r, c) = info.K(r, c);
  return info;
}

std::string cameraInfoYaml(const CameraInfo& info)
{
  std::ostringstream os;
  os << "image_width: " << info.width << "\nimage_height: " << info.height << "\ncamera_name: " << info.camera_name
     << "\n";
  matrixYaml(os, "camera_matrix", 3, 3, info.K.val);
  os << "distortion_model: " << info.distortion_model << "\n";
  matrixYaml(os, "distortion_coefficients", 1, static_cast<int>(info.d.size()), info.d.data());
  matrixYaml(os, "rectification_matrix", 3, 3, info.R.val);
  matrixYaml(os, "projection_matrix", 3, 4, info.P.val);
  return os.str();
}

std::string writeCameraInfoYaml(const CameraInfo& info, const std::string& path)
{
  std::ofstream f(path);
  f << cameraInfoYaml(info);
  f.close();
  return f ? std::string() : "cannot write " + path;
}

cv::Mat toBayerGrbg(const cv::Mat& rgb)
{
  if (rgb.empty() || rgb.type() != CV_8UC3)
    return cv::Mat();
  cv::Mat out(rgb.size(), CV_8UC1);
  for (int r = 0; r < rgb.rows; ++r)
  {
    const cv::Vec3b* in = rgb.ptr<cv::Vec3b>(r);
    std::uint8_t* o = out.ptr<std::uint8_t>(r);
    // Even rows G R G R ..., odd rows B G B G ...: channel 1 (G) where r + c is even.
    const int odd_channel = (r % 2 == 0) ? 0 : 2;  // R on even rows' odd columns; B on odd rows' even columns
    for (int c = 0; c < rgb.cols; ++c)
      o[c] = ((r + c) % 2 == 0) ? in[c][1] : in[c][odd_channel];
  }
  return out;
}

}  // namespace rig
}  // namespace servosila_engineer
