// A calibration made at one image size, used at another: the streamed cameras go out
// downscaled (front_zoom: 1280x720 on the robot, 960x540 across the link), and the
// operator's stream_client must publish the intrinsics of what it publishes.
#pragma once

#include <cstdint>
#include <string>

#include <sensor_msgs/CameraInfo.h>

namespace servosila_engineer
{
/// The calibration `calib` (made at calib.width x calib.height) for images of
/// width x height, as a resampler that aligns pixel centres (GStreamer's videoscale,
/// OpenCV's resize) makes them: with s = new size / old size on each axis,
/// fx' = s fx, cx' = (cx + 0.5) s - 0.5, and the same for fy, cy, for P's fx, cx, Tx,
/// fy, cy, Ty, and for the ROI. D and R are kept (they do not depend on the scale);
/// binning is kept. An uncalibrated info (size 0 or K all zero) gets the new size and
/// stays uncalibrated (K = 0). The same size: unchanged.
sensor_msgs::CameraInfo scaledCameraInfo(const sensor_msgs::CameraInfo& calib, std::uint32_t width,
                                         std::uint32_t height);

/// Whether info carries a calibration (K[0] != 0, as image_geometry reads it).
inline bool isCalibrated(const sensor_msgs::CameraInfo& info)
{
  return info.K[0] != 0.0 && info.width > 0 && info.height > 0;
}

}  // namespace servosila_engineer
