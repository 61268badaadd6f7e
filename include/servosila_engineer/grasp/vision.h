// The thesis's segmentation and shape descriptors (../shared/spec/grasp-thesis.md),
// ROS-free: RGB -> HSL hue, a hue-band mask, 8-connected components, and the seven
// descriptors of the largest region with MATLAB regionprops' definitions.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace grasp
{
/// The thesis's rgb2hsl hue in [0, 1) (0 for greys), from 8-bit RGB.
double hue(std::uint8_t r, std::uint8_t g, std::uint8_t b);

struct SegmentParams
{
  double hue_min = 0.13;       ///< exclusive
  double hue_max = 0.18;       ///< exclusive
  std::size_t min_area = 500;  ///< regions must be larger than this (px)
};

/// 1 where hue_min < hue < hue_max. rgb is packed RGB, top row first, `stride` bytes a row.
std::vector<std::uint8_t> hueMask(const std::uint8_t* rgb, int width, int height, std::size_t stride,
                                  const SegmentParams& params = SegmentParams());

/// 8-connected components of a 0/1 mask (as MATLAB's bwlabel): labels 1..n in
/// raster order of their first pixel, 0 for the background; areas[k] for label k
/// (areas[0] unused). Returns n.
int labelComponents(const std::vector<std::uint8_t>& mask, int width, int height, std::vector<int>* labels,
                    std::vector<std::size_t>* areas);

/// regionprops' Centroid, Orientation, MajorAxisLength, MinorAxisLength and
/// Eccentricity of one region, plus the thesis's shift of the orientation to
/// [0, 180) and the major/minor ratio.
struct Descriptors
{
  double centroid_x = 0.0;   ///< 1-based column
  double centroid_y = 0.0;   ///< 1-based row, from the top
  double orientation = 0.0;  ///< degrees in [0, 180): regionprops' value, +180 when negative
  double major_axis = 0.0;
  double minor_axis = 0.0;
  double axis_ratio = 0.0;  ///< major / minor
  double eccentricity = 0.0;
  std::size_t area = 0;
  /// The network's 7 inputs in the thesis's column order.
  std::array<double, 7> features() const
  {
    return {centroid_x, centroid_y, orientation, major_axis, minor_axis, axis_ratio, eccentricity};
  }
};

/// Descriptors of the pixels of `labels` equal to `label`; false if it has none.
bool regionDescriptors(const std::vector<int>& labels, int width, int height, int label, Descriptors* d);

/// The whole step: mask, components, and the descriptors of the largest region over
/// min_area. False (and *why says so) if there is none. mask, if given, receives the
/// hue mask.
bool describeLargestRegion(const std::uint8_t* rgb, int width, int height, std::size_t stride,
                           const SegmentParams& params, Descriptors* d, std::string* why = nullptr,
                           std::vector<std::uint8_t>* mask = nullptr);

/// describeLargestRegion for a stream of frames: the buffers are kept from frame to
/// frame, and labelling and moments are confined to the mask's bounding box. The
/// results are the same, bit for bit.
class RegionFinder
{
public:
  explicit RegionFinder(const SegmentParams& params = SegmentParams()) : params_(params) {}
  const SegmentParams& params() const { return params_; }
  /// pixels: 8-bit R, G, B, then for `channels` 4 one byte ignored (rgb8 or rgba8),
  /// top row first, `stride` bytes a row.
  bool describe(const std::uint8_t* pixels, int width, int height, std::size_t stride, Descriptors* d,
                std::string* why = nullptr, int channels = 3);
  /// The last frame's hue mask (width x height, 0/1).
  const std::vector<std::uint8_t>& mask() const { return mask_; }

private:
  SegmentParams params_;
  std::vector<std::uint8_t> mask_, window_;
  std::vector<int> labels_;
  std::vector<std::size_t> areas_;
};

}  // namespace grasp
}  // namespace servosila_engineer
