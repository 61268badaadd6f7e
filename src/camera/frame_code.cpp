#include "servosila_engineer/camera/frame_code.h"

#include <linux/videodev2.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include "servosila_engineer/camera/pixel_format.h"

namespace servosila_engineer
{
namespace camera
{
namespace
{
constexpr std::uint32_t kColumns = 22;  // 20 code columns and a margin column each side
constexpr std::uint32_t kRows = 16;     // code in rows 1..4
constexpr std::uint32_t kBitsPerRow = 20;
constexpr std::uint32_t kBits = 40;
constexpr std::uint8_t kBlack = 16, kWhite = 235;  // video-range luma
constexpr int kMinContrast = (kWhite - kBlack) / 4;
constexpr std::uint32_t kTile = 256;  // texture period in px (power of two)

std::uint8_t crc8(std::uint32_t v)
{
  std::uint8_t crc = 0;
  for (int byte = 3; byte >= 0; --byte)
  {
    crc = static_cast<std::uint8_t>(crc ^ ((v >> (8 * byte)) & 0xFFu));
    for (int k = 0; k < 8; ++k)
      crc = static_cast<std::uint8_t>((crc & 0x80u) ? (crc << 1) ^ 0x07u : crc << 1);
  }
  return crc;
}

bool codeBit(std::uint32_t number, std::uint32_t j)
{
  if (j < 32)
    return ((number >> (31 - j)) & 1u) != 0;
  return ((crc8(number) >> (kBits - 1 - j)) & 1u) != 0;
}

/// Edge i of n cells over size px, on an even pixel (Bayer sites come in pairs).
std::uint32_t edge(std::uint32_t size, std::uint32_t n, std::uint32_t i)
{
  return static_cast<std::uint32_t>(2 * ((static_cast<std::uint64_t>(i) * size + n) / (2 * n)));
}

/// Bytes per pixel of the packed formats, 0 if unsupported. In YUYV/UYVY every
/// pixel is (Y, 128) / (128, Y) with neutral chroma, so a pixel's bytes depend only
/// on its luma and a row can be shifted by any number of pixels.
std::uint32_t bytesPerPixel(std::uint32_t fourcc)
{
  switch (fourcc)
  {
    case V4L2_PIX_FMT_GREY:
    case V4L2_PIX_FMT_SGRBG8:
    case V4L2_PIX_FMT_SRGGB8:
    case V4L2_PIX_FMT_SBGGR8:
    case V4L2_PIX_FMT_SGBRG8:
      return 1;
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY:
      return 2;
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24:
      return 3;
    default:
      return 0;
  }
}

void packPixel(std::uint32_t fourcc, std::uint8_t luma, std::uint8_t* out)
{
  switch (fourcc)
  {
    case V4L2_PIX_FMT_YUYV:
      out[0] = luma;
      out[1] = 128;
      break;
    case V4L2_PIX_FMT_UYVY:
      out[0] = 128;
      out[1] = luma;
      break;
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24:
      out[0] = out[1] = out[2] = luma;
      break;
    default:
      out[0] = luma;
  }
}

/// The texture's luma: 8x8 blocks of pseudo-random grey in [48, 208] plus a fine
/// diagonal ripple, periodic over kTile x kTile.
const std::vector<std::uint8_t>& textureLuma()
{
  static const std::vector<std::uint8_t> tile = []
  {
    std::vector<std::uint8_t> t(kTile * kTile);
    std::uint32_t state = 0x12345678u;
    std::array<std::uint8_t, (kTile / 8) * (kTile / 8)> blocks{};
    for (auto& b : blocks)
    {
      state = state * 1664525u + 1013904223u;
      b = static_cast<std::uint8_t>(48 + (state >> 24) % 145);
    }
    for (std::uint32_t y = 0; y < kTile; ++y)
      for (std::uint32_t x = 0; x < kTile; ++x)
        t[y * kTile + x] = static_cast<std::uint8_t>(blocks[(y / 8) * (kTile / 8) + x / 8] + ((x * 3 + y * 5) & 15u));
    return t;
  }();
  return tile;
}

/// The texture packed in fourcc's bytes, twice as wide as the tile so that a row
/// shifted by s < kTile px is one contiguous run. Cached per thread for the last format.
const std::vector<std::uint8_t>& packedTexture(std::uint32_t fourcc, std::uint32_t bpp)
{
  thread_local std::uint32_t cached_fourcc = 0;
  thread_local std::vector<std::uint8_t> packed;
  if (cached_fourcc != fourcc)
  {
    const auto& luma = textureLuma();
    packed.assign(static_cast<std::size_t>(kTile) * 2 * kTile * bpp, 0);
    for (std::uint32_t y = 0; y < kTile; ++y)
      for (std::uint32_t x = 0; x < 2 * kTile; ++x)
        packPixel(fourcc, luma[y * kTile + (x % kTile)], &packed[(static_cast<std::size_t>(y) * 2 * kTile + x) * bpp]);
    cached_fourcc = fourcc;
  }
  return packed;
}

}  // namespace

void drawFrameCode(std::uint32_t fourcc, std::uint8_t* frame, std::uint32_t width, std::uint32_t height,
                   std::uint32_t number)
{
  const std::uint32_t bpp = bytesPerPixel(fourcc);
  if (bpp == 0 || frame == nullptr || width < 2 * kColumns || height < 2 * kRows)
    return;
  const std::size_t stride = packedBytesPerLine(fourcc, width);
  // The texture: row y is tile row (y - number) shifted left by (kTile - 3 number) px,
  // i.e. the picture moves 3 px right and 1 px down per frame.
  const auto& tex = packedTexture(fourcc, bpp);
  const std::uint32_t shift = (kTile - (3u * number) % kTile) % kTile;
  for (std::uint32_t y = 0; y < height; ++y)
  {
    const std::uint32_t ty = (y + kTile - number % kTile) % kTile;
    const std::uint8_t* src = &tex[(static_cast<std::size_t>(ty) * 2 * kTile) * bpp];
    std::uint8_t* row = frame + y * stride;
    std::uint32_t x = 0;
    // First run from shift to the tile's end, then whole tiles.
    while (x < width)
    {
      const std::uint32_t from = (x == 0) ? shift : 0;
      const std::uint32_t n = std::min(width - x, 2 * kTile - from);
      std::memcpy(row + static_cast<std::size_t>(x) * bpp, src + static_cast<std::size_t>(from) * bpp,
                  static_cast<std::size_t>(n) * bpp);
      x += n;
    }
  }
  // The code: data rows 1 and 3, their inverted copies in rows 2 and 4.
  std::uint8_t px[2][3];
  packPixel(fourcc, kBlack, px[0]);
  packPixel(fourcc, kWhite, px[1]);
  for (std::uint32_t r = 1; r <= 4; ++r)
  {
    const std::uint32_t y0 = edge(height, kRows, r), y1 = edge(height, kRows, r + 1);
    const bool inverted = (r % 2) == 0;
    const std::uint32_t first_bit = ((r - 1) / 2) * kBitsPerRow;
    for (std::uint32_t c = 0; c < kBitsPerRow; ++c)
    {
      const bool white = codeBit(number, first_bit + c) != inverted;
      const std::uint8_t* p = px[white ? 1 : 0];
      const std::uint32_t x0 = edge(width, kColumns, c + 1), x1 = edge(width, kColumns, c + 2);
      for (std::uint32_t y = y0; y < y1; ++y)
      {
        std::uint8_t* out = frame + y * stride + static_cast<std::size_t>(x0) * bpp;
        for (std::uint32_t x = x0; x < x1; ++x, out += bpp)
          std::memcpy(out, p, bpp);
      }
    }
  }
}

std::int64_t readFrameCode(const std::uint8_t* rgb, std::uint32_t width, std::uint32_t height, std::uint32_t step)
{
  if (rgb == nullptr || width < kColumns || height < kRows || step < 3 * width)
    return -1;
  // Mean luma of the middle half of cell (column c, row r).
  const auto cell = [&](std::uint32_t c, std::uint32_t r)
  {
    const double cw = static_cast<double>(width) / kColumns, ch = static_cast<double>(height) / kRows;
    const auto range = [](double lo, double hi, std::uint32_t limit, std::uint32_t* a, std::uint32_t* b)
    {
      *a = static_cast<std::uint32_t>(std::max(0.0, std::floor(lo)));
      *b = std::min(limit, std::max(*a + 1, static_cast<std::uint32_t>(std::ceil(hi))));
    };
    std::uint32_t x0, x1, y0, y1;
    range((c + 0.25) * cw, (c + 0.75) * cw, width, &x0, &x1);
    range((r + 0.25) * ch, (r + 0.75) * ch, height, &y0, &y1);
    std::uint64_t sum = 0, n = 0;
    for (std::uint32_t y = y0; y < y1; ++y)
    {
      const std::uint8_t* p = rgb + static_cast<std::size_t>(y) * step + static_cast<std::size_t>(x0) * 3;
      for (std::uint32_t x = x0; x < x1; ++x, p += 3, ++n)
        sum += 77u * p[0] + 150u * p[1] + 29u * p[2];
    }
    return static_cast<int>(sum / (256 * std::max<std::uint64_t>(n, 1)));
  };
  std::uint64_t bits = 0;
  for (std::uint32_t j = 0; j < kBits; ++j)
  {
    const std::uint32_t data_row = 1 + 2 * (j / kBitsPerRow), c = 1 + j % kBitsPerRow;
    const int d = cell(c, data_row) - cell(c, data_row + 1);
    if (std::abs(d) < kMinContrast)
      return -1;
    bits = (bits << 1) | (d > 0 ? 1u : 0u);
  }
  const auto number = static_cast<std::uint32_t>(bits >> 8);
  if (crc8(number) != static_cast<std::uint8_t>(bits & 0xFFu))
    return -1;
  return number;
}

}  // namespace camera
}  // namespace servosila_engineer
