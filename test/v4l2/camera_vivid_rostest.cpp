// rostest on vivid, the kernel's virtual camera (inside scripts/v4l2-guest): V4L2
// controls at runtime through the driver's dynamic_reconfigure interface, checked
// on the device itself; the kernel's buffer stamps; and an unplug while idle (vivid's
// "Disconnect" control), noticed without streaming, then the replug, after which the
// controls are re-applied and capture resumes. The tests build on each other and
// run in order.
//
// Private parameters: device (/dev/video4), camera_ns (/vivid).
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include <dynamic_reconfigure/ConfigDescription.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <sensor_msgs/Image.h>

#include "servosila_engineer/camera/v4l2_capture.h"
#include "servosila_test/camera_helpers.h"
#include "servosila_test/wait_for.h"

using servosila_test::DiagnosticsWatch;
using servosila_test::waitFor;

namespace
{
// The device seen by the test on its own fd, independently of the driver.
class Device
{
public:
  explicit Device(const std::string& path) : fd_(::open(path.c_str(), O_RDWR | O_NONBLOCK)) {}
  ~Device()
  {
    if (fd_ >= 0)
      ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  /// The id of the control whose controlKey() is key, 0 if none.
  std::uint32_t find(const std::string& key) const
  {
    v4l2_query_ext_ctrl q{};
    q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
    while (ioctl(fd_, VIDIOC_QUERY_EXT_CTRL, &q) == 0)
    {
      if (servosila_engineer::camera::controlKey(q.name) == key)
        return q.id;
      q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
    }
    return 0;
  }
  bool get(const std::string& key, int* value) const
  {
    v4l2_control c{};
    c.id = find(key);
    if (c.id == 0 || ioctl(fd_, VIDIOC_G_CTRL, &c) != 0)
      return false;
    *value = c.value;
    return true;
  }
  bool set(const std::string& key, int value) const
  {
    v4l2_control c{};
    c.id = find(key);
    c.value = value;
    return c.id != 0 && ioctl(fd_, VIDIOC_S_CTRL, &c) == 0;
  }

private:
  int fd_;
};

class VividTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    ros::NodeHandle p("~");
    p.param<std::string>("device", device_, "/dev/video4");
    p.param<std::string>("camera_ns", ns_, "/vivid");
    watch_.reset(new DiagnosticsWatch(nh_));
    spinner_.reset(new ros::AsyncSpinner(2));
    spinner_->start();
    diag_ = ns_.substr(1) + "/driver: capture";
  }
  void TearDown() override { spinner_->stop(); }

  bool setInts(const std::vector<std::pair<std::string, int>>& values, dynamic_reconfigure::Config* result)
  {
    dynamic_reconfigure::Reconfigure srv;
    for (const auto& v : values)
    {
      dynamic_reconfigure::IntParameter i;
      i.name = v.first;
      i.value = v.second;
      srv.request.config.ints.push_back(i);
    }
    if (!ros::service::call(ns_ + "/driver/set_parameters", srv))
      return false;
    *result = srv.response.config;
    return true;
  }
  static int intOf(const dynamic_reconfigure::Config& c, const std::string& name)
  {
    for (const auto& i : c.ints)
      if (i.name == name)
        return i.value;
    return -1;
  }
  std::string state() { return watch_->get(diag_).values["state"]; }

  ros::NodeHandle nh_;
  std::string device_, ns_, diag_;
  std::unique_ptr<DiagnosticsWatch> watch_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
};

}  // namespace

TEST_F(VividTest, ControlsAreDescribedAndSetAtRuntime)
{
  ASSERT_TRUE(waitFor([&] { return state() == "idle"; }, 60.0)) << watch_->get(diag_).message;
  std::mutex m;
  dynamic_reconfigure::ConfigDescriptionConstPtr d;
  ros::Subscriber sub = nh_.subscribe<dynamic_reconfigure::ConfigDescription>(
      ns_ + "/driver/parameter_descriptions", 1,
      [&](const dynamic_reconfigure::ConfigDescriptionConstPtr& msg)
      {
        std::lock_guard<std::mutex> l(m);
        if (!msg->groups.empty() && !msg->groups[0].parameters.empty())
          d = msg;
      });
  ASSERT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(m);
        return d != nullptr;
      },
      10.0))
      << "no parameter_descriptions with controls";
  std::lock_guard<std::mutex> l(m);
  bool brightness = false, menu = false;
  for (const auto& p : d->groups[0].parameters)
  {
    brightness = brightness || (p.name == "brightness" && p.type == "int");
    menu = menu || p.edit_method.find("'enum'") != std::string::npos;
  }
  EXPECT_TRUE(brightness) << "brightness is not described";
  EXPECT_TRUE(menu) << "no menu control described as an enum";
  EXPECT_EQ(intOf(d->min, "brightness"), 0);
  EXPECT_EQ(intOf(d->max, "brightness"), 255);

  dynamic_reconfigure::Config now;
  ASSERT_TRUE(setInts({{"brightness", 200}, {"contrast", 100}}, &now));
  EXPECT_EQ(intOf(now, "brightness"), 200);
  EXPECT_EQ(intOf(now, "contrast"), 100);
  Device dev(device_);
  ASSERT_TRUE(dev.ok());
  int v = -1;
  ASSERT_TRUE(dev.get("brightness", &v));
  EXPECT_EQ(v, 200) << "the device did not get the new brightness";
  int param = -1;
  EXPECT_TRUE(nh_.getParam(ns_ + "/driver/controls/brightness", param));
  EXPECT_EQ(param, 200);
  // Out of range and unknown: refused, nothing else changes, the node keeps going.
  ASSERT_TRUE(setInts({{"brightness", 300}, {"no_such_control", 1}}, &now));
  EXPECT_EQ(intOf(now, "brightness"), 200);
  ASSERT_TRUE(dev.get("brightness", &v));
  EXPECT_EQ(v, 200);
}

