// Every encoding the camera driver publishes, decoded by stock cv_bridge (what
// image_view, rqt_image_view and most ROS tools use) with the colours of a known
// test frame right. The driver replays files (camera_encodings.test) that this test
// writes from one picture: four blocks of known colours (grey levels for the mono
// formats), in every pixel format the driver takes. yuv422_yuy2, which Debian 12's
// cv_bridge does not know, is checked for exact bytes, and its image_color for colours.
#include <cv_bridge/cv_bridge.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "servosila_engineer/image/convert.h"

namespace
{
const int kW = 64, kH = 32, kBlock = 16;
// Not saturated, so the YUV round trip does not clip.
const unsigned char kColours[4][3] = {{200, 40, 40}, {40, 200, 40}, {40, 40, 200}, {220, 220, 220}};
const unsigned char kGrey[4] = {30, 90, 150, 210};
const unsigned short kGrey16[4] = {1000, 20000, 40000, 60000};

int blockOf(int x)
{
  return x / kBlock;
}

std::vector<std::uint8_t> rgbPicture()
{
  std::vector<std::uint8_t> rgb(kW * kH * 3);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      for (int c = 0; c < 3; ++c)
        rgb[(y * kW + x) * 3 + c] = kColours[blockOf(x)][c];
  return rgb;
}

// The channel (0 R, 1 G, 2 B) at (x, y) of a 2x2 Bayer pattern named by its rows.
int bayerChannel(const std::string& pattern, int x, int y)
{
  const char c = pattern[(y % 2) * 2 + (x % 2)];
  return c == 'R' ? 0 : c == 'G' ? 1 : 2;
}

std::vector<std::uint8_t> frameIn(const std::string& format)
{
  const std::vector<std::uint8_t> rgb = rgbPicture();
  std::vector<std::uint8_t> out;
  if (format == "YUYV" || format == "UYVY")
  {
    EXPECT_EQ(servosila_engineer::image::rgbToYuyv(rgb.data(), kW, kH, kW * 3, 3, &out), "");
    if (format == "UYVY")
      servosila_engineer::image::yuyvToUyvy(out.data(), out.data(), out.size());
  }
  else if (format == "GRBG" || format == "RGGB" || format == "BGGR" || format == "GBRG")
  {
    out.resize(kW * kH);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        out[y * kW + x] = rgb[(y * kW + x) * 3 + bayerChannel(format, x, y)];
  }
  else if (format == "GREY")
  {
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        out.push_back(kGrey[blockOf(x)]);
  }
  else if (format == "Y16 ")
  {
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
      {
        out.push_back(static_cast<std::uint8_t>(kGrey16[blockOf(x)] & 0xff));  // little-endian, as V4L2's Y16
        out.push_back(static_cast<std::uint8_t>(kGrey16[blockOf(x)] >> 8));
      }
  }
  else if (format == "RGB3")
  {
    out = rgb;
  }
  else if (format == "BGR3")
  {
    out = rgb;
    for (std::size_t i = 0; i < out.size(); i += 3)
      std::swap(out[i], out[i + 2]);
  }
  return out;
}

class EncodingsTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    spinner_.reset(new ros::AsyncSpinner(2));
    spinner_->start();
    diag_sub_ = nh_.subscribe("/diagnostics", 50, &EncodingsTest::onDiag, this);
  }
  // No callback may run once the members it uses are being destroyed.
  void TearDown() override
  {
    spinner_->stop();
    diag_sub_.shutdown();
  }

  sensor_msgs::ImageConstPtr waitImage(const std::string& topic, double timeout = 20.0)
  {
    sensor_msgs::ImageConstPtr got;
    std::mutex m;
    ros::Subscriber s = nh_.subscribe<sensor_msgs::Image>(topic, 2,
                                                          [&](const sensor_msgs::ImageConstPtr& msg)
                                                          {
                                                            std::lock_guard<std::mutex> l(m);
                                                            got = msg;
                                                          });
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(timeout);
    while (ros::ok() && ros::WallTime::now() < until)
    {
      {
        std::lock_guard<std::mutex> l(m);
        if (got)
          return got;
      }
      ros::WallDuration(0.02).sleep();
    }
    return got;
  }

  void onDiag(const diagnostic_msgs::DiagnosticArray::ConstPtr& msg)
  {
    std::lock_guard<std::mutex> l(diag_mutex_);
    for (const auto& s : msg->status)
      for (const auto& kv : s.values)
        diag_[s.name + "/" + kv.key] = kv.value;
  }

  // A diagnostic value of the camera in namespace ns ("" if none yet).
  std::string diag(const std::string& ns, const std::string& key)
  {
    std::lock_guard<std::mutex> l(diag_mutex_);
    for (const auto& kv : diag_)
      if (kv.first.find(ns + "/") != std::string::npos && kv.first.size() > key.size() &&
          kv.first.compare(kv.first.size() - key.size(), key.size(), key) == 0)
        return kv.second;
    return std::string();
  }

  ros::NodeHandle nh_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::Subscriber diag_sub_;
  std::mutex diag_mutex_;
  std::map<std::string, std::string> diag_;
};

