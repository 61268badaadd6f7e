// Camera frames for display: any of the cameras' encodings (yuv422, yuv422_yuy2,
// bayer_*8, rgb8, bgr8, rgba8, bgra8) and mono8 / mono16 to packed RGB. ROS- and
// Qt-free (the conversions are the grasp core's, OpenCV underneath).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace gui
{
/// "" on success, else why the frame cannot be shown (an unknown encoding, or a
/// size that does not fit it). big_endian: sensor_msgs/Image's is_bigendian, the
/// byte order of mono16's samples (our camera driver's Y16 is little-endian); the
/// high byte of each sample is shown.
std::string frameToRgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                       const std::string& encoding, bool big_endian, std::vector<std::uint8_t>* rgb);

}  // namespace gui
}  // namespace servosila_engineer
