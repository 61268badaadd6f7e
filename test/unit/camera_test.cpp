// Camera core without devices: pixel formats, test frames, the replay source, the
// clock conversion, and V4L2Capture's errors on paths that are not cameras.
#include <gtest/gtest.h>

#include <linux/videodev2.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "servosila_engineer/camera/frame_code.h"
#include "servosila_engineer/camera/pixel_format.h"
#include "servosila_engineer/camera/replay_source.h"
#include "servosila_engineer/camera/v4l2_capture.h"
#include "servosila_engineer/camera/v4l2_output.h"

using namespace servosila_engineer::camera;

TEST(PixelFormat, FourccRoundTrip)
{
  EXPECT_EQ(fourccFromString("YUYV"), static_cast<std::uint32_t>(V4L2_PIX_FMT_YUYV));
  EXPECT_EQ(fourccFromString("GRBG"), static_cast<std::uint32_t>(V4L2_PIX_FMT_SGRBG8));
  EXPECT_EQ(fourccToString(V4L2_PIX_FMT_SGRBG8), "GRBG");
  EXPECT_EQ(pixelFormatFromName("BGGR"), static_cast<std::uint32_t>(V4L2_PIX_FMT_SBGGR8));
  EXPECT_EQ(pixelFormatFromName("GBRG"), static_cast<std::uint32_t>(V4L2_PIX_FMT_SGBRG8));
  EXPECT_EQ(pixelFormatFromName("Y16"), static_cast<std::uint32_t>(V4L2_PIX_FMT_Y16))
      << "short FourCCs are space-padded";
  EXPECT_EQ(fourccFromString("YUY"), 0u);
  EXPECT_EQ(fourccFromString(std::string("YU\x01V", 4)), 0u);
}

TEST(PixelFormat, Encodings)
{
  const std::pair<const char*, const char*> expected[] = {
      {"YUYV", "yuv422_yuy2"}, {"UYVY", "yuv422"},      {"GRBG", "bayer_grbg8"}, {"RGGB", "bayer_rggb8"},
      {"BGGR", "bayer_bggr8"}, {"GBRG", "bayer_gbrg8"}, {"GREY", "mono8"},       {"RGB3", "rgb8"},
      {"BGR3", "bgr8"},        {"Y16 ", "mono16"}};
  for (const auto& e : expected)
  {
    PixelFormatInfo info;
    ASSERT_TRUE(lookupPixelFormat(pixelFormatFromName(e.first), &info)) << e.first;
    EXPECT_STREQ(info.encoding, e.second) << e.first;
  }
  PixelFormatInfo info;
  EXPECT_FALSE(lookupPixelFormat(fourccFromString("MJPG"), &info));
  EXPECT_NE(supportedPixelFormats().find("GRBG"), std::string::npos);
}

TEST(PixelFormat, Sizes)
{
  EXPECT_EQ(packedFrameSize(fourccFromString("YUYV"), 1280, 720), 1280u * 720u * 2u);
  EXPECT_EQ(packedFrameSize(fourccFromString("GRBG"), 744, 480), 744u * 480u);
  EXPECT_EQ(packedFrameSize(fourccFromString("RGB3"), 900, 600), 900u * 600u * 3u);
  EXPECT_EQ(packedFrameSize(fourccFromString("MJPG"), 640, 480), 0u);
}

TEST(TestFrame, DetectsCounterAndCorruption)
{
  auto f = makeTestFrame(744 * 480, 123456);
  EXPECT_EQ(checkTestFrame(f.data(), f.size()), 123456);
  f[5000] ^= 1;
  EXPECT_EQ(checkTestFrame(f.data(), f.size()), -1);
  auto g = makeTestFrame(100, 7);
  EXPECT_NE(g, makeTestFrame(100, 8));
  // A frame with the header of another counter is rejected.
  auto h = makeTestFrame(1000, 3);
  h[0] = 4;
  h[4] = 4;
  EXPECT_EQ(checkTestFrame(h.data(), h.size()), -1);
}

TEST(TestFrame, GeneratorMatchesMakeTestFrame)
{
  TestFrameGenerator gen(5000);
  for (std::uint32_t c : {0u, 1u, 15u, 16u, 17u, 1000u, 4000000000u})
  {
    EXPECT_EQ(gen.frame(c), makeTestFrame(5000, c)) << c;
    EXPECT_EQ(checkTestFrame(gen.frame(c).data(), 5000), static_cast<std::int64_t>(c));
  }
}

TEST(Clock, OffsetMatchesClocks)
{
  const double offset = MonotonicToRealtime::offsetNow();
  const double direct = MonotonicToRealtime::realtimeNow() - MonotonicToRealtime::monotonicNow();
  EXPECT_NEAR(offset, direct, 1e-3);
}

