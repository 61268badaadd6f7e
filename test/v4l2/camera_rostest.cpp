// rostest on real V4L2 devices (inside scripts/v4l2-guest): the camera driver (node
// or nodelet) captures from a v4l2loopback device that this test feeds with its
// own producer (v4l2_test_producer, a child process, so it can be "unplugged").
//
// Private parameters: producer (path of v4l2_test_producer), device, pixel_format,
// width, height, fps, camera_ns (namespace of the camera under test, with
// image_raw), replay_file (replay mode: no device, the camera replays a file this
// test writes), camera_diag, bad_camera_diag and format_camera_diag (diagnostic
// status names of the camera, of a camera given a bad device path and of one asking
// its device for a format it does not offer).
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "servosila_engineer/camera/v4l2_output.h"
#include "servosila_test/camera_helpers.h"
#include "servosila_test/wait_for.h"

using servosila_test::Diag;
using servosila_test::DiagnosticsWatch;
using servosila_test::Producer;
using servosila_test::waitFor;

namespace
{
class CameraTest : public ::testing::Test
{
protected:
  static void SetUpTestCase()
  {
    ros::NodeHandle p("~");
    p.param<std::string>("producer", producer_exe_, SERVOSILA_PRODUCER_EXE);
    p.param<std::string>("device", device_, "/dev/video0");
    p.param<std::string>("pixel_format", format_, "GRBG");
    p.param<std::string>("encoding", encoding_, "bayer_grbg8");
    p.param("width", width_, 744);
    p.param("height", height_, 480);
    p.param("fps", fps_, 30.0);
    // Frames the producer wrote that may be missing from 60 (the V4L2 test machine's
    // emulated CPU; 0 elsewhere).
    p.param("max_missing", max_missing_, 0);
    p.param<std::string>("camera_ns", camera_ns_, "/camera");
    p.param<std::string>("camera_diag", camera_diag_, "camera/driver: capture");
    p.param<std::string>("bad_camera_diag", bad_camera_, "bad/driver: capture");
    p.getParam("replay_file", replay_file_);
    p.getParam("format_camera_diag", format_camera_);
    if (replay_file_.empty())
    {
      startProducer();
    }
    else
    {
      writeReplayFile();
    }
  }

  // Replay mode (no devices): the camera replays this file, written here; the
  // driver retries until it appears. Enough distinct frames that no test wraps.
  static void writeReplayFile()
  {
    const std::string tmp = replay_file_ + ".part";
    {
      std::ofstream f(tmp, std::ios::binary);
      const std::size_t size = static_cast<std::size_t>(width_) * height_;  // 8-bit Bayer
      for (std::uint32_t i = 0; i < 600; ++i)
      {
        const auto frame = servosila_engineer::camera::makeTestFrame(size, i);
        f.write(reinterpret_cast<const char*>(frame.data()), static_cast<std::streamsize>(frame.size()));
      }
    }
    ASSERT_EQ(std::rename(tmp.c_str(), replay_file_.c_str()), 0);
  }
  static void TearDownTestCase()
  {
    stopProducer();
    if (!replay_file_.empty())
      std::remove(replay_file_.c_str());
  }

  static void startProducer()
  {
    if (!producer_)
      producer_.reset(new Producer(producer_exe_, device_, format_, width_, height_, fps_));
    ASSERT_TRUE(producer_->start());
  }
  static void stopProducer()
  {
    if (producer_)
      producer_->stop();
  }

  void SetUp() override
  {
    ros::NodeHandle nh;
    watch_.reset(new DiagnosticsWatch(nh));
    spinner_.reset(new ros::AsyncSpinner(2));
    spinner_->start();
  }
  void TearDown() override { spinner_->stop(); }

  Diag diag(const std::string& name) { return watch_->get(name); }

  static std::string producer_exe_, device_, format_, encoding_, camera_ns_, camera_diag_, bad_camera_, replay_file_,
      format_camera_;
  static int width_, height_, max_missing_;
  static double fps_;
  static std::unique_ptr<Producer> producer_;

  std::unique_ptr<DiagnosticsWatch> watch_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
};

std::string CameraTest::producer_exe_, CameraTest::device_, CameraTest::format_, CameraTest::encoding_,
    CameraTest::camera_ns_, CameraTest::camera_diag_, CameraTest::bad_camera_, CameraTest::replay_file_,
    CameraTest::format_camera_;
int CameraTest::width_ = 0, CameraTest::height_ = 0, CameraTest::max_missing_ = 0;
double CameraTest::fps_ = 0;
std::unique_ptr<Producer> CameraTest::producer_;

struct Received
{
  std::mutex mutex;
  std::vector<sensor_msgs::ImageConstPtr> images;
  std::vector<double> receipt;  // wall time
  int infos = 0;
};

}  // namespace

