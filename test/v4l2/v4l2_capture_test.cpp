// V4L2Capture on real kernel devices, run inside the V4L2 test machine
// (scripts/v4l2-guest): v4l2loopback devices /dev/video0..3 fed by V4L2Output, and
// vivid at /dev/video4. No ROS. Skips itself (reported as skipped) when the devices
// are not there, i.e. when run on a host without V4L2.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <thread>
#include <vector>

#include "servosila_engineer/camera/pixel_format.h"
#include "servosila_engineer/camera/v4l2_capture.h"
#include "servosila_engineer/camera/v4l2_output.h"

using namespace servosila_engineer::camera;

namespace
{
bool exists(const char* path)
{
  struct stat st;
  return ::stat(path, &st) == 0;
}

#define REQUIRE_DEVICE(path)                                   \
  if (!exists((path)))                                         \
  {                                                            \
    GTEST_SKIP() << (path) << " is missing: run in the guest"; \
  }

// Writes test frames into a loopback device at fps on its own thread.
class Producer
{
public:
  Producer(const std::string& device, std::uint32_t w, std::uint32_t h, std::uint32_t fourcc, double fps)
  {
    error_ = out_.open(device, w, h, fourcc, fps);
    if (!error_.empty())
      return;
    // Write one frame before any reader opens: with exclusive_caps the loopback
    // device offers CAPTURE only once its writer has started.
    const auto f = makeTestFrame(out_.frameSize(), 0);
    error_ = out_.write(f.data(), f.size());
    thread_ = std::thread(
        [this, fps]
        {
          TestFrameGenerator frames(out_.frameSize());
          std::uint32_t n = 1;
          auto next = std::chrono::steady_clock::now();
          while (running_)
          {
            next += std::chrono::microseconds(static_cast<long>(1e6 / fps));
            std::this_thread::sleep_until(next);
            const auto& frame = frames.frame(n++);
            if (!out_.write(frame.data(), frame.size()).empty())
              break;
            written_ = n;
          }
        });
  }
  ~Producer() { stop(); }
  void stop()
  {
    running_ = false;
    if (thread_.joinable())
      thread_.join();
    out_.close();
  }
  const std::string& error() const { return error_; }
  std::uint32_t written() const { return written_; }

private:
  V4L2Output out_;
  std::string error_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint32_t> written_{0};
  std::thread thread_;
};

CaptureConfig config(const char* device, std::uint32_t w, std::uint32_t h, const char* fourcc, double fps)
{
  CaptureConfig c;
  c.device = device;
  c.width = w;
  c.height = h;
  c.fourcc = fourccFromString(fourcc);
  c.fps = fps;
  return c;
}

struct Grabbed
{
  std::vector<std::int64_t> counters;
  std::vector<double> stamps, delays;
  int bad_content = 0;
};

Grabbed grabFrames(V4L2Capture& cap, int n, int timeout_ms = 2000)
{
  Grabbed g;
  std::string err;
  for (int i = 0; i < n; ++i)
  {
    const auto r = cap.grab(
        timeout_ms,
        [&](const std::uint8_t* d, std::size_t size, const FrameInfo& info)
        {
          const std::int64_t c = checkTestFrame(d, size);
          if (c < 0)
            ++g.bad_content;
          g.counters.push_back(c);
          g.stamps.push_back(info.stamp);
          g.delays.push_back(MonotonicToRealtime::realtimeNow() - info.stamp);
        },
        &err);
    if (r != FrameSource::GrabResult::kFrame)
    {
      ADD_FAILURE() << "grab " << i << ": result " << static_cast<int>(r) << " " << err;
      break;
    }
  }
  return g;
}

}  // namespace

