// A calibration used at another image size (stream_client's downscaled streams): the
// scaled intrinsics must project every point, distortion and all, where the
// resampled image has it. Checked against OpenCV's projection, no roscore.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <vector>

#include "servosila_engineer/ros/camera_info_scaling.h"

using servosila_engineer::isCalibrated;
using servosila_engineer::scaledCameraInfo;

namespace
{
// The zoom camera at 1280x720, calibrated: plumb_bob with some distortion, a stereo-like
// projection with Tx so that P's translation is checked too.
sensor_msgs::CameraInfo zoom()
{
  sensor_msgs::CameraInfo c;
  c.width = 1280;
  c.height = 720;
  c.distortion_model = "plumb_bob";
  c.D = {-0.21, 0.05, 0.001, -0.0005, 0.0};
  c.K = {910.0, 0.0, 641.3, 0.0, 905.0, 362.7, 0.0, 0.0, 1.0};
  c.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  c.P = {900.0, 0.0, 640.0, -900.0 * 0.218, 0.0, 900.0, 360.0, 0.0, 0.0, 0.0, 1.0, 0.0};
  c.roi.x_offset = 16;
  c.roi.y_offset = 8;
  c.roi.width = 1248;
  c.roi.height = 704;
  return c;
}

std::vector<cv::Point2d> project(const sensor_msgs::CameraInfo& c, const std::vector<cv::Point3d>& pts)
{
  const cv::Matx33d k(c.K.data());
  std::vector<cv::Point2d> out;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, c.D, out);
  return out;
}

}  // namespace

TEST(CameraInfoScaling, ScaledIntrinsicsProjectWhereTheResampledImageHasThePoint)
{
  const sensor_msgs::CameraInfo full = zoom();
  const sensor_msgs::CameraInfo small = scaledCameraInfo(full, 960, 540);  // front_zoom's stream
  EXPECT_EQ(small.width, 960u);
  EXPECT_EQ(small.height, 540u);
  EXPECT_EQ(small.D, full.D) << "distortion is in normalised coordinates: kept";
  EXPECT_EQ(small.R, full.R);
  EXPECT_EQ(small.distortion_model, full.distortion_model);
  EXPECT_DOUBLE_EQ(small.K[0], 910.0 * 0.75);
  EXPECT_DOUBLE_EQ(small.K[2], (641.3 + 0.5) * 0.75 - 0.5);
  EXPECT_DOUBLE_EQ(small.P[3], -900.0 * 0.218 * 0.75) << "Tx = -fx' B";
  EXPECT_EQ(small.roi.width, 936u);
  std::vector<cv::Point3d> pts;
  for (double x = -1.0; x <= 1.0; x += 0.25)
    for (double y = -0.6; y <= 0.6; y += 0.2)
      pts.emplace_back(x, y, 2.0);
  const auto a = project(full, pts);
  const auto b = project(small, pts);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
  {
    // A centre-aligned resampler puts full-size pixel u at (u + 0.5) s - 0.5.
    EXPECT_NEAR(b[i].x, (a[i].x + 0.5) * 0.75 - 0.5, 1e-9) << i;
    EXPECT_NEAR(b[i].y, (a[i].y + 0.5) * 0.75 - 0.5, 1e-9) << i;
  }
}

TEST(CameraInfoScaling, SameSizeIsUnchangedAndUncalibratedStaysUncalibrated)
{
  const sensor_msgs::CameraInfo full = zoom();
  EXPECT_EQ(scaledCameraInfo(full, 1280, 720), full);
  sensor_msgs::CameraInfo none;  // camera_info_manager's, without a calibration
  const sensor_msgs::CameraInfo s = scaledCameraInfo(none, 960, 540);
  EXPECT_EQ(s.width, 960u);
  EXPECT_EQ(s.height, 540u);
  EXPECT_FALSE(isCalibrated(s));
  EXPECT_EQ(s.K[0], 0.0) << "K = 0: image_proc treats it as uncalibrated";
  // A calibration at another aspect ratio scales each axis on its own.
  const sensor_msgs::CameraInfo anamorphic = scaledCameraInfo(full, 640, 480);
  EXPECT_DOUBLE_EQ(anamorphic.K[0], 910.0 * 0.5);
  EXPECT_DOUBLE_EQ(anamorphic.K[4], 905.0 * 480.0 / 720.0);
}