namespace
{
std::string writeReplayFile(std::size_t frame_size, int frames)
{
  char path[] = "/tmp/servosila_replay_XXXXXX";
  const int fd = mkstemp(path);
  EXPECT_GE(fd, 0);
  ::close(fd);
  std::ofstream f(path, std::ios::binary);
  for (int i = 0; i < frames; ++i)
  {
    const auto frame = makeTestFrame(frame_size, static_cast<std::uint32_t>(i));
    f.write(reinterpret_cast<const char*>(frame.data()), static_cast<std::streamsize>(frame.size()));
  }
  return path;
}

}  // namespace

TEST(ReplaySource, PlaysFramesInOrderAtRate)
{
  CaptureConfig c;
  c.width = 64;
  c.height = 48;
  c.fourcc = fourccFromString("GRBG");
  c.fps = 100.0;
  c.device = writeReplayFile(64 * 48, 3);
  ReplaySource src(c);
  ASSERT_EQ(src.open(), "");
  EXPECT_EQ(src.frameCount(), 3u);
  ASSERT_EQ(src.start(), "");
  std::vector<std::int64_t> counters;
  std::vector<double> stamps, monotonic;
  const double t0 = MonotonicToRealtime::monotonicNow();
  std::string err;
  for (int i = 0; i < 10; ++i)
  {
    ASSERT_EQ(src.grab(
                  1000,
                  [&](const std::uint8_t* d, std::size_t n, const FrameInfo& info)
                  {
                    counters.push_back(checkTestFrame(d, n));
                    stamps.push_back(info.stamp);
                    monotonic.push_back(info.monotonic);
                    EXPECT_EQ(info.sequence, static_cast<std::uint32_t>(i));
                  },
                  &err),
              FrameSource::GrabResult::kFrame);
  }
  const double elapsed = MonotonicToRealtime::monotonicNow() - t0;
  EXPECT_EQ(counters, (std::vector<std::int64_t>{0, 1, 2, 0, 1, 2, 0, 1, 2, 0}));
  // The schedule is exact on CLOCK_MONOTONIC. The realtime stamp adds an offset
  // measured at each frame, whose error is bounded by how long the reads took: a
  // preemption between them (a busy CI machine) can move one stamp by ~0.5 ms
  // (seen once), so the stamps are held to 2 ms and the schedule to 1 ns.
  for (std::size_t i = 1; i < monotonic.size(); ++i)
  {
    EXPECT_NEAR(monotonic[i] - monotonic[i - 1], 0.01, 1e-9);
    EXPECT_NEAR(stamps[i] - stamps[i - 1], 0.01, 2e-3);
  }
  EXPECT_GT(elapsed, 0.09);  // paced, not as fast as possible
  // Realtime, not monotonic (they differ by decades); the slack is for a loaded machine.
  EXPECT_NEAR(stamps.back(), MonotonicToRealtime::realtimeNow(), 1.0);
  std::remove(c.device.c_str());
}

TEST(ReplaySource, RejectsPartialFrames)
{
  CaptureConfig c;
  c.width = 64;
  c.height = 48;
  c.fourcc = fourccFromString("GRBG");
  c.device = writeReplayFile(100, 1);
  ReplaySource src(c);
  const std::string e = src.open();
  EXPECT_NE(e.find("not a whole number"), std::string::npos) << e;
  std::remove(c.device.c_str());
  c.device = "/nonexistent/replay.raw";
  EXPECT_NE(ReplaySource(c).open().find("cannot open"), std::string::npos);
}

TEST(V4L2Capture, ErrorsForPathsThatAreNotCameras)
{
  CaptureConfig c;
  c.device = "/dev/video_does_not_exist";
  V4L2Capture missing(c);
  std::string e = missing.open();
  EXPECT_NE(e.find("/dev/video_does_not_exist: cannot open"), std::string::npos) << e;
  EXPECT_FALSE(missing.isOpen());
  c.device = "/dev/null";
  V4L2Capture null_dev(c);
  e = null_dev.open();
  EXPECT_NE(e.find("/dev/null: VIDIOC_QUERYCAP failed"), std::string::npos) << e;
  c.fourcc = fourccFromString("MJPG");
  V4L2Capture mjpg(c);
  e = mjpg.open();
  EXPECT_NE(e.find("MJPG is not supported"), std::string::npos) << e;
  std::string err;
  EXPECT_EQ(mjpg.grab(
                10, [](const std::uint8_t*, std::size_t, const FrameInfo&) {}, &err),
            FrameSource::GrabResult::kError);
}

