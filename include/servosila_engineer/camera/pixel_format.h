// V4L2 pixel formats <-> ROS image encodings. ROS-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace servosila_engineer
{
namespace camera
{
/// A V4L2 FourCC from its four-character name ("YUYV" -> V4L2_PIX_FMT_YUYV).
/// Returns 0 if the text is not four printable characters.
std::uint32_t fourccFromString(const std::string& text);
/// A pixel format by the name users write: a FourCC, or "BGGR" for V4L2's 'BA81'
/// (the one 8-bit Bayer FourCC not named after its pattern). 0 if invalid.
std::uint32_t pixelFormatFromName(const std::string& name);
/// "YUYV" from V4L2_PIX_FMT_YUYV; non-printable bytes as '?'.
std::string fourccToString(std::uint32_t fourcc);

struct PixelFormatInfo
{
  std::uint32_t fourcc = 0;
  const char* encoding = "";  ///< sensor_msgs/Image encoding
  int bits_per_pixel = 0;     ///< packed formats only
};

/// The formats the camera driver publishes without conversion (no colour conversion
/// on the robot):
///   YUYV -> yuv422_yuy2 (Y0 U Y1 V; the name newer sensor_msgs uses for this order),
///   UYVY -> yuv422 (U Y0 V Y1, sensor_msgs' YUV422),
///   GRBG / RGGB / BGGR / GBRG -> bayer_grbg8 / bayer_rggb8 / bayer_bggr8 / bayer_gbrg8,
///   GREY -> mono8, Y16 -> mono16, RGB3 -> rgb8, BGR3 -> bgr8.
/// Returns false for any other FourCC.
bool lookupPixelFormat(std::uint32_t fourcc, PixelFormatInfo* info);

/// Comma-separated names of the supported FourCCs, for error messages.
std::string supportedPixelFormats();

/// Bytes of one tightly packed row, and of a whole frame (0 if unsupported).
std::size_t packedBytesPerLine(std::uint32_t fourcc, std::uint32_t width);
std::size_t packedFrameSize(std::uint32_t fourcc, std::uint32_t width, std::uint32_t height);

}  // namespace camera
}  // namespace servosila_engineer
