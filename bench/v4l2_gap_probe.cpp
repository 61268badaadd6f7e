// v4l2_gap_probe: the zoom-camera loss study's instruments (bench/zoom_loss_study).
// ROS-free; ignores ROS's name:=value arguments.
//   v4l2_gap_probe capture --device /dev/video0 --format YUYV --width 1280 --height 720
//                          --fps 50 --seconds S [--priority N]
//     dequeues with the driver's own V4L2Capture and does nothing else with the frame;
//     prints one line per sequence gap: "gap <wall s> <frames lost> <ms since the
//     previous dequeue>", then "capture frames <n> lost <n> gaps <n> max_interval_ms <x>".
//   v4l2_gap_probe stall --seconds S [--priority N]
//     sleeps 2 ms at a time; prints "stall <wall s of the sleep> <ms late>" for every
//     wake-up more than 20 ms late. At SCHED_FIFO on a mostly idle core, such a late
//     wake-up means no CPU of the machine ran it: the whole machine stopped.
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "servosila_engineer/camera/pixel_format.h"
#include "servosila_engineer/camera/v4l2_capture.h"

namespace
{
// CLOCK_REALTIME, so the lines line up with the study's other readers (bash's
// EPOCHREALTIME); nothing steps the guest's clock during a study.
double wallNow()
{
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void setPriority(int priority)
{
  if (priority <= 0)
    return;
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
    std::fprintf(stderr, "v4l2_gap_probe: SCHED_FIFO %d: %s\n", priority, std::strerror(errno));
}

int stallProbe(double seconds)
{
  const double end = wallNow() + seconds;
  int stalls = 0;
  double worst = 0.0;
  while (true)
  {
    const double before = wallNow();
    if (before > end)
      break;
    const timespec d{0, 2000000};
    nanosleep(&d, nullptr);
    const double late_ms = (wallNow() - before) * 1e3 - 2.0;
    worst = std::max(worst, late_ms);
    if (late_ms > 20.0)
    {
      ++stalls;
      std::printf("stall %.6f %.1f\n", before, late_ms);
    }
  }
  std::printf("stall_probe stalls %d worst_ms %.1f\n", stalls, worst);
  return 0;
}

int captureProbe(const servosila_engineer::camera::CaptureConfig& config, double seconds)
{
  using servosila_engineer::camera::FrameSource;
  servosila_engineer::camera::V4L2Capture cap(config);
  std::string e = cap.open();
  if (e.empty())
    e = cap.start();
  if (!e.empty())
  {
    std::fprintf(stderr, "v4l2_gap_probe: %s\n", e.c_str());
    return 1;
  }
  const double end = wallNow() + seconds;
  double last_dequeue = 0.0, max_interval = 0.0;
  bool have = false;
  std::uint64_t frames = 0, lost = 0, gaps = 0;
  while (wallNow() < end)
  {
    std::string error;
    const auto r = cap.grab(
        1000, [](const std::uint8_t*, std::size_t, const servosila_engineer::camera::FrameInfo&) {}, &error);
    const double now = wallNow();
    if (r == FrameSource::GrabResult::kTimeout || r == FrameSource::GrabResult::kHeld ||
        r == FrameSource::GrabResult::kSkipped)
      continue;
    if (r == FrameSource::GrabResult::kError || r == FrameSource::GrabResult::kGone)
    {
      std::fprintf(stderr, "v4l2_gap_probe: %s\n", error.c_str());
      return 1;
    }
    ++frames;
    const auto st = cap.stats();  // the driver's own gap accounting
    const double interval_ms = have ? (now - last_dequeue) * 1e3 : 0.0;
    max_interval = std::max(max_interval, interval_ms);
    if (st.dropped > lost)  // a jump that lost nothing (a stale slot at the start) is not printed
    {
      std::printf("gap %.6f %llu %.1f\n", now, static_cast<unsigned long long>(st.dropped - lost), interval_ms);
      ++gaps;
    }
    lost = st.dropped;
    last_dequeue = now;
    have = true;
  }
  std::printf("capture frames %llu lost %llu gaps %llu max_interval_ms %.1f\n", static_cast<unsigned long long>(frames),
              static_cast<unsigned long long>(lost), static_cast<unsigned long long>(gaps), max_interval);
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  if (argc < 2 || (std::string(argv[1]) != "capture" && std::string(argv[1]) != "stall"))
  {
    std::fprintf(stderr,
                 "usage: v4l2_gap_probe capture|stall [--device D --format F --width W --height H --fps N] "
                 "--seconds S [--priority N]\n");
    return 2;
  }
  const std::string mode = argv[1];
  servosila_engineer::camera::CaptureConfig config;
  config.buffers = 8;
  double seconds = 10;
  int priority = 0;
  for (int i = 2; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a.find(":=") != std::string::npos)
      continue;
    if (i + 1 >= argc)
    {
      std::fprintf(stderr, "v4l2_gap_probe: missing value for %s\n", a.c_str());
      return 2;
    }
    const char* v = argv[++i];
    if (a == "--device")
      config.device = v;
    else if (a == "--format")
      config.fourcc = servosila_engineer::camera::pixelFormatFromName(v);
    else if (a == "--width")
      config.width = static_cast<std::uint32_t>(std::atoi(v));
    else if (a == "--height")
      config.height = static_cast<std::uint32_t>(std::atoi(v));
    else if (a == "--fps")
      config.fps = std::atof(v);
    else if (a == "--seconds")
      seconds = std::atof(v);
    else if (a == "--priority")
      priority = std::atoi(v);
    else
    {
      std::fprintf(stderr, "v4l2_gap_probe: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (!(seconds > 0 && seconds < 3600))
  {
    std::fprintf(stderr, "v4l2_gap_probe: --seconds in (0, 3600)\n");
    return 2;
  }
  setPriority(priority);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  return mode == "stall" ? stallProbe(seconds) : captureProbe(config, seconds);
}
