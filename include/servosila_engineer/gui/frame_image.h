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
/// size that does not fit it).
std::string frameToRgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                       const std::string& encoding, std::vector<std::uint8_t>* rgb);

}  // namespace gui
}  // namespace servosila_engineer