// cv_bridge's rgb8 picture of msg: each block's centre within `tolerance` of its colour.
void expectColours(const sensor_msgs::ImageConstPtr& msg, int tolerance, const std::string& what)
{
  cv_bridge::CvImageConstPtr cv;
  try
  {
    cv = cv_bridge::toCvCopy(msg, "rgb8");
  }
  catch (const std::exception& e)
  {
    ADD_FAILURE() << what << ": cv_bridge cannot decode " << msg->encoding << ": " << e.what();
    return;
  }
  ASSERT_EQ(cv->image.cols, kW) << what;
  ASSERT_EQ(cv->image.rows, kH) << what;
  for (int b = 0; b < 4; ++b)
  {
    const cv::Vec3b p = cv->image.at<cv::Vec3b>(kH / 2, b * kBlock + kBlock / 2);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(p[c], kColours[b][c], tolerance)
          << what << " (" << msg->encoding << "): block " << b << " channel " << c;
  }
}

struct Camera
{
  const char* ns;
  const char* format;  // the replayed file's pixel format
  const char* encoding;
};

// camera_encodings.test starts a driver per entry, replaying $(TMPDIR)/servosila_enc_<ns>.raw
const Camera kCameras[] = {
    {"yuyv", "YUYV", "yuv422_yuy2"}, {"yuyv_as_uyvy", "YUYV", "yuv422"},
    {"uyvy", "UYVY", "yuv422"},      {"grbg", "GRBG", "bayer_grbg8"},
    {"rggb", "RGGB", "bayer_rggb8"}, {"bggr", "BGGR", "bayer_bggr8"},
    {"gbrg", "GBRG", "bayer_gbrg8"}, {"grey", "GREY", "mono8"},
    {"y16", "Y16 ", "mono16"},       {"rgb", "RGB3", "rgb8"},
    {"bgr", "BGR3", "bgr8"},
};

std::string replayPath(const std::string& dir, const std::string& ns)
{
  return dir + "/servosila_enc_" + ns + ".raw";
}

}  // namespace

TEST_F(EncodingsTest, CvBridgeDecodesEveryEncodingWithItsColours)
{
  for (const Camera& c : kCameras)
  {
    SCOPED_TRACE(c.ns);
    const std::string topic = std::string("/") + c.ns + "/image_raw";
    const sensor_msgs::ImageConstPtr raw = waitImage(topic);
    ASSERT_TRUE(raw) << "nothing on " << topic;
    EXPECT_EQ(raw->encoding, c.encoding);
    EXPECT_EQ(raw->width, static_cast<unsigned>(kW));
    EXPECT_EQ(raw->height, static_cast<unsigned>(kH));
    const std::string e = c.encoding;
    if (e == "yuv422_yuy2")
    {
      // The camera's own bytes, untouched; Debian 12's cv_bridge has no decoder for
      // them, so its viewers use image_color (below).
      EXPECT_TRUE(raw->data == frameIn("YUYV")) << "yuv422_yuy2 is not the camera's exact bytes";
    }
    else if (e == "mono8" || e == "mono16")
    {
      const cv_bridge::CvImageConstPtr cv = cv_bridge::toCvCopy(raw, e);
      for (int b = 0; b < 4; ++b)
      {
        const int x = b * kBlock + kBlock / 2;
        if (e == "mono8")
          EXPECT_EQ(cv->image.at<unsigned char>(kH / 2, x), kGrey[b]) << "block " << b;
        else
          EXPECT_EQ(cv->image.at<unsigned short>(kH / 2, x), kGrey16[b]) << "block " << b;
      }
    }
    else
    {
      // YUV is lossy both ways (8-bit BT.601 limited range and each pair's shared
      // chroma): a few levels; Bayer, RGB and BGR come back exactly inside a block.
      expectColours(raw, e == "yuv422" ? 6 : 0, topic);
    }
  }
}

TEST_F(EncodingsTest, ImageColorIsLazyAndRight)
{
  // Subscribed to image_raw only, the yuyv camera converts nothing ...
  const sensor_msgs::ImageConstPtr raw = waitImage("/yuyv/image_raw");
  ASSERT_TRUE(raw);
  ros::WallDuration(1.5).sleep();  // a diagnostics report or more
  ASSERT_NE(diag("yuyv", "image_color frames (rgb8, while subscribed)"), "") << "no image_color in the diagnostics";
  EXPECT_EQ(diag("yuyv", "image_color frames (rgb8, while subscribed)"), "0");
  // ... and, asked for it, publishes the frame in rgb8 with the picture's colours.
  for (const char* ns : {"yuyv", "uyvy", "grbg", "rggb", "bggr", "gbrg", "bgr"})
  {
    const std::string topic = std::string("/") + ns + "/image_color";
    const sensor_msgs::ImageConstPtr color = waitImage(topic);
    ASSERT_TRUE(color) << "nothing on " << topic;
    EXPECT_EQ(color->encoding, "rgb8");
    const bool yuv = std::string(ns) == "yuyv" || std::string(ns) == "uyvy";
    expectColours(color, yuv ? 6 : 0, topic);
  }
  // Mono, rgb8: no image_color (they are viewable as they are).
  EXPECT_EQ(ros::topic::waitForMessage<sensor_msgs::Image>("/grey/image_color", nh_, ros::Duration(0.5)), nullptr);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "camera_encodings_test");
  // The replay files, before the drivers (which retry until they exist) open them.
  const char* tmp = std::getenv("TMPDIR");
  const std::string dir = tmp ? tmp : "/tmp";
  for (const Camera& c : kCameras)
  {
    const std::vector<std::uint8_t> f = frameIn(c.format);
    std::ofstream out(replayPath(dir, c.ns), std::ios::binary);
    for (int i = 0; i < 2; ++i)
      out.write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size()));
  }
  ros::NodeHandle nh;
  const int r = RUN_ALL_TESTS();
  for (const Camera& c : kCameras)
    std::remove(replayPath(dir, c.ns).c_str());
  return r;
}
