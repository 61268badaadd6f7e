#include "servosila_engineer/gui/frame_image.h"

#include <utility>

#include "servosila_engineer/image/convert.h"

namespace servosila_engineer
{
namespace gui
{
std::string frameToRgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                       const std::string& encoding, bool big_endian, std::vector<std::uint8_t>* rgb)
{
  const bool mono8 = encoding == "mono8", mono16 = encoding == "mono16";
  if (!mono8 && !mono16)
    return image::toRgb(data, size, width, height, step, encoding, rgb);
  const std::size_t pixel = mono8 ? 1 : 2;
  // 64-bit, and no product wraps: the sizes are at most kMaxImageSide, and step * height
  // is compared as size / height.
  if (width < 1 || height < 1 || static_cast<std::uint32_t>(width) > image::kMaxImageSide ||
      static_cast<std::uint32_t>(height) > image::kMaxImageSide || step < pixel * static_cast<std::size_t>(width) ||
      step > size / static_cast<std::size_t>(height))
    return encoding + ": " + std::to_string(width) + "x" + std::to_string(height) + ", step " + std::to_string(step) +
           " does not fit " + std::to_string(size) + " bytes";
  rgb->resize(static_cast<std::size_t>(width) * height * 3);
  std::uint8_t* out = rgb->data();
  for (int y = 0; y < height; ++y)
  {
    const std::uint8_t* row = data + static_cast<std::size_t>(y) * step;
    for (int x = 0; x < width; ++x, out += 3)
    {
      // mono16: the high byte of each sample, in the message's byte order.
      const std::uint8_t v = mono8 ? row[x] : row[2 * x + (big_endian ? 0 : 1)];
      out[0] = out[1] = out[2] = v;
    }
  }
  return std::string();
}

std::string FrameConverter::check(const ImageFrame& f)
{
  std::string e = image::checkImage(f.width, f.height, f.step, f.size, f.encoding);
  return e.empty() ? e : refuse(std::move(e));
}

std::string FrameConverter::convert(const ImageFrame& f, std::vector<std::uint8_t>* rgb)
{
  std::string e = image::checkImage(f.width, f.height, f.step, f.size, f.encoding);
  // (checkImage keeps the sizes within kMaxImageSide: the int conversions below are exact.)
  if (e.empty())
    e = frameToRgb(f.data, f.size, static_cast<int>(f.width), static_cast<int>(f.height), f.step, f.encoding,
                   f.big_endian, rgb);
  if (!e.empty())
    return refuse(std::move(e));
  ++converted_;
  return e;
}

std::string FrameConverter::refuse(std::string why)
{
  ++refused_;
  std::lock_guard<std::mutex> l(mutex_);
  last_refusal_ = why;
  return why;
}

std::string FrameConverter::lastRefusal() const
{
  std::lock_guard<std::mutex> l(mutex_);
  return last_refusal_;
}

}  // namespace gui
}  // namespace servosila_engineer
