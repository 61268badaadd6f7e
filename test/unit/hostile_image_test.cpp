// Every consumer of sensor_msgs/Image in the package against one table of hostile
// headers: width, height and step at 0, 1, 2^31 and 2^32-1 (one at a time, the others
// sensible, and all together), products that wrap in 32 bits, data shorter than
// step x height (empty too) and an unknown encoding, over mono8, rgb8, bgr8,
// yuv422_yuy2 and bayer_grbg8. The consumers: the RTSP streamer (RtspMount::push on a
// mount a real client plays, the frame built from the message as VideoStreamer::onImage
// builds it), the GUI's frame conversion (gui::FrameConverter), grasp_estimator's image
// entry (GraspImageInput) and ImageStats (ImageTopicStats). Each must refuse every
// image of the table, count exactly one refusal for it, and take a good image right
// after (it keeps running). No roscore: the messages are built in memory.
//
// The streamer's cases run in a child process (a gtest death test, "threadsafe" style:
// the binary run again) with its address space limited: a size check that wraps would
// have the streamer allocate gigabytes and die there, which fails this test instead of
// taking the machine's memory.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <sensor_msgs/Image.h>

#include "servosila_engineer/gui/frame_image.h"
#include "servosila_engineer/image/convert.h"
#include "servosila_engineer/ros/grasp_estimator.h"
#include "servosila_engineer/ros/image_stats.h"
#include "servosila_engineer/stream/rtsp_streamer.h"
#include "servosila_engineer/stream/stream_receiver.h"
#include "servosila_test/free_port.h"

namespace se = servosila_engineer;