TEST_F(CameraTest, LazyIdleThenFirstFrameFast)
{
  const std::string name = camera_diag_;
  ASSERT_TRUE(waitFor([&] { return diag(name).values["state"] == "idle"; }, 60.0))
      << "state " << diag(name).values["state"] << ": " << diag(name).message;
  const std::string published_before = diag(name).values["frames published"];
  EXPECT_EQ(published_before, "0") << "frames were captured while nobody subscribed";
  Received rx;
  ros::NodeHandle nh;
  const ros::WallTime t_sub = ros::WallTime::now();
  ros::Subscriber sub = nh.subscribe<sensor_msgs::Image>(camera_ns_ + "/image_raw", 5,
                                                         [&](const sensor_msgs::ImageConstPtr& m)
                                                         {
                                                           std::lock_guard<std::mutex> l(rx.mutex);
                                                           rx.images.push_back(m);
                                                           rx.receipt.push_back(ros::WallTime::now().toSec());
                                                         });
  ASSERT_TRUE(waitFor([&] { return sub.getNumPublishers() > 0; }, 10.0));
  const ros::WallTime t_connected = ros::WallTime::now();
  ASSERT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(rx.mutex);
        return !rx.images.empty();
      },
      10.0));
  const double first = rx.receipt.front() - t_connected.toSec();
  std::printf("first frame %.1f ms after the subscription connected (%.1f ms after subscribe())\n", first * 1000,
              (rx.receipt.front() - t_sub.toSec()) * 1000);
  EXPECT_LT(first, 0.2);
  EXPECT_TRUE(waitFor([&] { return diag(name).values["state"] == "streaming"; }, 5.0));
  sub.shutdown();
  EXPECT_TRUE(waitFor([&] { return diag(name).values["state"] == "idle"; }, 10.0)) << "no STREAMOFF after the "
                                                                                      "last subscriber left";
}

TEST_F(CameraTest, PixelExactFramesEncodingAndStamps)
{
  Received rx;
  ros::NodeHandle nh;
  ros::Subscriber sub = nh.subscribe<sensor_msgs::Image>(camera_ns_ + "/image_raw", 100,
                                                         [&](const sensor_msgs::ImageConstPtr& m)
                                                         {
                                                           std::lock_guard<std::mutex> l(rx.mutex);
                                                           rx.images.push_back(m);
                                                           rx.receipt.push_back(ros::WallTime::now().toSec());
                                                         });
  ros::Subscriber info = nh.subscribe<sensor_msgs::CameraInfo>(camera_ns_ + "/camera_info", 100,
                                                               [&](const sensor_msgs::CameraInfoConstPtr&)
                                                               {
                                                                 std::lock_guard<std::mutex> l(rx.mutex);
                                                                 ++rx.infos;
                                                               });
  const int n = static_cast<int>(2 * fps_);
  ASSERT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(rx.mutex);
        return static_cast<int>(rx.images.size()) >= n;
      },
      30.0));
  std::lock_guard<std::mutex> l(rx.mutex);
  std::vector<std::int64_t> counters;
  for (std::size_t i = 0; i < rx.images.size(); ++i)
  {
    const auto& m = *rx.images[i];
    ASSERT_EQ(m.encoding, encoding_);
    ASSERT_EQ(static_cast<int>(m.width), width_);
    ASSERT_EQ(static_cast<int>(m.height), height_);
    ASSERT_EQ(m.data.size(), static_cast<std::size_t>(m.step) * m.height);
    const std::int64_t c = servosila_engineer::camera::checkTestFrame(m.data.data(), m.data.size());
    EXPECT_GE(c, 0) << "frame " << i << " is not pixel-exact";
    counters.push_back(c);
    const double delay = rx.receipt[i] - m.header.stamp.toSec();
    EXPECT_GE(delay, 0.0) << "stamp in the future";
    EXPECT_LT(delay, 0.5) << "stamp is not the capture time";
    if (i > 0)
    {
      EXPECT_GT(m.header.stamp, rx.images[i - 1]->header.stamp);
      EXPECT_GT(c, counters[i - 1]);
    }
  }
  EXPECT_GT(rx.infos, n / 2);
  const double span = (rx.images.back()->header.stamp - rx.images.front()->header.stamp).toSec();
  const double rate = (rx.images.size() - 1) / span;
  EXPECT_NEAR(rate, fps_, 0.2 * fps_);
  const std::int64_t gaps = counters.back() - counters.front() + 1 - static_cast<std::int64_t>(counters.size());
  std::printf("%zu frames at %.2f fps, %lld missing from the producer's sequence (driver: %s dropped in capture)\n",
              counters.size(), rate, static_cast<long long>(gaps), diag(camera_diag_).values["dropped frames"].c_str());
  EXPECT_GE(gaps, 0);
  EXPECT_LE(gaps, max_missing_) << "frames missing from the producer's sequence";
  // The copy path (v4l2loopback refuses USERPTR; a replay file is read into memory):
  // one copy per frame, counted by the driver.
  auto v = diag(camera_diag_).values;
  EXPECT_EQ(v["capture I/O"], replay_file_.empty() ? "mmap + one copy" : "replay + one copy");
  EXPECT_EQ(v["bytes copied per frame"], std::to_string(rx.images.back()->data.size()));
}