namespace
{
// A simple local conversion to RGB8: YUYV/UYVY by BT.601 (video range), GREY
// replicated, Bayer by 2x2 blocks (R site, mean of the G sites, B site).
std::vector<std::uint8_t> toRgb(std::uint32_t fourcc, const std::vector<std::uint8_t>& f, std::uint32_t w,
                                std::uint32_t h)
{
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  const auto clamp8 = [](double v) { return static_cast<std::uint8_t>(std::min(255.0, std::max(0.0, v + 0.5))); };
  const auto put = [&](std::uint32_t x, std::uint32_t y, double r, double g, double b)
  {
    std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * w + x) * 3];
    p[0] = clamp8(r);
    p[1] = clamp8(g);
    p[2] = clamp8(b);
  };
  const std::string name = fourccToString(fourcc);
  if (name == "YUYV" || name == "UYVY")
  {
    const bool yuyv = name == "YUYV";
    for (std::uint32_t y = 0; y < h; ++y)
      for (std::uint32_t x = 0; x < w; x += 2)
      {
        const std::uint8_t* m = &f[(static_cast<std::size_t>(y) * w + x) * 2];
        const double y0 = yuyv ? m[0] : m[1], y1 = yuyv ? m[2] : m[3];
        const double u = (yuyv ? m[1] : m[0]) - 128.0, v = (yuyv ? m[3] : m[2]) - 128.0;
        for (int k = 0; k < 2; ++k)
        {
          const double l = 1.164 * ((k == 0 ? y0 : y1) - 16.0);
          put(x + k, y, l + 1.596 * v, l - 0.392 * u - 0.813 * v, l + 2.017 * u);
        }
      }
  }
  else if (name == "GREY")
  {
    for (std::uint32_t y = 0; y < h; ++y)
      for (std::uint32_t x = 0; x < w; ++x)
      {
        const double l = f[static_cast<std::size_t>(y) * w + x];
        put(x, y, l, l, l);
      }
  }
  else
  {
    // Index of the R and B sites in the 2x2 block (0 = top left, 1, 2, 3 = bottom right).
    const int r_site = name == "RGGB" ? 0 : name == "GRBG" ? 1 : name == "GBRG" ? 2 : 3;
    const int b_site = 3 - r_site;
    for (std::uint32_t y = 0; y < h; y += 2)
      for (std::uint32_t x = 0; x < w; x += 2)
      {
        double s[4];
        for (int k = 0; k < 4; ++k)
          s[k] = f[static_cast<std::size_t>(y + k / 2) * w + x + k % 2];
        double g = 0;
        for (int k = 0; k < 4; ++k)
          if (k != r_site && k != b_site)
            g += s[k] / 2;
        for (int k = 0; k < 4; ++k)
          put(x + k % 2, y + k / 2, s[r_site], g, s[b_site]);
      }
  }
  return rgb;
}

// Area-averaging resize to ow x oh (any factor), as a video scaler does.
std::vector<std::uint8_t> resize(const std::vector<std::uint8_t>& rgb, std::uint32_t w, std::uint32_t h,
                                 std::uint32_t ow, std::uint32_t oh)
{
  std::vector<std::uint8_t> out(static_cast<std::size_t>(ow) * oh * 3);
  for (std::uint32_t y = 0; y < oh; ++y)
    for (std::uint32_t x = 0; x < ow; ++x)
    {
      const std::uint32_t x0 = x * w / ow, x1 = std::max(x0 + 1, (x + 1) * w / ow);
      const std::uint32_t y0 = y * h / oh, y1 = std::max(y0 + 1, (y + 1) * h / oh);
      for (int c = 0; c < 3; ++c)
      {
        std::uint32_t sum = 0;
        for (std::uint32_t yy = y0; yy < y1; ++yy)
          for (std::uint32_t xx = x0; xx < x1; ++xx)
            sum += rgb[(static_cast<std::size_t>(yy) * w + xx) * 3 + c];
        out[(static_cast<std::size_t>(y) * ow + x) * 3 + c] = static_cast<std::uint8_t>(sum / ((x1 - x0) * (y1 - y0)));
      }
    }
  return out;
}

std::vector<std::uint8_t> codedFrame(const std::string& format, std::uint32_t w, std::uint32_t h, std::uint32_t n)
{
  const std::uint32_t fourcc = pixelFormatFromName(format);
  std::vector<std::uint8_t> f(packedFrameSize(fourcc, w, h), 0);
  drawFrameCode(fourcc, f.data(), w, h, n);
  return toRgb(fourcc, f, w, h);
}

}  // namespace

TEST(FrameCode, RoundTripThroughEveryFormat)
{
  const std::uint32_t numbers[] = {0u, 1u, 2u, 29u, 12345u, 0x00FFFFFFu, 0x80000001u, 0xFFFFFFFFu};
  for (const char* format : {"YUYV", "UYVY", "GREY", "GRBG", "RGGB", "BGGR", "GBRG"})
    for (std::uint32_t n : numbers)
    {
      const auto rgb = codedFrame(format, 744, 480, n);
      EXPECT_EQ(readFrameCode(rgb.data(), 744, 480, 744 * 3), static_cast<std::int64_t>(n)) << format << " " << n;
    }
}

