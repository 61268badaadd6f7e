// Camera core without devices: pixel formats, test frames, the replay source, the
// clock conversion, and V4L2Capture's errors on paths that are not cameras.
#include <gtest/gtest.h>

#include <linux/videodev2.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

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
  std::vector<double> stamps;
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
                    EXPECT_EQ(info.sequence, static_cast<std::uint32_t>(i));
                  },
                  &err),
              FrameSource::GrabResult::kFrame);
  }
  const double elapsed = MonotonicToRealtime::monotonicNow() - t0;
  EXPECT_EQ(counters, (std::vector<std::int64_t>{0, 1, 2, 0, 1, 2, 0, 1, 2, 0}));
  for (std::size_t i = 1; i < stamps.size(); ++i)
    EXPECT_NEAR(stamps[i] - stamps[i - 1], 0.01, 1e-6);
  EXPECT_GT(elapsed, 0.09);  // paced, not as fast as possible
  EXPECT_NEAR(stamps.back(), MonotonicToRealtime::realtimeNow(), 0.05);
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
