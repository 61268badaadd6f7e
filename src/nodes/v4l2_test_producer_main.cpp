// v4l2_test_producer: writes test frames into a V4L2 output device such as
// v4l2loopback, at a fixed rate. ROS-free; ignores ROS's name:=value arguments.
//   v4l2_test_producer --device /dev/video0 --format GRBG --width 744 --height 480
//                      --fps 30 [--duration S] [--priority N] [--pattern counter|blocks]
//                      [--file FRAMES.raw]
// --pattern counter (default): makeTestFrame, a counter and a position-dependent
// pattern, checkable byte for byte after a lossless path. --pattern blocks: the frame
// number as large blocks over a moving texture (drawFrameCode), readable after H.264
// with readFrameCode. --file F: the frames of a raw file (frames of exactly one frame's
// size, back to back, as rig_render writes them), looped.
// Frames are written at whole multiples of 1/fps on CLOCK_MONOTONIC. --priority
// runs the producer at SCHED_FIFO priority N, as a camera's own clock is not
// delayed by a busy CPU.
#include <sched.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "servosila_engineer/camera/frame_code.h"
#include "servosila_engineer/camera/pixel_format.h"
#include "servosila_engineer/camera/v4l2_output.h"

namespace
{
volatile std::sig_atomic_t g_stop = 0;
void onSignal(int)
{
  g_stop = 1;
}

struct Options
{
  std::string device = "/dev/video0", format = "YUYV", pattern = "counter", file;
  double width = 640, height = 480, fps = 30, duration = 0, priority = 0;
};

// Reads and checks the options; false (said on stderr) if they are unusable.
bool parseOptions(int argc, char** argv, Options* o)
{
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a.find(":=") != std::string::npos)
      continue;
    if (i + 1 >= argc)
    {
      std::fprintf(stderr, "v4l2_test_producer: missing value for %s\n", a.c_str());
      return false;
    }
    const char* v = argv[++i];
    if (a == "--device")
      o->device = v;
    else if (a == "--format")
      o->format = v;
    else if (a == "--width")
      o->width = std::atof(v);
    else if (a == "--height")
      o->height = std::atof(v);
    else if (a == "--fps")
      o->fps = std::atof(v);
    else if (a == "--duration")
      o->duration = std::atof(v);
    else if (a == "--priority")
      o->priority = std::atof(v);
    else if (a == "--pattern")
      o->pattern = v;
    else if (a == "--file")
      o->file = v;
    else
    {
      std::fprintf(stderr, "v4l2_test_producer: unknown option %s\n", a.c_str());
      return false;
    }
  }
  if (!(o->width >= 1 && o->height >= 1 && o->fps > 0 && o->fps <= 1000 && o->duration >= 0))
  {
    std::fprintf(stderr, "v4l2_test_producer: width, height >= 1, fps in (0, 1000], duration >= 0\n");
    return false;
  }
  if (o->pattern != "counter" && o->pattern != "blocks")
  {
    std::fprintf(stderr, "v4l2_test_producer: --pattern is counter or blocks, not %s\n", o->pattern.c_str());
    return false;
  }
  return true;
}

// SCHED_FIFO at priority (> 0); a refusal is reported and the producer goes on.
void raisePriority(double priority)
{
  if (priority > 0)
  {
    sched_param sp{};
    sp.sched_priority = static_cast<int>(priority);
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
      std::fprintf(stderr, "v4l2_test_producer: SCHED_FIFO %d: %s\n", sp.sched_priority, std::strerror(errno));
  }
}

// The frames of --file, each `size` bytes; empty (said on stderr) if the file is
// missing or not a whole number of frames.
std::vector<std::vector<std::uint8_t>> readFrames(const std::string& path, std::size_t size)
{
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in || all.empty() || size == 0 || all.size() % size != 0)
  {
    std::fprintf(stderr, "v4l2_test_producer: %s: %zu bytes is not a whole number of %zu-byte frames\n", path.c_str(),
                 all.size(), size);
    return {};
  }
  std::vector<std::vector<std::uint8_t>> frames;
  for (std::size_t at = 0; at < all.size(); at += size)
    frames.emplace_back(all.begin() + static_cast<std::ptrdiff_t>(at),
                        all.begin() + static_cast<std::ptrdiff_t>(at + size));
  return frames;
}

// Writes frames until a signal, --duration or a write error; the exit status.
int produce(servosila_engineer::camera::V4L2Output& out, const Options& o)
{
  const auto file_frames =
      o.file.empty() ? std::vector<std::vector<std::uint8_t>>() : readFrames(o.file, out.frameSize());
  if (!o.file.empty() && file_frames.empty())
    return 1;
  using namespace servosila_engineer::camera;
  const auto start = std::chrono::steady_clock::now();
  // Frames go out at whole multiples of the period on CLOCK_MONOTONIC, so producers
  // at the same rate (a stereo pair) write within a scheduling jitter of each other.
  const std::chrono::duration<double> period(1.0 / o.fps);
  const double t0 = std::ceil(std::chrono::duration<double>(start.time_since_epoch()).count() * o.fps) / o.fps;
  const auto origin = std::chrono::steady_clock::time_point(
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(t0)));
  std::this_thread::sleep_until(origin);
  std::uint32_t n = 0;
  const bool blocks = o.pattern == "blocks" && o.file.empty();
  TestFrameGenerator frames(blocks ? 0 : out.frameSize());
  std::vector<std::uint8_t> coded(blocks ? out.frameSize() : 0);
  while (!g_stop)
  {
    if (o.duration > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(o.duration))
      break;
    if (blocks)
      drawFrameCode(pixelFormatFromName(o.format), coded.data(), static_cast<std::uint32_t>(o.width),
                    static_cast<std::uint32_t>(o.height), n);
    const auto& frame = !file_frames.empty() ? file_frames[n % file_frames.size()] : blocks ? coded : frames.frame(n);
    ++n;
    const std::string we = out.write(frame.data(), frame.size());
    if (!we.empty())
    {
      std::fprintf(stderr, "v4l2_test_producer: %s\n", we.c_str());
      return 1;
    }
    std::this_thread::sleep_until(origin + std::chrono::duration_cast<std::chrono::steady_clock::duration>(n * period));
  }
  std::printf("v4l2_test_producer: %u frames written to %s\n", n, o.device.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  Options o;
  if (!parseOptions(argc, argv, &o))
    return 2;
  using namespace servosila_engineer::camera;
  V4L2Output out;
  const std::string e = out.open(o.device, static_cast<std::uint32_t>(o.width), static_cast<std::uint32_t>(o.height),
                                 pixelFormatFromName(o.format), o.fps);
  if (!e.empty())
  {
    std::fprintf(stderr, "v4l2_test_producer: %s\n", e.c_str());
    return 1;
  }
  raisePriority(o.priority);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::printf("v4l2_test_producer: %s %s %.0fx%.0f@%g, pattern %s\n", o.device.c_str(), o.format.c_str(), o.width,
              o.height, o.fps, o.pattern.c_str());
  std::fflush(stdout);
  return produce(out, o);
}