TEST(V4L2Loopback, PixelExactFramesWithCaptureStamps)
{
  REQUIRE_DEVICE("/dev/video0");
  Producer producer("/dev/video0", 744, 480, fourccFromString("GRBG"), 30.0);
  ASSERT_EQ(producer.error(), "");
  V4L2Capture cap(config("/dev/video0", 744, 480, "GRBG", 30.0));
  ASSERT_EQ(cap.open(), "");
  EXPECT_EQ(cap.format().size_image, 744u * 480u);
  ASSERT_EQ(cap.start(), "");
  const Grabbed g = grabFrames(cap, 60);
  ASSERT_EQ(g.counters.size(), 60u);
  EXPECT_EQ(g.bad_content, 0);
  for (std::size_t i = 1; i < g.counters.size(); ++i)
  {
    EXPECT_GT(g.counters[i], g.counters[i - 1]) << "frame order at " << i;
    EXPECT_GT(g.stamps[i], g.stamps[i - 1]) << "stamps must increase";
  }
  for (double d : g.delays)
  {
    EXPECT_GE(d, 0.0) << "a stamp in the future";
    EXPECT_LT(d, 0.5) << "a stamp long before the frame was dequeued";
  }
  // The producer paces at 30 fps: so must the stamps (±20 % over 2 s).
  const double rate = (g.stamps.size() - 1) / (g.stamps.back() - g.stamps.front());
  EXPECT_NEAR(rate, 30.0, 6.0);
  EXPECT_EQ(cap.stats().oversized_buffers, 0u);
  std::printf(
      "loopback GRBG 744x480@30: %zu frames, rate %.2f fps, dropped %llu, stamped at dequeue %llu, "
      "median delay %.2f ms\n",
      g.counters.size(), rate, static_cast<unsigned long long>(cap.stats().dropped),
      static_cast<unsigned long long>(cap.stats().dequeue_stamped),
      [&]
      {
        auto d = g.delays;
        std::sort(d.begin(), d.end());
        return d[d.size() / 2] * 1000.0;
      }());
}

TEST(V4L2Loopback, RestartDiscardsOldFrames)
{
  REQUIRE_DEVICE("/dev/video1");
  Producer producer("/dev/video1", 1280, 720, fourccFromString("YUYV"), 50.0);
  ASSERT_EQ(producer.error(), "");
  V4L2Capture cap(config("/dev/video1", 1280, 720, "YUYV", 50.0));
  ASSERT_EQ(cap.open(), "");
  ASSERT_EQ(cap.start(), "");
  Grabbed g = grabFrames(cap, 5);
  ASSERT_EQ(g.counters.size(), 5u);
  EXPECT_EQ(g.bad_content, 0);
  ASSERT_EQ(cap.stop(), "");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double t_start = MonotonicToRealtime::realtimeNow();
  const std::int64_t written_at_start = producer.written();
  ASSERT_EQ(cap.start(), "");
  g = grabFrames(cap, 3);
  ASSERT_EQ(g.counters.size(), 3u);
  // No frame from before the restart: the first one delivered was written after
  // start() (one frame of slack for the frame being written at that moment), and
  // its stamp is after start().
  EXPECT_GE(g.counters[0], written_at_start - 1) << "a frame from before the restart was delivered";
  EXPECT_GT(g.stamps[0], t_start - 0.02);
}

TEST(V4L2Loopback, RefusesZeroCopySoFramesAreCopied)
{
  // /dev/video2, which the next test writes too. On /dev/video3 (which
  // OutputOnlyDeviceIsNotACamera then opens without a writer) cameras_four's rear
  // camera later found no capture device, in both runs.
  REQUIRE_DEVICE("/dev/video2");
  Producer producer("/dev/video2", 744, 480, fourccFromString("GRBG"), 30.0);
  ASSERT_EQ(producer.error(), "");
  // v4l2loopback has no USERPTR: auto falls back to mmap and says why ...
  V4L2Capture cap(config("/dev/video2", 744, 480, "GRBG", 30.0));
  ASSERT_EQ(cap.open(), "");
  EXPECT_EQ(cap.ioMethod(), "mmap");
  EXPECT_NE(cap.notes().find("refused zero-copy"), std::string::npos) << cap.notes();
  EXPECT_NE(cap.notes().find("does not offer USERPTR"), std::string::npos) << cap.notes();
  ASSERT_EQ(cap.start(), "");
  const Grabbed g = grabFrames(cap, 10);
  EXPECT_EQ(g.counters.size(), 10u);
  EXPECT_EQ(g.bad_content, 0);
  cap.close();
  // ... and userptr, asked for explicitly, is an error that names it.
  CaptureConfig c = config("/dev/video2", 744, 480, "GRBG", 30.0);
  c.io_method = IoMethod::kUserptr;
  V4L2Capture strict(c);
  const std::string e = strict.open();
  EXPECT_NE(e.find("/dev/video2"), std::string::npos) << e;
  EXPECT_NE(e.find("USERPTR"), std::string::npos) << e;
  EXPECT_FALSE(strict.isOpen());
}

TEST(V4L2Loopback, WrongSizeListsWhatTheDeviceOffers)
{
  REQUIRE_DEVICE("/dev/video2");
  Producer producer("/dev/video2", 744, 480, fourccFromString("GRBG"), 30.0);
  ASSERT_EQ(producer.error(), "");
  V4L2Capture cap(config("/dev/video2", 640, 360, "GRBG", 30.0));
  const std::string e = cap.open();
  EXPECT_NE(e.find("/dev/video2: requested GRBG 640x360, the driver chose GRBG 744x480"), std::string::npos) << e;
  EXPECT_NE(e.find("the device offers GRBG"), std::string::npos) << e;
  EXPECT_FALSE(cap.isOpen());
}

