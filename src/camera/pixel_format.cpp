#include "servosila_engineer/camera/pixel_format.h"

#include <linux/videodev2.h>

namespace servosila_engineer
{
namespace camera
{
namespace
{
const PixelFormatInfo kFormats[] = {
    {V4L2_PIX_FMT_YUYV, "yuv422_yuy2", 16},  {V4L2_PIX_FMT_UYVY, "yuv422", 16},
    {V4L2_PIX_FMT_SGRBG8, "bayer_grbg8", 8}, {V4L2_PIX_FMT_SRGGB8, "bayer_rggb8", 8},
    {V4L2_PIX_FMT_SBGGR8, "bayer_bggr8", 8}, {V4L2_PIX_FMT_SGBRG8, "bayer_gbrg8", 8},
    {V4L2_PIX_FMT_GREY, "mono8", 8},         {V4L2_PIX_FMT_Y16, "mono16", 16},
    {V4L2_PIX_FMT_RGB24, "rgb8", 24},        {V4L2_PIX_FMT_BGR24, "bgr8", 24},
};

}  // namespace

std::uint32_t fourccFromString(const std::string& text)
{
  if (text.size() != 4)
  {
    return 0;
  }
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i)
  {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c > 0x7E)
    {
      return 0;
    }
    v |= static_cast<std::uint32_t>(c) << (8 * i);
  }
  return v;
}

std::uint32_t pixelFormatFromName(const std::string& name)
{
  if (name == "BGGR")
  {
    return V4L2_PIX_FMT_SBGGR8;
  }
  // FourCCs shorter than 4 characters are padded with spaces ("Y16" is 'Y16 '), so
  // YAML needs no quotes around them.
  return name.size() >= 1 && name.size() < 4 ? fourccFromString(name + std::string(4 - name.size(), ' '))
                                             : fourccFromString(name);
}

std::string fourccToString(std::uint32_t fourcc)
{
  std::string s(4, '?');
  for (std::size_t i = 0; i < 4; ++i)
  {
    const unsigned char c = static_cast<unsigned char>((fourcc >> (8 * i)) & 0xFF);
    s[i] = (c >= 0x20 && c <= 0x7E) ? static_cast<char>(c) : '?';
  }
  return s;
}

bool lookupPixelFormat(std::uint32_t fourcc, PixelFormatInfo* info)
{
  for (const PixelFormatInfo& f : kFormats)
  {
    if (f.fourcc == fourcc)
    {
      *info = f;
      return true;
    }
  }
  return false;
}

std::string supportedPixelFormats()
{
  std::string s;
  for (const PixelFormatInfo& f : kFormats)
  {
    s += (s.empty() ? "" : ", ") + fourccToString(f.fourcc);
  }
  return s;
}

std::size_t packedBytesPerLine(std::uint32_t fourcc, std::uint32_t width)
{
  PixelFormatInfo info;
  return lookupPixelFormat(fourcc, &info) ? static_cast<std::size_t>(width) * info.bits_per_pixel / 8 : 0;
}

std::size_t packedFrameSize(std::uint32_t fourcc, std::uint32_t width, std::uint32_t height)
{
  return packedBytesPerLine(fourcc, width) * height;
}

}  // namespace camera
}  // namespace servosila_engineer