TEST_F(CameraTest, UnplugAndReplugRecovers)
{
  if (!replay_file_.empty())
  {
    GTEST_SKIP() << "replay mode: there is no device to unplug (the V4L2 tier covers it)";
  }
  const std::string name = camera_diag_;
  Received rx;
  ros::NodeHandle nh;
  ros::Subscriber sub = nh.subscribe<sensor_msgs::Image>(camera_ns_ + "/image_raw", 5,
                                                         [&](const sensor_msgs::ImageConstPtr& m)
                                                         {
                                                           std::lock_guard<std::mutex> l(rx.mutex);
                                                           rx.images.push_back(m);
                                                         });
  ASSERT_TRUE(waitFor([&] { return diag(name).values["state"] == "streaming"; }, 20.0));
  const long reconnects0 = std::atol(diag(name).values["reconnects"].c_str());
  stopProducer();  // the loopback device loses its writer: no more frames
  EXPECT_TRUE(waitFor([&] { return diag(name).values["state"] == "disconnected"; }, 20.0)) << diag(name).message;
  EXPECT_EQ(diag(name).level, 2);
  startProducer();
  ASSERT_TRUE(waitFor([&] { return diag(name).values["state"] == "streaming"; }, 30.0)) << diag(name).message;
  EXPECT_GT(std::atol(diag(name).values["reconnects"].c_str()), reconnects0);
  std::size_t before = 0;
  {
    std::lock_guard<std::mutex> l(rx.mutex);
    before = rx.images.size();
  }
  EXPECT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(rx.mutex);
        return rx.images.size() > before + 5;
      },
      20.0))
      << "capture did not resume";
}

TEST_F(CameraTest, BadDevicePathIsReportedAndRetried)
{
  const std::string name = bad_camera_;
  ASSERT_TRUE(waitFor([&] { return diag(name).level == 2; }, 60.0)) << "no error diagnostics from " << name;
  const Diag d = diag(name);
  EXPECT_NE(d.message.find("/dev/video_missing"), std::string::npos) << d.message;
  EXPECT_NE(d.message.find("No such file"), std::string::npos) << d.message;
  // Still alive: its diagnostics keep coming.
  watch_->forget(name);
  EXPECT_TRUE(waitFor([&] { return diag(name).level == 2; }, 10.0)) << "the node stopped publishing";
}

TEST_F(CameraTest, UnsupportedFormatIsReportedAndRetried)
{
  if (format_camera_.empty())
  {
    GTEST_SKIP() << "no camera with a format its device does not offer in this launch (replay mode)";
  }
  const std::string name = format_camera_;
  ASSERT_TRUE(waitFor([&] { return diag(name).level == 2; }, 60.0)) << "no error diagnostics from " << name;
  const Diag d = diag(name);
  EXPECT_NE(d.message.find("Y16"), std::string::npos) << "the request is not named: " << d.message;
  EXPECT_NE(d.message.find("the device offers YUYV"), std::string::npos) << d.message;
  watch_->forget(name);
  EXPECT_TRUE(waitFor([&] { return diag(name).level == 2; }, 10.0)) << "the camera stopped reporting";
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "camera_rostest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
