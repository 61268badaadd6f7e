#include "servosila_engineer/ros/camera_info_scaling.h"

#include <cmath>

namespace servosila_engineer
{
namespace
{
// A pixel coordinate under a centre-aligned resampling by s.
double centre(double c, double s)
{
  return (c + 0.5) * s - 0.5;
}

}  // namespace

sensor_msgs::CameraInfo scaledCameraInfo(const sensor_msgs::CameraInfo& calib, std::uint32_t width,
                                         std::uint32_t height)
{
  sensor_msgs::CameraInfo out = calib;
  if (calib.width == width && calib.height == height)
    return out;
  out.width = width;
  out.height = height;
  if (!isCalibrated(calib))
  {
    out.K = {};  // no calibration for this size
    out.P = {};
    return out;
  }
  const double sx = static_cast<double>(width) / calib.width;
  const double sy = static_cast<double>(height) / calib.height;
  out.K[0] = calib.K[0] * sx;         // fx
  out.K[1] = calib.K[1] * sx;         // skew
  out.K[2] = centre(calib.K[2], sx);  // cx
  out.K[4] = calib.K[4] * sy;         // fy
  out.K[5] = centre(calib.K[5], sy);  // cy
  out.P[0] = calib.P[0] * sx;         // fx'
  out.P[1] = calib.P[1] * sx;
  out.P[2] = centre(calib.P[2], sx);  // cx'
  out.P[3] = calib.P[3] * sx;         // Tx = -fx' B
  out.P[5] = calib.P[5] * sy;         // fy'
  out.P[6] = centre(calib.P[6], sy);  // cy'
  out.P[7] = calib.P[7] * sy;         // Ty
  out.roi.x_offset = static_cast<std::uint32_t>(std::lround(calib.roi.x_offset * sx));
  out.roi.y_offset = static_cast<std::uint32_t>(std::lround(calib.roi.y_offset * sy));
  out.roi.width = static_cast<std::uint32_t>(std::lround(calib.roi.width * sx));
  out.roi.height = static_cast<std::uint32_t>(std::lround(calib.roi.height * sy));
  return out;
}

}  // namespace servosila_engineer