namespace
{
constexpr std::uint32_t k2p31 = 0x80000000u, kU32Max = 0xffffffffu;
constexpr std::uint32_t kW = 64, kH = 48;  // the sensible size

struct Encoding
{
  const char* name;
  std::uint32_t bpp;
};
const Encoding kEncodings[] = {
    {"mono8", 1}, {"rgb8", 3}, {"bgr8", 3}, {"yuv422_yuy2", 2}, {"bayer_grbg8", 1},
};

// One hostile image: its header, and how many bytes of data it really carries.
struct Hostile
{
  std::string what;
  std::string encoding;
  std::uint32_t width, height, step;
  std::size_t size;
};

std::string describe(const Hostile& h)
{
  std::ostringstream s;
  s << h.what << " ('" << h.encoding << "' " << h.width << "x" << h.height << ", step " << h.step << ", " << h.size
    << " bytes)";
  return s.str();
}

// The one table every consumer gets.
std::vector<Hostile> hostileImages()
{
  std::vector<Hostile> t;
  const std::uint32_t values[] = {0, 1, k2p31, kU32Max};
  for (const Encoding& e : kEncodings)
  {
    const std::uint32_t step = kW * e.bpp;
    const std::size_t full = static_cast<std::size_t>(step) * kH;
    for (std::uint32_t v : values)
    {
      const std::string n = std::to_string(v);
      t.push_back({"width " + n, e.name, v, kH, step, full});
      t.push_back({"height " + n, e.name, kW, v, step, full});
      t.push_back({"step " + n, e.name, kW, kH, v, full});
      t.push_back({"width, height and step " + n + ", data empty", e.name, v, v, v, 0});
      t.push_back({"width, height and step " + n + ", data as for 64x48", e.name, v, v, v, full});
    }
    t.push_back({"data one byte short of step x height", e.name, kW, kH, step, full - 1});
    t.push_back({"data one row short", e.name, kW, kH, step, full - step});
    t.push_back({"data empty", e.name, kW, kH, step, 0});
    // Products that wrap in 32 bits: width x bytes per pixel (2^31 x 2 = 2^32 -> 0: the
    // streamer's old check), step x height (2^31 x 2 -> 0), width x height.
    t.push_back({"width 2^31, step 0 (width x bpp wraps to 0 for 2 bytes)", e.name, k2p31, 2, 0, 0});
    if (e.bpp > 1)
    {
      const std::uint32_t w_wrap = static_cast<std::uint32_t>((std::uint64_t{1} << 32) / e.bpp + 1);
      const std::uint32_t step_wrap = static_cast<std::uint32_t>(std::uint64_t{w_wrap} * e.bpp);  // mod 2^32
      t.push_back(
          {"width " + std::to_string(w_wrap) + " (width x bpp wraps to " + std::to_string(step_wrap) + " in 32 bits)",
           e.name, w_wrap, 2, step_wrap, std::size_t{step_wrap} * 2});
    }
    t.push_back({"step 2^31, height 2 (step x height wraps to 0)", e.name, kW, 2, k2p31, 0});
    t.push_back({"65536 x 65536 (width x height wraps to 0)", e.name, 65536, 65536, 65536 * e.bpp, 0});
    t.push_back({"width 2^32-1, height 2^32-1, step 2^32-1, data full", e.name, kU32Max, kU32Max, kU32Max, full});
  }
  t.push_back({"unknown encoding", "no_such_encoding", kW, kH, kW * 3, std::size_t{kW} * 3 * kH});
  t.push_back({"unknown encoding, 1 byte a pixel", "no_such_encoding", kW, kH, kW, std::size_t{kW} * kH});
  t.push_back({"empty encoding", "", kW, kH, kW * 3, std::size_t{kW} * 3 * kH});
  return t;
}

// The message: the header as the table says, `size` bytes of data (a few KiB at most).
sensor_msgs::ImagePtr message(const Hostile& h)
{
  sensor_msgs::ImagePtr m(new sensor_msgs::Image);
  m->header.stamp.fromNSec(1500000000000000000ull);
  m->header.frame_id = "camera";
  m->width = h.width;
  m->height = h.height;
  m->step = h.step;
  m->encoding = h.encoding;
  m->data.assign(h.size, 0x80);
  return m;
}

// A good 64x48 image of the encoding (a grey scene with a yellow box).
sensor_msgs::ImagePtr goodImage(const std::string& encoding, std::uint64_t stamp_ns = 1500000000000000000ull)
{
  std::uint32_t bpp = static_cast<std::uint32_t>(se::image::bytesPerPixel(encoding));
  sensor_msgs::ImagePtr m(new sensor_msgs::Image);
  m->header.stamp.fromNSec(stamp_ns);
  m->header.frame_id = "camera";
  m->width = kW;
  m->height = kH;
  m->step = kW * bpp;
  m->encoding = encoding;
  m->data.assign(static_cast<std::size_t>(m->step) * kH, 120);
  for (std::uint32_t y = 12; y < 36; ++y)
    for (std::uint32_t x = 16; x < 48; ++x)
    {
      std::uint8_t* p = &m->data[static_cast<std::size_t>(y) * m->step + x * bpp];
      if (encoding == "rgb8")
      {
        p[0] = 255;
        p[1] = 237;
        p[2] = 0;
      }
      else if (encoding == "bgr8")
      {
        p[0] = 0;
        p[1] = 237;
        p[2] = 255;
      }
      else
      {
        p[0] = 220;
      }
    }
  return m;
}

// The good image after a hostile one: of the same encoding if the consumer takes it.
std::string goodEncodingFor(const std::string& encoding, bool takes_mono8)
{
  if (se::image::bytesPerPixel(encoding) == 0 || (encoding == "mono8" && !takes_mono8))
    return "rgb8";
  return encoding;
}

// The frame the streamer gets for a message: VideoStreamer::onImage's conversion
// (src/ros/video_streamer.cpp), field for field.
se::stream::RawFrame rawFrameOf(const sensor_msgs::ImageConstPtr& image)
{
  se::stream::RawFrame f;
  f.data = image->data.data();
  f.size = image->data.size();
  f.width = image->width;
  f.height = image->height;
  f.step = image->step;
  f.encoding = image->encoding;
  f.stamp_ns = image->header.stamp.toNSec();
  f.owner = std::shared_ptr<const void>(image.get(), [image](const void*) {});
  return f;
}

TEST(HostileImages, TheTableCarriesLittleDataAndEveryEncoding)
{
  const std::vector<Hostile> t = hostileImages();
  EXPECT_GT(t.size(), 5u * 25u);
  for (const Hostile& h : t)
  {
    EXPECT_LE(h.size, 64u * 1024u) << describe(h);
    // The shared check refuses every one of them (the consumers' common ground).
    EXPECT_NE(se::image::checkImage(h.width, h.height, h.step, h.size, h.encoding), "") << describe(h);
  }
  for (const Encoding& e : kEncodings)
  {
    const auto g = goodImage(e.name);
    EXPECT_EQ(se::image::checkImage(g->width, g->height, g->step, g->data.size(), g->encoding), "") << e.name;
  }
}

TEST(HostileImages, TheSharedCheckNamesWhatIsWrong)
{
  // 2^31 pixels of 2 bytes are 2^32 bytes a row, not 0.
  std::string e = se::image::checkImage(k2p31, 2, 0, 0, "yuv422_yuy2");
  EXPECT_NE(e.find("2.." + std::to_string(se::image::kMaxImageSide)), std::string::npos) << e;
  e = se::image::checkImage(64, 48, 127, 10000, "yuv422_yuy2");
  EXPECT_NE(e.find("step is less than 64 pixels of 2 bytes (128)"), std::string::npos) << e;
  e = se::image::checkImage(64, 2, k2p31, 0, "mono8");
  EXPECT_NE(e.find("2 rows of 2147483648 bytes need 4294967296"), std::string::npos) << e;
  e = se::image::checkImage(64, 48, 64, 64 * 48, "no_such_encoding");
  EXPECT_NE(e.find("unknown encoding"), std::string::npos) << e;
  EXPECT_NE(e.find("yuv422_yuy2"), std::string::npos) << "lists the known ones: " << e;
  e = se::image::checkImage(63, 48, 126, 126 * 48, "yuv422_yuy2");
  EXPECT_NE(e.find("even width"), std::string::npos) << e;
  // toRgb's own checks cannot wrap either (sizes as int, step as size_t).
  std::vector<std::uint8_t> rgb, data(64);
  e = se::image::toRgb(data.data(), data.size(), 2, 2, SIZE_MAX / 2 + 1, "rgb8", &rgb);
  EXPECT_NE(e.find("more than a size_t holds"), std::string::npos) << e;
  e = se::image::toRgb(data.data(), data.size(), -2, 2, 6, "rgb8", &rgb);
  EXPECT_NE(e, "");
  e = se::image::toRgb(data.data(), data.size(), 20000, 2, 60000, "rgb8", &rgb);
  EXPECT_NE(e.find("larger than"), std::string::npos) << e;
  EXPECT_TRUE(rgb.empty());
}

// The GUI: one view's FrameConverter, as RosLink converts each topic's frames.
TEST(HostileImages, TheGuiRefusesEachAndCountsIt)
{
  se::gui::FrameConverter view;
  std::vector<std::uint8_t> rgb;
  const auto frameOf = [](const sensor_msgs::Image& m)
  {
    se::gui::ImageFrame f;
    f.data = m.data.data();
    f.size = m.data.size();
    f.width = m.width;
    f.height = m.height;
    f.step = m.step;
    f.encoding = m.encoding;
    f.big_endian = m.is_bigendian != 0;
    return f;
  };
  std::uint64_t refused = 0, converted = 0;
  for (const Hostile& h : hostileImages())
  {
    const auto m = message(h);
    const std::string e = view.convert(frameOf(*m), &rgb);
    EXPECT_NE(e, "") << describe(h);
    EXPECT_EQ(view.refused(), ++refused) << describe(h);
    EXPECT_EQ(view.lastRefusal(), e);
    EXPECT_LE(rgb.capacity(), std::size_t{kW} * kH * 3) << describe(h) << ": nothing large is allocated";
    const auto good = goodImage(goodEncodingFor(h.encoding, true));
    EXPECT_EQ(view.convert(frameOf(*good), &rgb), "") << "after " << describe(h);
    EXPECT_EQ(view.converted(), ++converted);
    EXPECT_EQ(view.refused(), refused) << "the good one is not counted";
    EXPECT_EQ(rgb.size(), std::size_t{kW} * kH * 3);
  }
  // mono16 is shown too (the GUI's own encoding), and refused as the others.
  sensor_msgs::Image m16;
  m16.width = kW;
  m16.height = kH;
  m16.step = kW;  // half a row
  m16.encoding = "mono16";
  m16.data.assign(std::size_t{kW} * 2 * kH, 0);
  EXPECT_NE(view.convert(frameOf(m16), &rgb), "");
  EXPECT_EQ(view.refused(), ++refused);
  m16.step = kW * 2;
  EXPECT_EQ(view.convert(frameOf(m16), &rgb), "");
  // The frames a view drops unconverted (its widgets are behind) are checked alone,
  // and each hostile one is counted all the same.
  for (const Hostile& h : hostileImages())
  {
    const auto m = message(h);
    EXPECT_NE(view.check(frameOf(*m)), "") << describe(h);
    EXPECT_EQ(view.refused(), ++refused) << describe(h);
    EXPECT_EQ(view.check(frameOf(*goodImage(goodEncodingFor(h.encoding, true)))), "") << "after " << describe(h);
    EXPECT_EQ(view.refused(), refused) << "the good one is not counted";
  }
}

// grasp_estimator: its image entry (GraspEstimator::onImage takes every image through it).
TEST(HostileImages, GraspEstimatorRefusesEachAndCountsIt)
{
  se::GraspImageInput input;
  std::uint64_t refused = 0;
  for (const Hostile& h : hostileImages())
  {
    const auto m = message(h);
    se::GraspImageInput::Pixels px;
    px.width = 7;
    const std::string e = input.take(*m, &px);
    EXPECT_NE(e, "") << describe(h);
    EXPECT_EQ(input.refused(), ++refused) << describe(h);
    EXPECT_EQ(px.data, nullptr) << describe(h);
    EXPECT_EQ(px.width, 0) << describe(h);
    // mono8 has no hue: the estimator takes no mono8 at all.
    const auto good = goodImage(goodEncodingFor(h.encoding, false));
    EXPECT_EQ(input.take(*good, &px), "") << "after " << describe(h);
    EXPECT_EQ(input.refused(), refused);
    EXPECT_EQ(px.width, static_cast<int>(kW));
    EXPECT_EQ(px.height, static_cast<int>(kH));
    ASSERT_NE(px.data, nullptr);
    EXPECT_GE(px.stride, std::size_t{kW} * 3);
    if (good->encoding == "rgb8")
    {
      EXPECT_EQ(px.data, good->data.data()) << "rgb8 is segmented in place";
    }
    // The segmentation finds the box in what it was given.
    se::grasp::RegionFinder finder;
    se::grasp::Descriptors d;
    std::string why;
    if (good->encoding == "rgb8" || good->encoding == "bgr8")
    {
      EXPECT_TRUE(finder.describe(px.data, px.width, px.height, px.stride, &d, &why)) << good->encoding << ": " << why;
    }
  }
}

// ImageStats: one topic's counts, with and without the test pattern's checks.
TEST(HostileImages, ImageStatsRefusesEachAndCountsIt)
{
  for (bool test_pattern : {false, true})
  {
    se::ImageTopicStats stats(test_pattern, 8);
    std::uint64_t refused = 0, frames = 0;
    for (const Hostile& h : hostileImages())
    {
      const auto m = message(h);
      const std::string e = stats.onImage(*m, 1.5e9 + 0.01);
      EXPECT_NE(e, "") << describe(h);
      se::ImageTopicCounts c = stats.counts();
      EXPECT_EQ(c.refused, ++refused) << describe(h);
      EXPECT_EQ(c.frames, frames) << describe(h) << ": a refused image is not a frame";
      EXPECT_EQ(c.last_refusal, e);
      const auto good = goodImage(goodEncodingFor(h.encoding, true));
      EXPECT_EQ(stats.onImage(*good, 1.5e9 + 0.01), "") << "after " << describe(h);
      c = stats.counts();
      EXPECT_EQ(c.frames, ++frames);
      EXPECT_EQ(c.refused, refused);
      EXPECT_NEAR(c.latency_p50, 0.01, 1e-3);
    }
  }
}

// --- the streamer ----------------------------------------------------------------------

template <typename Pred>
bool waitFor(Pred p, double seconds)
{
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end)
  {
    if (p())
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return p();
}

// The case being pushed, for the child's last words if it dies in push().
char g_current_case[512] = "";

void sayCaseAndDie(int sig)
{
  static const char kPrefix[] = "died while pushing: ";
  (void)!write(2, kPrefix, sizeof kPrefix - 1);
  (void)!write(2, g_current_case, strnlen(g_current_case, sizeof g_current_case));
  (void)!write(2, "\n", 1);
  signal(sig, SIG_DFL);
  raise(sig);
}

[[noreturn]] void finishChild(int failures)
{
  std::fprintf(stderr, "streamer: %d failure(s)\n", failures);
  std::fflush(stderr);
  _exit(failures ? 1 : 0);  // GStreamer's threads still run: no static destructors
}

// Runs in the death test's child: every hostile image into a mount a client plays.
// Exits 0 if each was refused and counted once and good frames went on; else prints
// what went wrong and exits 1.
[[noreturn]] void streamerCases()
{
  // A check that wraps would allocate gigabytes for one frame: with the address space
  // limited, that allocation fails and the child dies, failing the test.
  const rlimit limit{rlim_t{3} << 30, rlim_t{3} << 30};
  setrlimit(RLIMIT_AS, &limit);
  for (int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGTRAP})
    signal(sig, sayCaseAndDie);
  int failures = 0;
  const auto fail = [&](const std::string& what)
  {
    std::fprintf(stderr, "FAILED: %s\n", what.c_str());
    ++failures;
  };
  const std::string gst = se::stream::initGStreamer();
  if (!gst.empty())
  {
    fail("GStreamer: " + gst);
    finishChild(failures);
  }
  se::stream::ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = servosila_test::freePort();
  const std::string kStreamEncoding = "yuv422_yuy2";
  std::uint64_t stamp = 1500000000000000000ull;
  try
  {
    auto server = se::stream::acquireServer(sc);
    se::stream::RtspMount mount(server, "/hostile", se::stream::EncoderConfig{}, 4, {}, {});
    std::mutex m;
    std::size_t received = 0;
    se::stream::ReceiverConfig rc;
    rc.url = "rtsp://127.0.0.1:" + std::to_string(sc.port) + "/hostile";
    rc.latency_ms = 0;
    se::stream::StreamReceiver rx(rc,
                                  [&](const se::stream::DecodedFrame&)
                                  {
                                    std::lock_guard<std::mutex> l(m);
                                    ++received;
                                  });
    const auto count = [&]
    {
      std::lock_guard<std::mutex> l(m);
      return received;
    };
    const auto pushGood = [&]
    {
      stamp += 33333333;
      mount.push(rawFrameOf(goodImage(kStreamEncoding, stamp)));
    };
    rx.start();
    // Good frames until the client decodes some: the mount is active, its pipeline runs.
    if (!waitFor(
            [&]
            {
              pushGood();
              return count() >= 3;
            },
            30.0))
    {
      fail("the client decoded " + std::to_string(count()) + " good frames in 30 s");
      finishChild(failures);
    }
    for (const Hostile& h : hostileImages())
    {
      const se::stream::MountStats before = mount.stats();
      auto msg = message(h);
      msg->header.stamp.fromNSec(stamp += 33333333);
      std::snprintf(g_current_case, sizeof g_current_case, "%s", describe(h).c_str());
      mount.push(rawFrameOf(msg));
      g_current_case[0] = '\0';
      const se::stream::MountStats after = mount.stats();
      if (after.frames_rejected != before.frames_rejected + 1)
        fail(describe(h) + ": frames_rejected went from " + std::to_string(before.frames_rejected) + " to " +
             std::to_string(after.frames_rejected));
      if (after.frames_pushed != before.frames_pushed)
        fail(describe(h) + ": handed to the encoder");
      if (after.last_error.empty())
        fail(describe(h) + ": no last_error");
      pushGood();
      const se::stream::MountStats good = mount.stats();
      if (good.frames_rejected != after.frames_rejected || good.frames_pushed != after.frames_pushed + 1)
        fail("the good frame after " + describe(h) + " was not taken (rejected " +
             std::to_string(good.frames_rejected - after.frames_rejected) + ", last_error '" + good.last_error + "')");
    }
    // It keeps running: the client still decodes new frames.
    const std::size_t before = count();
    if (!waitFor(
            [&]
            {
              pushGood();
              return count() >= before + 5;
            },
            30.0))
      fail("after the hostile images the client decoded " + std::to_string(count() - before) + " frames in 30 s");
    std::fprintf(stderr, "streamer: %zu hostile frames refused, %llu rejected in all, %zu frames decoded\n",
                 hostileImages().size(), static_cast<unsigned long long>(mount.stats().frames_rejected), count());
    rx.stop();
  }
  catch (const std::exception& e)
  {
    fail(std::string("exception: ") + e.what());
  }
  finishChild(failures);
}

TEST(HostileImages, TheStreamerRefusesEachAndCountsIt)
{
  // The child is this binary run again (GStreamer's threads do not survive a fork).
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(streamerCases(), ::testing::ExitedWithCode(0), "");
}

// Last (gtest runs a file's tests in order): no consumer above allocated anything large.
TEST(HostileImages, NothingAllocatedGigabytes)
{
  rusage u{};
  ASSERT_EQ(getrusage(RUSAGE_SELF, &u), 0);
  EXPECT_LT(u.ru_maxrss, 512L * 1024L) << "peak resident set " << u.ru_maxrss << " KiB";
}

}  // namespace
