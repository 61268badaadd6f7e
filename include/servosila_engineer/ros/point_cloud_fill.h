// The organised xyz + rgb sensor_msgs/PointCloud2 that servosila_engineer/PointCloud2
// publishes from a disparity image and the left colour image, as stereo_image_proc's
// point_cloud2 lays it out: one point a pixel, NaN where the disparity is invalid. In a
// header so that the nodelet and bench/stereo_bench run the same loops.
#pragma once

#include <image_geometry/pinhole_camera_model.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_msgs/Header.h>
#include <stereo_msgs/DisparityImage.h>

#include <cstddef>
#include <cstdint>
#include <limits>

namespace servosila_engineer
{
namespace stereo
{
/// An organised cloud of width x height points with the fields x, y, z and rgb (0x00RRGGBB
/// in a float32), not dense: the header is the colour image's (the left optical frame,
/// the left capture stamp).
inline void initCloud(const std_msgs::Header& header, std::uint32_t width, std::uint32_t height,
                      sensor_msgs::PointCloud2* cloud)
{
  cloud->header = header;
  cloud->height = height;
  cloud->width = width;
  cloud->is_bigendian = false;
  cloud->is_dense = false;  // NaN points where the disparity is invalid
  sensor_msgs::PointCloud2Modifier modifier(*cloud);
  modifier.setPointCloud2FieldsByString(2, "xyz", "rgb");
}

/// x, y, z from the disparity (Z = f T / d, d pre-adjusted for the principal points, as
/// stereo_msgs/DisparityImage defines it) and the left camera's centre and focal lengths;
/// NaN where the disparity is outside the search range. The range (min_disparity ..
/// max_disparity) is the matcher's, before the adjustment: cx_offset = cx_left -
/// cx_right (px) is added back to each value before it is tested, or with the right
/// principal point 2 px or more to the right the matcher's invalid marker (min - 1)
/// would read as valid. The disparity image's size and data were checked against the
/// cloud's by the caller.
inline void fillPoints(const stereo_msgs::DisparityImage& d, const image_geometry::PinholeCameraModel& left,
                       double cx_offset, sensor_msgs::PointCloud2* cloud)
{
  const float offset = static_cast<float>(cx_offset);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const double fT = static_cast<double>(d.f) * static_cast<double>(d.T);
  const double cx = left.cx(), cy = left.cy(), fx = left.fx(), fy = left.fy();
  sensor_msgs::PointCloud2Iterator<float> x(*cloud, "x"), y(*cloud, "y"), z(*cloud, "z");
  for (std::uint32_t v = 0; v < d.image.height; ++v)
  {
    const auto* row = reinterpret_cast<const float*>(&d.image.data[static_cast<std::size_t>(v) * d.image.step]);
    for (std::uint32_t u = 0; u < d.image.width; ++u, ++x, ++y, ++z)
    {
      const float disparity = row[u];
      const float raw = disparity + offset;  // what the matcher found, against its range
      // (invalid disparities are below min_disparity; 0 or less has no finite depth)
      if (!(raw >= d.min_disparity && raw <= d.max_disparity && disparity > 0.0f))
      {
        *x = *y = *z = nan;
        continue;
      }
      const double depth = fT / disparity;
      *x = static_cast<float>((u - cx) * depth / fx);
      *y = static_cast<float>((v - cy) * depth / fy);
      *z = static_cast<float>(depth);
    }
  }
}

/// rgb from the colour image: `channels` bytes a pixel, red at byte r, green at g, blue
/// at b (mono8: 1, 0, 0, 0; rgb8: 3, 0, 1, 2; bgra8: 4, 2, 1, 0).
inline void fillColours(const sensor_msgs::Image& color, int channels, int r, int g, int b,
                        sensor_msgs::PointCloud2* cloud)
{
  sensor_msgs::PointCloud2Iterator<std::uint8_t> ir(*cloud, "r"), ig(*cloud, "g"), ib(*cloud, "b");
  for (std::uint32_t v = 0; v < color.height; ++v)
  {
    const std::uint8_t* row = &color.data[static_cast<std::size_t>(v) * color.step];
    for (std::uint32_t u = 0; u < color.width; ++u, ++ir, ++ig, ++ib)
    {
      const std::uint8_t* px = row + static_cast<std::size_t>(u) * static_cast<std::size_t>(channels);
      *ir = px[r];
      *ig = px[g];
      *ib = px[b];
    }
  }
}

}  // namespace stereo
}  // namespace servosila_engineer
