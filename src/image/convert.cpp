#include "servosila_engineer/image/convert.h"

#include <cstdint>

#include <opencv2/imgproc.hpp>

namespace servosila_engineer
{
namespace image
{
namespace
{
struct Conversion
{
  const char* encoding;
  int type;  ///< the OpenCV element type of the input
  int code;  ///< cv::cvtColor's code, -1 for a copy
  int min_width;
  int mono_code;  ///< cv::cvtColor's code to mono8
};

// OpenCV names a Bayer pattern by the second row's second and third pixels, so
// sensor_msgs' GRBG (first row G R) is OpenCV's GB (as cv_bridge maps them).
const Conversion kConversions[] = {
    {"rgb8", CV_8UC3, -1, 1, cv::COLOR_RGB2GRAY},
    {"bgr8", CV_8UC3, cv::COLOR_BGR2RGB, 1, cv::COLOR_BGR2GRAY},
    {"rgba8", CV_8UC4, cv::COLOR_RGBA2RGB, 1, cv::COLOR_RGBA2GRAY},
    {"bgra8", CV_8UC4, cv::COLOR_BGRA2RGB, 1, cv::COLOR_BGRA2GRAY},
    {"yuv422", CV_8UC2, cv::COLOR_YUV2RGB_UYVY, 2, cv::COLOR_YUV2GRAY_UYVY},
    {"yuv422_yuy2", CV_8UC2, cv::COLOR_YUV2RGB_YUYV, 2, cv::COLOR_YUV2GRAY_YUYV},
    {"bayer_grbg8", CV_8UC1, cv::COLOR_BayerGB2RGB, 2, cv::COLOR_BayerGB2GRAY},
    {"bayer_rggb8", CV_8UC1, cv::COLOR_BayerBG2RGB, 2, cv::COLOR_BayerBG2GRAY},
    {"bayer_bggr8", CV_8UC1, cv::COLOR_BayerRG2RGB, 2, cv::COLOR_BayerRG2GRAY},
    {"bayer_gbrg8", CV_8UC1, cv::COLOR_BayerGR2RGB, 2, cv::COLOR_BayerGR2GRAY},
};

const Conversion* find(const std::string& encoding)
{
  for (const auto& c : kConversions)
    if (encoding == c.encoding)
      return &c;
  return nullptr;
}

}  // namespace

std::string supportedEncodings()
{
  std::string s;
  for (const auto& c : kConversions)
    s += (s.empty() ? "" : ", ") + std::string(c.encoding);
  return s;
}

bool isSupportedEncoding(const std::string& encoding)
{
  return find(encoding) != nullptr;
}

namespace
{
// rows * step bytes, or false if that does not fit a size_t.
bool rowsBytes(std::size_t step, std::size_t rows, std::size_t* bytes)
{
  if (rows != 0 && step > SIZE_MAX / rows)
    return false;
  *bytes = step * rows;
  return true;
}

// "" if a width x height frame of `step` bytes a row and `size` bytes fits c.
std::string checkFrame(const Conversion* c, const std::string& encoding, std::size_t size, int width, int height,
                       std::size_t step)
{
  if (!c)
    return "encoding '" + encoding +
           "' is not supported (the object is found by its hue; supported: " + supportedEncodings() + ")";
  const std::size_t pixel = static_cast<std::size_t>(CV_ELEM_SIZE(c->type));
  if (width < c->min_width || height < c->min_width || (c->min_width == 2 && (width % 2 || height % 2)))
    return encoding + ": a " + std::to_string(width) + "x" + std::to_string(height) + " image is not possible" +
           (c->min_width == 2 ? " (even sizes of at least 2x2 needed)" : "");
  if (static_cast<std::uint32_t>(width) > kMaxImageSide || static_cast<std::uint32_t>(height) > kMaxImageSide)
    return encoding + ": a " + std::to_string(width) + "x" + std::to_string(height) + " image is larger than " +
           std::to_string(kMaxImageSide) + " px a side";
  // (width <= kMaxImageSide: pixel * width cannot wrap.)
  if (step < pixel * static_cast<std::size_t>(width))
    return encoding + ": step " + std::to_string(step) + " is less than " + std::to_string(width) + " pixels of " +
           std::to_string(pixel) + " bytes";
  std::size_t need = 0;
  if (!rowsBytes(step, static_cast<std::size_t>(height), &need) || size < need)
    return encoding + ": " + std::to_string(size) + " bytes of data, " + std::to_string(height) + " rows of " +
           std::to_string(step) + " need " +
           (need >= step ? std::to_string(need) : std::string("more than a size_t holds"));
  return std::string();
}

struct Layout
{
  const char* encoding;
  std::size_t bytes_per_pixel;
  bool even_width, even_height;
};

const Layout kLayouts[] = {
    {"mono8", 1, false, false},     {"mono16", 2, false, false},     {"rgb8", 3, false, false},
    {"bgr8", 3, false, false},      {"rgba8", 4, false, false},      {"bgra8", 4, false, false},
    {"yuv422", 2, true, false},     {"yuv422_yuy2", 2, true, false}, {"bayer_grbg8", 1, true, true},
    {"bayer_rggb8", 1, true, true}, {"bayer_bggr8", 1, true, true},  {"bayer_gbrg8", 1, true, true},
};

const Layout* findLayout(const std::string& encoding)
{
  for (const auto& l : kLayouts)
    if (encoding == l.encoding)
      return &l;
  return nullptr;
}
}  // namespace

std::size_t bytesPerPixel(const std::string& encoding)
{
  const Layout* l = findLayout(encoding);
  return l ? l->bytes_per_pixel : 0;
}

std::string checkImage(std::uint32_t width, std::uint32_t height, std::uint32_t step, std::size_t size,
                       const std::string& encoding)
{
  const Layout* l = findLayout(encoding);
  const std::string what = "'" + encoding + "' " + std::to_string(width) + "x" + std::to_string(height) + ", step " +
                           std::to_string(step) + ", " + std::to_string(size) + " bytes of data: ";
  if (!l)
  {
    std::string known;
    for (const auto& k : kLayouts)
      known += (known.empty() ? "" : ", ") + std::string(k.encoding);
    return what + "unknown encoding (known: " + known + ")";
  }
  if (width < 2 || height < 2 || width > kMaxImageSide || height > kMaxImageSide)
    return what + "width and height must be within 2.." + std::to_string(kMaxImageSide) + " px";
  if ((l->even_width && width % 2) || (l->even_height && height % 2))
    return what + (l->even_height ? "even sizes needed" : "an even width needed");
  // 64-bit: width <= kMaxImageSide, step and height < 2^32, so neither product wraps.
  const std::uint64_t row = static_cast<std::uint64_t>(width) * l->bytes_per_pixel;
  if (step < row)
    return what + "step is less than " + std::to_string(width) + " pixels of " + std::to_string(l->bytes_per_pixel) +
           " bytes (" + std::to_string(row) + ")";
  const std::uint64_t need = static_cast<std::uint64_t>(step) * height;
  if (static_cast<std::uint64_t>(size) < need)
    return what + std::to_string(height) + " rows of " + std::to_string(step) + " bytes need " + std::to_string(need);
  return std::string();
}

std::string toRgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                  const std::string& encoding, std::vector<std::uint8_t>* rgb)
{
  const Conversion* c = find(encoding);
  std::string e = checkFrame(c, encoding, size, width, height, step);
  if (!e.empty())
    return e;
  const cv::Mat in(height, width, c->type, const_cast<std::uint8_t*>(data), step);
  rgb->resize(static_cast<std::size_t>(width) * height * 3);
  cv::Mat out(height, width, CV_8UC3, rgb->data());
  if (c->code < 0)
    in.copyTo(out);
  else
    cv::cvtColor(in, out, c->code);
  return std::string();
}

std::string toMono(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                   const std::string& encoding, std::vector<std::uint8_t>* mono)
{
  static const Conversion kMono{"mono8", CV_8UC1, -1, 1, -1};
  const Conversion* c = encoding == "mono8" ? &kMono : find(encoding);
  std::string e = checkFrame(c, encoding, size, width, height, step);
  if (!e.empty())
    return e;
  const cv::Mat in(height, width, c->type, const_cast<std::uint8_t*>(data), step);
  mono->resize(static_cast<std::size_t>(width) * height);
  cv::Mat out(height, width, CV_8UC1, mono->data());
  if (c->mono_code < 0)
    in.copyTo(out);
  else
    cv::cvtColor(in, out, c->mono_code);
  return std::string();
}

std::string rgbToYuyv(const std::uint8_t* pixels, int width, int height, std::size_t stride, int channels,
                      std::vector<std::uint8_t>* yuyv)
{
  if (width < 2 || height < 1 || width % 2 || (channels != 3 && channels != 4) ||
      stride < static_cast<std::size_t>(width) * channels)
    return "rgbToYuyv: " + std::to_string(width) + "x" + std::to_string(height) + ", " + std::to_string(channels) +
           " bytes a pixel, stride " + std::to_string(stride) + " is not possible (an even width is needed)";
  yuyv->resize(static_cast<std::size_t>(width) * height * 2);
  std::uint8_t* out = yuyv->data();
  // Fixed point (x 256) BT.601 limited range: Y 16..235, U and V 16..240.
  const auto luma = [](const std::uint8_t* p) { return (66 * p[0] + 129 * p[1] + 25 * p[2] + 128) / 256 + 16; };
  for (int y = 0; y < height; ++y)
  {
    const std::uint8_t* p = pixels + static_cast<std::size_t>(y) * stride;
    for (int x = 0; x < width; x += 2, p += 2 * channels, out += 4)
    {
      const std::uint8_t* q = p + channels;
      const int r = p[0] + q[0], g = p[1] + q[1], b = p[2] + q[2];  // the pair's sums
      out[0] = static_cast<std::uint8_t>(luma(p));
      // + 128 * 512 inside keeps the sums positive, so that / rounds as intended.
      out[1] = static_cast<std::uint8_t>((-38 * r - 74 * g + 112 * b + 128 * 512 + 256) / 512);
      out[2] = static_cast<std::uint8_t>(luma(q));
      out[3] = static_cast<std::uint8_t>((112 * r - 94 * g - 18 * b + 128 * 512 + 256) / 512);
    }
  }
  return std::string();
}

void yuyvToUyvy(const std::uint8_t* src, std::uint8_t* dst, std::size_t bytes)
{
  for (std::size_t i = 0; i + 1 < bytes; i += 2)
  {
    const std::uint8_t a = src[i];
    dst[i] = src[i + 1];
    dst[i + 1] = a;
  }
}

}  // namespace image
}  // namespace servosila_engineer
