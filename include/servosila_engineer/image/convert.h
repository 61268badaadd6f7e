// Camera frames into packed RGB (for the grasp segmentation and the GUI's views): the encodings the project's cameras
// publish (yuv422 = UYVY, yuv422_yuy2 = YUYV, bayer_* 8-bit) and the plain ones (rgb8,
// bgr8, rgba8, bgra8), converted with OpenCV. ROS-free: encodings are sensor_msgs'
// names as strings.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace image
{
/// The encodings toRgb takes, for messages ("rgb8, bgr8, ...").
std::string supportedEncodings();

/// True if toRgb takes `encoding`.
bool isSupportedEncoding(const std::string& encoding);

/// Converts one frame (width x height, `step` bytes a row) to packed RGB, top row
/// first, in *rgb (width * height * 3 bytes). rgb8 is copied. "" on success, else what
/// is wrong: an unsupported encoding (mono8 has no hue), or a step or size that does
/// not fit the encoding.
std::string toRgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                  const std::string& encoding, std::vector<std::uint8_t>* rgb);

/// The same frame as mono8 (width * height bytes in *mono): luma for YUV, the
/// demosaiced grey for Bayer (as image_proc's debayer gives image_mono), a copy of
/// mono8. "" on success, else what is wrong (as toRgb).
std::string toMono(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                   const std::string& encoding, std::vector<std::uint8_t>* mono);
/// The other way, for feeding rendered frames to a camera: packed RGB (`channels` 3)
/// or RGBA (4), top row first, to YUYV (yuv422_yuy2) in *yuyv (width * height * 2
/// bytes), BT.601 limited range with each pixel pair's chroma averaged, as V4L2
/// cameras send it. "" on success; width must be even.
std::string rgbToYuyv(const std::uint8_t* pixels, int width, int height, std::size_t stride, int channels,
                      std::vector<std::uint8_t>* yuyv);

/// YUYV (yuv422_yuy2) to UYVY (yuv422): each byte pair swapped, `bytes` of them
/// (even); src may be dst (in place).
void yuyvToUyvy(const std::uint8_t* src, std::uint8_t* dst, std::size_t bytes);

}  // namespace image
}  // namespace servosila_engineer