TEST_F(VividTest, StreamsWithKernelStamps)
{
  std::mutex m;
  std::vector<double> stamps, receipt;
  ros::Subscriber sub = nh_.subscribe<sensor_msgs::Image>(ns_ + "/image_raw", 10,
                                                          [&](const sensor_msgs::ImageConstPtr& img)
                                                          {
                                                            std::lock_guard<std::mutex> l(m);
                                                            stamps.push_back(img->header.stamp.toSec());
                                                            receipt.push_back(ros::WallTime::now().toSec());
                                                          });
  ASSERT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(m);
        return stamps.size() >= 20;
      },
      30.0));
  // vivid takes USERPTR: the driver publishes the memory the device wrote, copying
  // nothing (reported by its diagnostics while the subscriber above streams).
  EXPECT_TRUE(waitFor(
      [&]
      {
        auto v = watch_->get(diag_).values;
        return v["capture I/O"] == "userptr (zero-copy)" && v["bytes copied per frame"] == "0" &&
               v["state"] == "streaming";
      },
      10.0))
      << "capture I/O '" << watch_->get(diag_).values["capture I/O"] << "', bytes copied per frame '"
      << watch_->get(diag_).values["bytes copied per frame"] << "'";
  std::lock_guard<std::mutex> l(m);
  for (std::size_t i = 1; i < stamps.size(); ++i)
    EXPECT_GT(stamps[i], stamps[i - 1]);
  // vivid's own frame-time model runs up to a frame ahead under emulation (see
  // v4l2_capture_test); years off would mean a wrong clock.
  EXPECT_GT(receipt.back() - stamps.back(), -0.1);
  EXPECT_LT(receipt.back() - stamps.back(), 0.5);
}

TEST_F(VividTest, UnplugWhileIdleIsNoticedAndReplugResumes)
{
  ASSERT_TRUE(waitFor([&] { return state() == "idle"; }, 20.0)) << watch_->get(diag_).message;
  const long reconnects0 = std::atol(watch_->get(diag_).values["reconnects"].c_str());
  {
    Device dev(device_);
    ASSERT_TRUE(dev.ok());
    // Changed behind the driver's back: the reconnect must restore the driver's 200.
    ASSERT_TRUE(dev.set("brightness", 50));
    // vivid's "Disconnect" unregisters the device while any fd is open and
    // re-registers it when the last one closes: an unplug followed by a replug.
    ASSERT_TRUE(dev.set("disconnect", 0)) << "vivid has no Disconnect control";
  }
  // Nobody subscribes, nothing streams: the idle probe must notice, and reopen.
  EXPECT_TRUE(waitFor([&] { return std::atol(watch_->get(diag_).values["reconnects"].c_str()) > reconnects0; }, 10.0))
      << "the unplug was not noticed while idle: " << watch_->get(diag_).message;
  const std::string last_error = watch_->get(diag_).values["last error"];
  EXPECT_NE(last_error.find("while idle"), std::string::npos) << last_error;
  ASSERT_TRUE(waitFor([&] { return state() == "idle"; }, 20.0)) << watch_->get(diag_).message;
  int v = -1;
  {
    Device dev(device_);
    ASSERT_TRUE(dev.get("brightness", &v));
  }
  EXPECT_EQ(v, 200) << "the runtime control was not re-applied after the reconnect";
  std::atomic<int> frames{0};
  ros::Subscriber sub =
      nh_.subscribe<sensor_msgs::Image>(ns_ + "/image_raw", 10, [&](const sensor_msgs::ImageConstPtr&) { ++frames; });
  EXPECT_TRUE(waitFor([&] { return frames > 5; }, 30.0)) << "capture did not resume";
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "camera_vivid_rostest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
