// The point cloud's loops (ros/point_cloud_fill.h, issue 30): which disparities are
// invalid is told against the matcher's own search range, before stereo_image_proc
// adjusted the values by the principal points' offset (d' = d - (cx_l - cx_r)).
#include "servosila_engineer/ros/point_cloud_fill.h"

#include <cmath>

#include <boost/make_shared.hpp>

#include <gtest/gtest.h>

namespace
{
sensor_msgs::CameraInfoPtr info(double cx)
{
  auto i = boost::make_shared<sensor_msgs::CameraInfo>();
  i->width = 4;
  i->height = 1;
  i->K = {500, 0, cx, 0, 500, 0.5, 0, 0, 1};
  i->P = {500, 0, cx, 0, 0, 500, 0.5, 0, 0, 0, 1, 0};
  i->R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  i->distortion_model = "plumb_bob";
  i->D = {0, 0, 0, 0, 0};
  return i;
}

/// A 4 x 1 disparity image as stereo_image_proc publishes it: the matcher's values
/// (raw) less the offset, its search range 10 .. 73.
stereo_msgs::DisparityImage disparity(const float raw[4], double cx_offset)
{
  stereo_msgs::DisparityImage d;
  d.f = 500.0f;
  d.T = 0.1f;
  d.min_disparity = 10.0f;
  d.max_disparity = 73.0f;
  d.image.width = 4;
  d.image.height = 1;
  d.image.step = 16;
  d.image.encoding = "32FC1";
  d.image.data.resize(16);
  float* v = reinterpret_cast<float*>(d.image.data.data());
  for (int i = 0; i < 4; ++i)
    v[i] = raw[i] - static_cast<float>(cx_offset);
  return d;
}

std::vector<float> zs(const stereo_msgs::DisparityImage& d, double cx_left, double cx_offset)
{
  image_geometry::PinholeCameraModel left;
  left.fromCameraInfo(info(cx_left));
  sensor_msgs::PointCloud2 cloud;
  servosila_engineer::stereo::initCloud(d.header, 4, 1, &cloud);
  servosila_engineer::stereo::fillPoints(d, left, cx_offset, &cloud);
  std::vector<float> out;
  for (sensor_msgs::PointCloud2ConstIterator<float> z(cloud, "z"); z != z.end(); ++z)
    out.push_back(*z);
  return out;
}
}  // namespace

TEST(PointCloudFill, TheMatchersInvalidMarkerStaysInvalidWhateverThePrincipalPointsOffset)
{
  // The matcher's invalid marker is min - 1 = 9; 20 and 73 are valid, 74 is not.
  const float raw[4] = {9.0f, 20.0f, 73.0f, 74.0f};
  for (double offset : {0.0, -1.0, -2.0, -5.0, 3.0})  // cx_left - cx_right
  {
    SCOPED_TRACE(offset);
    const std::vector<float> z = zs(disparity(raw, offset), 100.0, offset);
    ASSERT_EQ(z.size(), 4u);
    EXPECT_TRUE(std::isnan(z[0])) << "the invalid marker became a point at z = " << z[0];
    // Depth from the adjusted value, as stereo_msgs/DisparityImage defines it.
    EXPECT_NEAR(z[1], 500.0 * 0.1 / (20.0 - offset), 1e-4);
    EXPECT_NEAR(z[2], 500.0 * 0.1 / (73.0 - offset), 1e-4);
    EXPECT_TRUE(std::isnan(z[3]));
  }
}
