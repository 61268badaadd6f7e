// rostest on real V4L2 devices (inside scripts/v4l2-guest): launch/cameras.launch with
// config/cameras.yaml, all four cameras at once in one nodelet manager, each fed by
// its own v4l2_test_producer at the configured format, size and rate. Checks every
// camera's rate, that no frame is missing from the producers' counters, pixel-exact
// content, the drivers' drop counters, and the stereo skew report. The frames are
// checked by servosila_engineer/ImageStats in the cameras' manager (as processing
// nodelets on the robot get them: no copy, no serialisation).
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "servosila_test/camera_helpers.h"
#include "servosila_test/wait_for.h"

using servosila_test::Diag;
using servosila_test::DiagnosticsWatch;
using servosila_test::Producer;
using servosila_test::waitFor;

namespace
{
struct Camera
{
  std::string ns, device, format;
  int width = 0, height = 0;
  double fps = 0;
  std::unique_ptr<Producer> producer;
};

std::string diagName(const std::string& ns, const std::string& what)
{
  return ns.substr(1) + "/driver: " + what;  // diagnostic_updater drops the leading '/'
}

std::string statsName(const std::string& ns)
{
  return "image_stats: " + ns + "/image_raw";
}

double num(const Diag& d, const std::string& key)
{
  const auto it = d.values.find(key);
  return it == d.values.end() ? -1.0 : std::atof(it->second.c_str());
}

}  // namespace

TEST(FourCameras, AllStreamAtTheirRatesWithoutDrops)
{
  ros::NodeHandle nh, p("~");
  std::string producer_exe = SERVOSILA_PRODUCER_EXE;
  p.getParam("producer", producer_exe);
  double seconds = 6.0;
  p.getParam("seconds", seconds);
  int producer_priority = 0;
  p.getParam("producer_priority", producer_priority);
  // The share of frames that may go missing: 0 on a real machine. Under software
  // emulation a capture thread is sometimes late by more than the 2 frames that
  // v4l2loopback lets a reader fall behind (test/v4l2/cameras_four.test).
  double max_missing = 0.0;
  p.getParam("max_missing_fraction", max_missing);
  // The rate is the producer's as much as the driver's: under emulation the zoom
  // camera's producer (92 MB/s of writes) has been seen to manage only 35 of its 50 fps.
  double rate_tolerance = 0.1;
  p.getParam("rate_tolerance", rate_tolerance);
  DiagnosticsWatch watch(nh);
  ros::AsyncSpinner spinner(2);
  spinner.start();

  std::vector<std::unique_ptr<Camera>> cameras;
  for (const char* ns : {"/front_zoom", "/stereo/left", "/stereo/right", "/rear"})
  {
    std::unique_ptr<Camera> c(new Camera);
    c->ns = ns;
    const std::string d = std::string(ns) + "/driver/";
    ASSERT_TRUE(nh.getParam(d + "device", c->device)) << d << "device";
    ASSERT_TRUE(nh.getParam(d + "pixel_format", c->format));
    ASSERT_TRUE(nh.getParam(d + "width", c->width));
    ASSERT_TRUE(nh.getParam(d + "height", c->height));
    ASSERT_TRUE(nh.getParam(d + "fps", c->fps));
    c->producer.reset(new Producer(producer_exe, c->device, c->format, c->width, c->height, c->fps, producer_priority));
    ASSERT_TRUE(c->producer->start()) << c->device;
    cameras.push_back(std::move(c));
  }
  // image_stats (in the cameras' manager) subscribes to all four, so all stream.
  for (auto& c : cameras)
  {
    ASSERT_TRUE(waitFor([&] { return num(watch.get(statsName(c->ns)), "frames") > 10; }, 60.0))
        << c->ns << ": no frames; " << watch.get(diagName(c->ns, "capture")).message;
  }
  std::vector<Diag> stats0, capture0;
  for (auto& c : cameras)
  {
    stats0.push_back(watch.get(statsName(c->ns)));
    capture0.push_back(watch.get(diagName(c->ns, "capture")));
  }
  ros::WallDuration(seconds).sleep();
  // The stereo skew report of the right camera against the left (the last window).
  const std::string skew_name = diagName("/stereo/right", "stereo skew");
  watch.forget(skew_name);
  EXPECT_TRUE(waitFor([&] { return num(watch.get(skew_name), "pairs") > 0; }, 10.0))
      << "no stereo skew report with pairs: " << watch.get(skew_name).message;
  const Diag skew = watch.get(skew_name);

  std::printf("%-14s %-5s %9s %8s %8s %7s %7s %5s %9s %9s\n", "camera", "fmt", "size", "fps", "frames", "missing",
              "dropped", "bad", "lat p50", "lat p99");
  for (std::size_t i = 0; i < cameras.size(); ++i)
  {
    const Camera& c = *cameras[i];
    const Diag s1 = watch.get(statsName(c.ns)), c1 = watch.get(diagName(c.ns, "capture"));
    const double frames = num(s1, "frames") - num(stats0[i], "frames");
    const double span = num(s1, "last stamp") - num(stats0[i], "last stamp");
    const double rate = span > 0 ? frames / span : 0.0;
    const double missing = num(s1, "missing") - num(stats0[i], "missing");
    const double bad = num(s1, "bad") - num(stats0[i], "bad");
    const double dropped = num(c1, "dropped frames") - num(capture0[i], "dropped frames");
    std::printf("%-14s %-5s %4dx%-4d %8.2f %8.0f %7.0f %7.0f %5.0f %6.2f ms %6.2f ms\n", c.ns.c_str(), c.format.c_str(),
                c.width, c.height, rate, frames, missing, dropped, bad, num(s1, "latency p50 (ms)"),
                num(s1, "latency p99 (ms)"));
    EXPECT_NEAR(rate, c.fps, rate_tolerance * c.fps) << c.ns;
    EXPECT_LE(missing, max_missing * (frames + missing)) << c.ns << ": frames missing from the producer's sequence";
    EXPECT_EQ(bad, 0) << c.ns << ": frames that are not pixel-exact";
    EXPECT_LE(dropped, max_missing * (frames + missing))
        << c.ns << ": the driver counted dropped frames ("
        << num(c1, "sequence gaps") - num(capture0[i], "sequence gaps") << " gaps, the last "
        << (c1.values.count("last sequence gap") ? c1.values.at("last sequence gap") : "?") << ")";
  }
  std::printf("stereo skew (right - left): %.0f pairs, mean |skew| %.3f ms, max %.3f ms, limit %.3f ms: %s\n",
              num(skew, "pairs"), num(skew, "mean |skew| (ms)"), num(skew, "max |skew| (ms)"), num(skew, "limit (ms)"),
              skew.message.c_str());
  // Paired frames are within half a period (16.7 ms) of each other; the producers
  // write on the same 1/30 s grid, so the mean is scheduling jitter (camera_adapter_test
  // checks the pairing itself).
  EXPECT_LT(num(skew, "mean |skew| (ms)"), 500.0 / 30.0);
  for (auto& c : cameras)
    c->producer->stop();
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "cameras_four_rostest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
