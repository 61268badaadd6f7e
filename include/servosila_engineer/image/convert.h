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

/// The largest width and height any of the package's image consumers takes, px: more
/// than any camera gives, little enough for OpenCV's int sizes (the RTSP streamer's
/// limit too: stream/rtsp_streamer.h).
constexpr std::uint32_t kMaxImageSide = 16384;

/// Bytes per pixel of the sensor_msgs encodings the package's image consumers know:
/// mono8, mono16, rgb8, bgr8, rgba8, bgra8, yuv422, yuv422_yuy2 and bayer_*8; 0 for
/// any other (an unknown encoding).
std::size_t bytesPerPixel(const std::string& encoding);

/// Whether a sensor_msgs/Image's header (its width, height, step and encoding, and the
/// size of its data) describes a frame that its data holds: a known encoding
/// (bytesPerPixel), width and height within 2..kMaxImageSide (yuv422 and yuv422_yuy2:
/// an even width; bayer_*8: even sizes), step at least width * bytes per pixel and the
/// data at least step * height bytes. The arithmetic is 64-bit: no value of the
/// message's uint32 fields wraps (width 2^31 of a 2-byte encoding is 2^32 bytes a row,
/// not 0). "" if so, else what is wrong, with the figures. Every consumer of
/// sensor_msgs/Image in the package refuses what this refuses.
std::string checkImage(std::uint32_t width, std::uint32_t height, std::uint32_t step, std::size_t size,
                       const std::string& encoding);

/// Converts one frame (width x height, `step` bytes a row) to packed RGB, top row
/// first, in *rgb (width * height * 3 bytes). rgb8 is copied. "" on success, else what
/// is wrong: an unsupported encoding (mono8 has no hue), or a size, step or data size
/// that does not fit the encoding (negative or too large sizes included; the checks
/// are 64-bit, as checkImage's).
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