TEST(FrameCode, BayerCellsAreGrey)
{
  for (const char* format : {"GRBG", "RGGB", "BGGR", "GBRG"})
  {
    const auto rgb = codedFrame(format, 744, 480, 0xA5A5A5A5u);
    // The middle of the first code cell (column 1, row 1).
    const std::uint8_t* p = &rgb[(45u * 744 + 50u) * 3];
    EXPECT_EQ(p[0], p[1]) << format;
    EXPECT_EQ(p[1], p[2]) << format;
  }
}

TEST(FrameCode, SurvivesScalingAndNoise)
{
  const std::pair<std::uint32_t, std::uint32_t> sizes[] = {{744, 480}, {1280, 720}, {640, 480}};
  for (const auto& size : sizes)
  {
    const std::uint32_t w = size.first, h = size.second;
    for (std::uint32_t n : {7u, 4000000u})
    {
      const auto rgb = codedFrame("GRBG", w, h, n);
      // 1/1.5, 1/2, 1/3, 1/4, and a non-uniform one (16:9 from 744x480).
      const std::pair<std::uint32_t, std::uint32_t> outs[] = {
          {w * 2 / 3, h * 2 / 3}, {w / 2, h / 2}, {w / 3, h / 3}, {w / 4, h / 4}, {w / 2, w * 9 / 32}};
      for (const auto& o : outs)
      {
        auto small = resize(rgb, w, h, o.first, o.second);
        std::uint32_t state = n;
        for (auto& b : small)  // +-24 of noise, as compression artefacts
        {
          state = state * 1664525u + 1013904223u;
          b = static_cast<std::uint8_t>(std::min(255, std::max(0, b + static_cast<int>(state >> 27) * 3 - 24)));
        }
        EXPECT_EQ(readFrameCode(small.data(), o.first, o.second, o.first * 3), static_cast<std::int64_t>(n))
            << w << "x" << h << " -> " << o.first << "x" << o.second;
      }
    }
  }
}

TEST(FrameCode, TextureMovesAndCodeChanges)
{
  const auto a = codedFrame("GREY", 744, 480, 10), b = codedFrame("GREY", 744, 480, 11);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    differ += a[i] != b[i];
  EXPECT_GT(differ, a.size() / 2) << "the texture moves";
}

TEST(FrameCode, DamagedCodeIsRejected)
{
  const std::uint32_t w = 744, h = 480;
  const auto good = codedFrame("YUYV", w, h, 123456u);
  ASSERT_EQ(readFrameCode(good.data(), w, h, w * 3), 123456);
  // A cell (column 5, row 1) and its inverted copy painted mid-grey: no contrast.
  auto grey = good;
  for (std::uint32_t y = 32; y < 88; ++y)
    for (std::uint32_t x = 5 * w / 22 + 4; x < 6 * w / 22 - 4; ++x)
      for (int c = 0; c < 3; ++c)
        grey[(y * w + x) * 3 + c] = 128;
  EXPECT_EQ(readFrameCode(grey.data(), w, h, w * 3), -1);
  // One bit flipped consistently (the cell and its inverted copy): the CRC fails.
  auto flipped = good;
  for (std::uint32_t y = 30; y < 90; ++y)
    for (std::uint32_t x = 9 * w / 22 + 2; x < 10 * w / 22 - 2; ++x)
      for (int c = 0; c < 3; ++c)
        flipped[(y * w + x) * 3 + c] = static_cast<std::uint8_t>(255 - flipped[(y * w + x) * 3 + c]);
  EXPECT_EQ(readFrameCode(flipped.data(), w, h, w * 3), -1);
  // A frame without a code at all, and a uniform one.
  std::vector<std::uint8_t> plain(static_cast<std::size_t>(w) * h * 3, 200);
  EXPECT_EQ(readFrameCode(plain.data(), w, h, w * 3), -1);
  const auto counter = makeTestFrame(static_cast<std::size_t>(w) * h * 3, 5);
  EXPECT_EQ(readFrameCode(counter.data(), w, h, w * 3), -1);
  // An unsupported format leaves the frame as it is.
  std::vector<std::uint8_t> y16(static_cast<std::size_t>(w) * h * 2, 7);
  drawFrameCode(pixelFormatFromName("Y16"), y16.data(), w, h, 1);
  EXPECT_TRUE(std::all_of(y16.begin(), y16.end(), [](std::uint8_t v) { return v == 7; }));
}