TEST(V4L2Loopback, OutputOnlyDeviceIsNotACamera)
{
  REQUIRE_DEVICE("/dev/video3");
  // No writer: with exclusive_caps the device is output-only, not a capture device.
  V4L2Capture cap(config("/dev/video3", 744, 480, "GRBG", 30.0));
  const std::string e = cap.open();
  EXPECT_NE(e.find("not a video capture device"), std::string::npos) << e;
}

TEST(Vivid, FormatErrorAndControls)
{
  REQUIRE_DEVICE("/dev/video4");
  V4L2Capture bad(config("/dev/video4", 744, 480, "Y16 ", 30.0));
  const std::string e = bad.open();
  EXPECT_NE(e.find("the device offers"), std::string::npos) << e;
  V4L2Capture cap(config("/dev/video4", 640, 480, "YUYV", 30.0));
  ASSERT_EQ(cap.open(), "");
  EXPECT_EQ(cap.setControl("brightness", 100), "");
  bool found = false;
  for (const auto& c : cap.listControls())
    if (c.first == "brightness")
    {
      found = true;
      EXPECT_EQ(c.second, 100);
    }
  EXPECT_TRUE(found);
  const std::string unknown = cap.setControl("no_such_control", 1);
  EXPECT_NE(unknown.find("no control named no_such_control"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("brightness"), std::string::npos) << unknown;
  EXPECT_NE(cap.setControl("brightness", 100000).find("outside"), std::string::npos);
}

TEST(Vivid, CapturesWithMonotonicStamps)
{
  REQUIRE_DEVICE("/dev/video4");
  V4L2Capture cap(config("/dev/video4", 640, 480, "YUYV", 30.0));
  ASSERT_EQ(cap.open(), "");
  ASSERT_EQ(cap.start(), "");
  std::vector<double> stamps;
  std::string err;
  for (int i = 0; i < 20; ++i)
  {
    ASSERT_EQ(cap.grab(
                  3000, [&](const std::uint8_t*, std::size_t, const FrameInfo& f) { stamps.push_back(f.stamp); }, &err),
              FrameSource::GrabResult::kFrame)
        << err;
  }
  for (std::size_t i = 1; i < stamps.size(); ++i)
    EXPECT_GT(stamps[i], stamps[i - 1]);
  // vivid's buffers carry monotonic kernel stamps: none stamped at the dequeue, and
  // every buffer within its mapping.
  EXPECT_EQ(cap.stats().dequeue_stamped, 0u);
  EXPECT_EQ(cap.stats().oversized_buffers, 0u);
  // vivid stamps each frame with its own model of the frame's time, which under
  // emulation was seen up to one frame period (33 ms) ahead of the dequeue: allow
  // 0.1 s. A wrong sign or a missing offset would be off by years.
  const double age = MonotonicToRealtime::realtimeNow() - stamps.back();
  EXPECT_GT(age, -0.1) << "a stamp in the future";
  EXPECT_LT(age, 0.5);
}

// One frame's bytes, copied out of the callback.
std::vector<std::uint8_t> grabOne(V4L2Capture& cap, FrameInfo* info_out = nullptr)
{
  std::vector<std::uint8_t> bytes;
  std::string err;
  FrameSource::GrabResult r = FrameSource::GrabResult::kSkipped;
  for (int i = 0; i < 5 && r != FrameSource::GrabResult::kFrame; ++i)
    r = cap.grab(
        3000,
        [&](const std::uint8_t* d, std::size_t n, const FrameInfo& info)
        {
          bytes.assign(d, d + n);
          if (info_out)
            *info_out = info;
        },
        &err);
  EXPECT_EQ(r, FrameSource::GrabResult::kFrame) << err;
  return bytes;
}

TEST(Vivid, ZeroCopyFramesMatchTheCopyPath)
{
  REQUIRE_DEVICE("/dev/video4");
  // A still picture (colour bars, no text over them): every frame is the same, so
  // a frame through user memory must equal one through the mmap'd buffers, byte
  // for byte.
  CaptureConfig c = config("/dev/video4", 640, 480, "YUYV", 30.0);
  c.io_method = IoMethod::kMmap;
  V4L2Capture copying(c);
  ASSERT_EQ(copying.open(), "");
  ASSERT_EQ(copying.setControl("osd_text_mode", 2), "");  // "None"
  EXPECT_EQ(copying.ioMethod(), "mmap");
  ASSERT_EQ(copying.start(), "");
  FrameInfo mmap_info;
  grabOne(copying, &mmap_info);  // the first may predate the control
  const std::vector<std::uint8_t> reference = grabOne(copying, &mmap_info);
  EXPECT_FALSE(mmap_info.memory) << "mmap frames are lent for the callback only";
  copying.close();

  c.io_method = IoMethod::kUserptr;
  V4L2Capture zero_copy(c);
  ASSERT_EQ(zero_copy.open(), "");
  EXPECT_EQ(zero_copy.ioMethod(), "userptr");
  ASSERT_EQ(zero_copy.start(), "");
  for (int i = 0; i < 10; ++i)
  {
    const std::uint8_t* seen = nullptr;
    std::shared_ptr<FrameMemory> memory;
    std::vector<std::uint8_t> bytes;
    std::string err;
    ASSERT_EQ(zero_copy.grab(
                  3000,
                  [&](const std::uint8_t* d, std::size_t n, const FrameInfo& info)
                  {
                    seen = d;
                    memory = info.memory;
                    bytes.assign(d, d + n);
                  },
                  &err),
              FrameSource::GrabResult::kFrame)
        << err;
    ASSERT_TRUE(memory) << "a zero-copy frame comes with its memory";
    EXPECT_EQ(seen, memory->data()) << "the callback's bytes are the pooled memory itself";
    ASSERT_EQ(bytes.size(), reference.size());
    EXPECT_TRUE(bytes == reference) << "frame " << i << " differs from the mmap path's";
  }
  EXPECT_EQ(zero_copy.stats().oversized_buffers + zero_copy.stats().short_buffers, 0u);
  ASSERT_EQ(zero_copy.setControl("osd_text_mode", 0), "");  // back to vivid's default
}

TEST(Vivid, HeldFramesAreNeitherOverwrittenNorLost)
{
  REQUIRE_DEVICE("/dev/video4");
  // vivid writes a frame counter and the time over its picture, so every frame
  // differs: a held frame that the device wrote again would change.
  CaptureConfig c = config("/dev/video4", 640, 480, "YUYV", 30.0);
  c.io_method = IoMethod::kUserptr;
  c.buffers = 4;
  V4L2Capture cap(c);
  ASSERT_EQ(cap.open(), "");
  ASSERT_EQ(cap.setControl("osd_text_mode", 0), "");
  ASSERT_EQ(cap.start(), "");
  std::string err;
  // Hold one frame while 1 s of capture goes on.
  std::shared_ptr<FrameMemory> held;
  std::vector<std::uint8_t> held_copy;
  std::uint32_t held_sequence = 0;
  ASSERT_EQ(cap.grab(
                3000,
                [&](const std::uint8_t* d, std::size_t n, const FrameInfo& info)
                {
                  held = info.memory;
                  held_copy.assign(d, d + n);
                  held_sequence = info.sequence;
                },
                &err),
            FrameSource::GrabResult::kFrame)
      << err;
  ASSERT_TRUE(held);
  int frames = 0, differing = 0;
  std::vector<std::uint8_t> previous = held_copy;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (std::chrono::steady_clock::now() < until)
  {
    const auto r = cap.grab(
        3000,
        [&](const std::uint8_t* d, std::size_t n, const FrameInfo& info)
        {
          EXPECT_NE(d, held->data()) << "the held frame's memory was handed out again";
          EXPECT_GT(info.sequence, held_sequence);
          differing += std::vector<std::uint8_t>(d, d + n) != previous ? 1 : 0;
          previous.assign(d, d + n);
          ++frames;
        },
        &err);
    ASSERT_EQ(r, FrameSource::GrabResult::kFrame) << err;
  }
  EXPECT_GT(frames, 5) << "capture went on with the other buffers";
  EXPECT_GE(differing, frames - 1) << "vivid's frames differ (the check below depends on it)";
  EXPECT_TRUE(std::equal(held_copy.begin(), held_copy.end(), held->data())) << "the held frame changed";

  // Hold every buffer: capture has nothing to write into, the device drops frames,
  // and the frames held stay as they were.
  std::vector<std::shared_ptr<FrameMemory>> all{held};
  std::vector<std::vector<std::uint8_t>> copies{held_copy};
  for (int i = 0; i < 8 && all.size() < 4; ++i)
  {
    const auto r = cap.grab(
        3000,
        [&](const std::uint8_t* d, std::size_t n, const FrameInfo& info)
        {
          all.push_back(info.memory);
          copies.emplace_back(d, d + n);
        },
        &err);
    ASSERT_EQ(r, FrameSource::GrabResult::kFrame) << err;
  }
  ASSERT_EQ(all.size(), 4u);
  const std::uint64_t dropped_before = cap.stats().dropped;
  EXPECT_EQ(cap.grab(
                200, [](const std::uint8_t*, std::size_t, const FrameInfo&) {}, &err),
            FrameSource::GrabResult::kHeld);
  EXPECT_GE(cap.stats().held_waits, 1u);
  std::this_thread::sleep_for(std::chrono::seconds(1));
  for (std::size_t i = 0; i < all.size(); ++i)
    EXPECT_TRUE(std::equal(copies[i].begin(), copies[i].end(), all[i]->data())) << "held frame " << i << " changed";
  all.clear();
  held.reset();  // every buffer goes back to the device
  const auto r = cap.grab(
      3000, [](const std::uint8_t*, std::size_t, const FrameInfo&) {}, &err);
  ASSERT_EQ(r, FrameSource::GrabResult::kFrame) << err;
  // About 30 frames went by while nothing was queued: lost, and counted as lost.
  const std::uint64_t lost = cap.stats().dropped - dropped_before;
  EXPECT_GE(lost, 15u) << "frames dropped while every buffer was held were not counted";
  std::printf("vivid userptr: %d frames while one was held for 1 s; %llu lost while all 4 were held for 1 s\n", frames,
              static_cast<unsigned long long>(lost));
}

TEST(Vivid, FrameOutlivesItsCapture)
{
  REQUIRE_DEVICE("/dev/video4");
  CaptureConfig c = config("/dev/video4", 640, 480, "YUYV", 30.0);
  c.io_method = IoMethod::kUserptr;
  std::shared_ptr<FrameMemory> kept;
  std::vector<std::uint8_t> copy;
  {
    V4L2Capture cap(c);
    ASSERT_EQ(cap.open(), "");
    ASSERT_EQ(cap.start(), "");
    std::string err;
    ASSERT_EQ(cap.grab(
                  3000,
                  [&](const std::uint8_t* d, std::size_t n, const FrameInfo& info)
                  {
                    kept = info.memory;
                    copy.assign(d, d + n);
                  },
                  &err),
              FrameSource::GrabResult::kFrame)
        << err;
  }  // the capture is closed and gone; the frame stays readable and is freed by its holder
  ASSERT_TRUE(kept);
  EXPECT_TRUE(std::equal(copy.begin(), copy.end(), kept->data()));
  kept.reset();
}

// Unplugging removes vivid's device: the test puts it back (reloads vivid with the
// options the guest loaded it with), so it leaves the device as it found it and the
// other tests do not depend on running before it.
TEST(Vivid, DisconnectIsReportedAsGone)
{
  REQUIRE_DEVICE("/dev/video4");
  {
    V4L2Capture cap(config("/dev/video4", 640, 480, "YUYV", 30.0));
    ASSERT_EQ(cap.open(), "");
    ASSERT_EQ(cap.start(), "");
    std::string err;
    ASSERT_EQ(cap.grab(
                  3000, [](const std::uint8_t*, std::size_t, const FrameInfo&) {}, &err),
              FrameSource::GrabResult::kFrame)
        << err;
    // vivid's "Disconnect" button control emulates unplugging the device.
    ASSERT_EQ(cap.setControl("disconnect", 0), "");
    FrameSource::GrabResult r = FrameSource::GrabResult::kFrame;
    for (int i = 0; i < 10 && r != FrameSource::GrabResult::kGone; ++i)
      r = cap.grab(
          500, [](const std::uint8_t*, std::size_t, const FrameInfo&) {}, &err);
    EXPECT_EQ(r, FrameSource::GrabResult::kGone) << err;
    cap.close();
  }
  const char* opts = std::getenv("SERVOSILA_VIVID_OPTS");  // scripts/v4l2-guest sets it
  const std::string reload = std::string("modprobe -r vivid && modprobe vivid ") +
                             (opts != nullptr && *opts != '\0' ? opts : "n_devs=1 node_types=0x1 vid_cap_nr=4");
  ASSERT_EQ(std::system(reload.c_str()), 0) << reload;
  bool back = false;
  for (int i = 0; i < 50 && !back; ++i)
  {
    back = exists("/dev/video4");
    if (!back)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(back) << "/dev/video4 did not come back after: " << reload;
  V4L2Capture again(config("/dev/video4", 640, 480, "YUYV", 30.0));
  EXPECT_EQ(again.open(), "") << "the reloaded vivid";
}
