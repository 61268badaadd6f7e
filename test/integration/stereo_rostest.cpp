// launch/stereo.launch on a synthetic rectified pair with known disparities: a random
// texture at kFar px of disparity and a nearer textured rectangle at kNear px, the lab
// rig's intrinsics (fx 340 px, cx 372, cy 240, baseline 0.218 m), zero distortion.
// ~feed "raw": left image_raw rgb8 (grey) and right image_raw mono8 through image_proc's
// debayer (stereo.test); "mono_color": image_mono and a coloured image_color, as the
// camera driver publishes them (stereo_nodelet.test). Checks the disparities and depths
// against the truth, the cloud's frame, stamp and colours, the pairing by capture stamp
// within ~max_stereo_skew (diagnostics), the refusal of bad input, and the laziness.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <stereo_msgs/DisparityImage.h>

#include "servosila_test/wait_for.h"

namespace
{
using servosila_test::waitFor;

constexpr int kW = 744, kH = 480;
constexpr double kFx = 340.0, kCx = 372.0, kCy = 240.0, kBaseline = 0.218;  // px, px, px, m
constexpr int kFar = 24;                                                    // px: the background, 3.09 m
constexpr int kNear = 100;                                                  // px: the rectangle, 0.74 m
constexpr int kX0 = 330, kX1 = 530, kY0 = 150, kY1 = 330;                   // the rectangle in the left image, px
// px around the rectangle where the matching window straddles both depths (window 15).
constexpr int kMargin = 10;
constexpr double kMaxSkew = 0.02;  // s, as stereo.test sets it
const char* const kNs = "/stereo";

// The scene: grey textures, the truth, and which pixels have a well-defined truth.
struct Scene
{
  std::vector<std::uint8_t> left, right;  // mono, kW x kH

  Scene() : left(kW * kH), right(kW * kH)
  {
    std::mt19937 rng(21);
    std::uniform_int_distribution<int> grey(0, 255);
    std::vector<std::uint8_t> far((kW + kFar) * kH), near(kW * kH);
    for (auto& p : far)
      p = static_cast<std::uint8_t>(grey(rng));
    for (auto& p : near)
      p = static_cast<std::uint8_t>(grey(rng));
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u)
      {
        left[v * kW + u] = inRect(u, v) ? near[v * kW + u] : far[v * (kW + kFar) + u];
        // A scene point at left column x is seen at x - d in the right image.
        right[v * kW + u] = inRect(u + kNear, v) ? near[v * kW + u + kNear] : far[v * (kW + kFar) + u + kFar];
      }
  }
  static bool inRect(int u, int v) { return u >= kX0 && u < kX1 && v >= kY0 && v < kY1; }
  static double truth(int u, int v) { return inRect(u, v) ? kNear : kFar; }
  // Away from the rectangle's edges and the background it hides in the right image.
  static bool welldefined(int u, int v)
  {
    const bool interior = u >= kX0 + kMargin && u < kX1 - kMargin && v >= kY0 + kMargin && v < kY1 - kMargin;
    const bool outside =
        u < kX0 - (kNear - kFar) - kMargin || u >= kX1 + kMargin || v < kY0 - kMargin || v >= kY1 + kMargin;
    return interior || outside;
  }
  // The left colour image's pixel: grey for the raw feed, coloured for image_color.
  static void colour(std::uint8_t g, bool coloured, std::uint8_t* rgb)
  {
    rgb[0] = g;
    rgb[1] = coloured ? static_cast<std::uint8_t>(255 - g) : g;
    rgb[2] = coloured ? static_cast<std::uint8_t>(g / 2) : g;
  }
};

sensor_msgs::CameraInfo cameraInfo(bool right)
{
  sensor_msgs::CameraInfo c;
  c.header.frame_id = right ? "stereo_right_optical_frame" : "stereo_left_optical_frame";
  c.width = kW;
  c.height = kH;
  c.distortion_model = "plumb_bob";
  c.D.assign(5, 0.0);
  c.K = {kFx, 0, kCx, 0, kFx, kCy, 0, 0, 1};
  c.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  c.P = {kFx, 0, kCx, right ? -kFx * kBaseline : 0.0, 0, kFx, kCy, 0, 0, 0, 1, 0};
  return c;
}

sensor_msgs::Image image(const std::vector<std::uint8_t>& grey, const std::string& encoding, bool coloured,
                         const std::string& frame)
{
  sensor_msgs::Image m;
  m.header.frame_id = frame;
  m.width = kW;
  m.height = kH;
  m.encoding = encoding;
  const int channels = encoding == sensor_msgs::image_encodings::RGB8 ? 3 : 1;
  m.step = kW * channels;
  m.data.resize(m.step * kH);
  for (std::size_t i = 0; i < grey.size(); ++i)
  {
    if (channels == 1)
      m.data[i] = grey[i];
    else
      Scene::colour(grey[i], coloured, &m.data[3 * i]);
  }
  return m;
}

// The test's publishers and what comes back.
class Rig
{
public:
  explicit Rig(ros::NodeHandle& nh)
  {
    ros::NodeHandle("~").param("feed", feed_, std::string("raw"));
    const std::string ns = kNs;
    raw_ = feed_ == "raw";
    for (int s = 0; s < 2; ++s)
    {
      const std::string side = ns + (s == 0 ? "/left/" : "/right/");
      info_pub_[s] = nh.advertise<sensor_msgs::CameraInfo>(side + "camera_info", 5);
      if (raw_)
        pubs_[s].push_back(nh.advertise<sensor_msgs::Image>(side + "image_raw", 5));
      else
      {
        pubs_[s].push_back(nh.advertise<sensor_msgs::Image>(side + "image_mono", 5));
        pubs_[s].push_back(nh.advertise<sensor_msgs::Image>(side + "image_color", 5));
      }
      rect_pub_[s] = nh.advertise<sensor_msgs::Image>(side + "image_rect", 5);  // for the bad input only
    }
    const char* frame[2] = {"stereo_left_optical_frame", "stereo_right_optical_frame"};
    if (raw_)
    {
      images_[0].push_back(image(scene_.left, "rgb8", false, frame[0]));
      images_[1].push_back(image(scene_.right, "mono8", false, frame[1]));
    }
    else
      for (int s = 0; s < 2; ++s)
      {
        images_[s].push_back(image(s == 0 ? scene_.left : scene_.right, "mono8", false, frame[s]));
        images_[s].push_back(image(s == 0 ? scene_.left : scene_.right, "rgb8", true, frame[s]));
      }
    diag_sub_ = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 50, [this](const diagnostic_msgs::DiagnosticArrayConstPtr& m) { onDiagnostics(m); });
  }

  bool raw() const { return raw_; }
  const Scene& scene() const { return scene_; }

  // Publishes one pair: the left frame at `left`, the right at left + skew (s).
  void publish(const ros::Time& left, double skew)
  {
    const ros::Time stamps[2] = {left, left + ros::Duration(skew)};
    for (int s = 0; s < 2; ++s)
    {
      sensor_msgs::CameraInfo info = cameraInfo(s == 1);
      info.header.stamp = stamps[s];
      info_pub_[s].publish(info);
      for (std::size_t i = 0; i < pubs_[s].size(); ++i)
      {
        sensor_msgs::Image m = images_[s][i];
        m.header.stamp = stamps[s];
        pubs_[s][i].publish(m);
      }
    }
  }

  // Publishes straight to image_rect (beside rectify), with its camera_info.
  void publishRect(int side, sensor_msgs::Image m, sensor_msgs::CameraInfo info, const ros::Time& t)
  {
    m.header.stamp = t;
    info.header.stamp = t;
    info_pub_[side].publish(info);
    rect_pub_[side].publish(m);
  }

  // The subscribers of our image and camera_info topics, all told.
  std::uint32_t upstreamSubscribers() const
  {
    std::uint32_t n = 0;
    for (int s = 0; s < 2; ++s)
    {
      n += info_pub_[s].getNumSubscribers();
      for (const auto& p : pubs_[s])
        n += p.getNumSubscribers();
    }
    return n;
  }
  bool allUpstreamSubscribed() const
  {
    for (int s = 0; s < 2; ++s)
      if (info_pub_[s].getNumSubscribers() == 0 || pubs_[s][0].getNumSubscribers() == 0)
        return false;
    return true;
  }

  // The latest "stereo pairing" status of our namespace's Disparity.
  bool pairing(diagnostic_msgs::DiagnosticStatus* status)
  {
    std::lock_guard<std::mutex> l(mutex_);
    *status = pairing_;
    return have_pairing_;
  }
  bool sawWarn()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return saw_warn_;
  }
  void resetWarn()
  {
    std::lock_guard<std::mutex> l(mutex_);
    saw_warn_ = false;
  }

private:
  void onDiagnostics(const diagnostic_msgs::DiagnosticArrayConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& s : m->status)
    {
      const std::string suffix = "stereo pairing";
      if (s.hardware_id != kNs || s.name.size() < suffix.size() ||
          s.name.compare(s.name.size() - suffix.size(), suffix.size(), suffix) != 0)
        continue;
      pairing_ = s;
      have_pairing_ = true;
      if (s.level == diagnostic_msgs::DiagnosticStatus::WARN)
        saw_warn_ = true;
    }
  }

  std::string feed_;
  bool raw_ = true;
  Scene scene_;
  ros::Publisher info_pub_[2], rect_pub_[2];
  std::vector<ros::Publisher> pubs_[2];
  std::vector<sensor_msgs::Image> images_[2];
  ros::Subscriber diag_sub_;
  std::mutex mutex_;
  diagnostic_msgs::DiagnosticStatus pairing_;
  bool have_pairing_ = false, saw_warn_ = false;
};

Rig* rig = nullptr;

// The disparities and clouds received, by stamp (ns).
class Outputs
{
public:
  explicit Outputs(ros::NodeHandle& nh, bool cloud = true)
  {
    const std::string ns = kNs;
    disparity_sub_ = nh.subscribe<stereo_msgs::DisparityImage>(ns + "/disparity", 10,
                                                               [this](const stereo_msgs::DisparityImageConstPtr& m)
                                                               {
                                                                 std::lock_guard<std::mutex> l(mutex_);
                                                                 disparities_[m->header.stamp.toNSec()] = m;
                                                               });
    if (cloud)
      cloud_sub_ = nh.subscribe<sensor_msgs::PointCloud2>(ns + "/points2", 10,
                                                          [this](const sensor_msgs::PointCloud2ConstPtr& m)
                                                          {
                                                            std::lock_guard<std::mutex> l(mutex_);
                                                            clouds_[m->header.stamp.toNSec()] = m;
                                                          });
  }
  stereo_msgs::DisparityImageConstPtr disparity(const ros::Time& t)
  {
    std::lock_guard<std::mutex> l(mutex_);
    auto it = disparities_.find(t.toNSec());
    return it == disparities_.end() ? nullptr : it->second;
  }
  sensor_msgs::PointCloud2ConstPtr cloud(const ros::Time& t)
  {
    std::lock_guard<std::mutex> l(mutex_);
    auto it = clouds_.find(t.toNSec());
    return it == clouds_.end() ? nullptr : it->second;
  }
  std::vector<std::uint64_t> disparityStamps()
  {
    std::lock_guard<std::mutex> l(mutex_);
    std::vector<std::uint64_t> out;
    for (const auto& d : disparities_)
      out.push_back(d.first);
    return out;
  }

private:
  std::mutex mutex_;
  std::map<std::uint64_t, stereo_msgs::DisparityImageConstPtr> disparities_;
  std::map<std::uint64_t, sensor_msgs::PointCloud2ConstPtr> clouds_;
  ros::Subscriber disparity_sub_, cloud_sub_;
};

// Publishes pairs 0.25 s apart in stamps (and 0.2 s of wall time) until `done` holds.
template <typename F>
bool feedUntil(ros::Time* t, F done, double seconds)
{
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < end)
  {
    *t += ros::Duration(0.25);
    rig->publish(*t, 0.0);
    if (waitFor(done, 0.2))
      return true;
  }
  return false;
}

double value(const diagnostic_msgs::DiagnosticStatus& s, const std::string& key)
{
  for (const auto& kv : s.values)
    if (kv.key == key)
      return std::stod(kv.value);
  ADD_FAILURE() << "no '" << key << "' in the stereo pairing status";
  return std::numeric_limits<double>::quiet_NaN();
}

bool topicsUp()
{
  ros::master::V_TopicInfo topics;
  if (!ros::master::getTopics(topics))
    return false;
  const std::string ns = kNs;
  std::vector<std::string> want = {ns + "/disparity", ns + "/points2"};
  for (const char* side : {"/left/", "/right/"})
  {
    want.push_back(ns + side + "image_rect");
    want.push_back(ns + side + "image_rect_color");
    if (rig->raw())
    {
      want.push_back(ns + side + "image_mono");
      want.push_back(ns + side + "image_color");
    }
  }
  for (const auto& w : want)
    if (std::none_of(topics.begin(), topics.end(), [&](const ros::master::TopicInfo& t) { return t.name == w; }))
      return false;
  return true;
}

ros::Time start;  // the first stamp

TEST(Stereo, NothingSubscribesUpstreamWhileNobodyWatches)
{
  // Every nodelet is up once all of them have advertised.
  ASSERT_TRUE(waitFor(topicsUp, 60.0)) << "the stereo nodelets did not come up";
  ros::WallDuration(1.0).sleep();
  for (int i = 0; i < 20; ++i)
  {
    EXPECT_EQ(rig->upstreamSubscribers(), 0u);
    ros::WallDuration(0.05).sleep();
  }
}

// The disparity's errors against the truth, over the pixels where it is well defined.
struct DisparityErrors
{
  std::size_t checked = 0, good = 0, valid = 0;
  double sum_abs = 0.0, max_abs = 0.0;  // px, over the valid checked pixels
};

DisparityErrors disparityErrors(const stereo_msgs::DisparityImage& d)
{
  DisparityErrors e;
  const auto& w = d.valid_window;
  for (int v = static_cast<int>(w.y_offset); v < static_cast<int>(w.y_offset + w.height); ++v)
  {
    const auto* row = reinterpret_cast<const float*>(&d.image.data[v * d.image.step]);
    for (int u = static_cast<int>(w.x_offset); u < static_cast<int>(w.x_offset + w.width); ++u)
    {
      if (!Scene::welldefined(u, v))
        continue;
      ++e.checked;
      const float x = row[u];
      if (!(x >= d.min_disparity && x <= d.max_disparity))
        continue;
      ++e.valid;
      const double err = std::fabs(x - Scene::truth(u, v));
      e.sum_abs += err;
      e.max_abs = std::max(e.max_abs, err);
      if (err <= 0.25)
        ++e.good;
    }
  }
  return e;
}

void checkDisparity(const stereo_msgs::DisparityImage& d)
{
  EXPECT_EQ(d.header.frame_id, "stereo_left_optical_frame");
  EXPECT_EQ(d.image.encoding, "32FC1");
  ASSERT_EQ(d.image.width, static_cast<std::uint32_t>(kW));
  ASSERT_EQ(d.image.height, static_cast<std::uint32_t>(kH));
  EXPECT_NEAR(d.f, kFx, 1e-3);
  EXPECT_NEAR(d.T, kBaseline, 1e-6);
  EXPECT_FLOAT_EQ(d.min_disparity, 0.0f);
  EXPECT_FLOAT_EQ(d.max_disparity, 159.0f);  // stereo.launch's default range covers 0.47 m..
  EXPECT_GT(d.valid_window.width, 400u);
  const DisparityErrors e = disparityErrors(d);
  ASSERT_GT(e.checked, 100000u);
  const double coverage = static_cast<double>(e.good) / static_cast<double>(e.checked);
  std::printf(
      "disparity: %zu well-defined pixels, %.2f %% within 0.25 px of the truth, %.2f %% valid; "
      "mean |error| %.4f px, max %.3f px over the valid ones\n",
      e.checked, 100.0 * coverage, 100.0 * static_cast<double>(e.valid) / static_cast<double>(e.checked),
      e.valid > 0 ? e.sum_abs / static_cast<double>(e.valid) : 0.0, e.max_abs);
  EXPECT_GE(coverage, 0.90);
}

void checkCloud(const sensor_msgs::PointCloud2& c, const stereo_msgs::DisparityImage& d, bool coloured)
{
  EXPECT_EQ(c.header.frame_id, "stereo_left_optical_frame");
  EXPECT_EQ(c.header.stamp, d.header.stamp);
  ASSERT_EQ(c.width, static_cast<std::uint32_t>(kW));
  ASSERT_EQ(c.height, static_cast<std::uint32_t>(kH));
  EXPECT_FALSE(c.is_dense);
  sensor_msgs::PointCloud2ConstIterator<float> x(c, "x"), y(c, "y"), z(c, "z");
  sensor_msgs::PointCloud2ConstIterator<std::uint8_t> r(c, "r"), g(c, "g"), b(c, "b");
  std::size_t checked = 0, good = 0, nan_outside = 0, outside = 0, colour_ok = 0, points = 0;
  double worst = 0.0;
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u, ++x, ++y, ++z, ++r, ++g, ++b)
    {
      if (u < static_cast<int>(d.valid_window.x_offset))
      {
        ++outside;
        nan_outside += std::isnan(*z) ? 1 : 0;
      }
      std::uint8_t want[3];
      Scene::colour(rig->scene().left[v * kW + u], coloured, want);
      colour_ok += *r == want[0] && *g == want[1] && *b == want[2] ? 1 : 0;
      const auto& w = d.valid_window;
      if (!Scene::welldefined(u, v) || u < static_cast<int>(w.x_offset) ||
          u >= static_cast<int>(w.x_offset + w.width) || v < static_cast<int>(w.y_offset) ||
          v >= static_cast<int>(w.y_offset + w.height))
        continue;
      ++checked;
      if (!std::isfinite(*z))
        continue;
      ++points;
      const double truth = kFx * kBaseline / Scene::truth(u, v);  // m
      const double rel = std::fabs(*z - truth) / truth;
      worst = std::max(worst, rel);
      good += rel <= 0.01 ? 1 : 0;
      EXPECT_NEAR(*x, (u - kCx) * *z / kFx, 1e-3);
      EXPECT_NEAR(*y, (v - kCy) * *z / kFx, 1e-3);
    }
  const double coverage = static_cast<double>(good) / static_cast<double>(checked);
  std::printf(
      "points2: %.2f %% of the well-defined pixels (%zu) within 1 %% of z = f B / d (%zu points, worst %.2f %%); "
      "%zu of %zu points left of the valid window NaN; colours right %zu of %d\n",
      100.0 * coverage, checked, points, 100.0 * worst, nan_outside, outside, colour_ok, kW * kH);
  EXPECT_GE(coverage, 0.90);
  EXPECT_EQ(nan_outside, outside);
  EXPECT_EQ(colour_ok, static_cast<std::size_t>(kW * kH));
}

TEST(Stereo, DisparityAndCloudMatchTheTruth)
{
  ros::NodeHandle nh;
  Outputs out(nh);
  // Subscribing to the outputs subscribes the chain to our topics.
  EXPECT_TRUE(waitFor([] { return rig->allUpstreamSubscribed(); }, 20.0));
  ros::Time t = start;
  stereo_msgs::DisparityImageConstPtr d;
  sensor_msgs::PointCloud2ConstPtr c;
  ASSERT_TRUE(feedUntil(
      &t,
      [&]
      {
        d = out.disparity(t);
        c = out.cloud(t);
        return d && c;
      },
      90.0))
      << "no disparity and cloud for a pair";
  start = t;
  EXPECT_EQ(d->header.stamp, t);
  checkDisparity(*d);
  checkCloud(*c, *d, !rig->raw());
}

TEST(Stereo, PairsBeyondTheSkewLimitAreDroppedAndCounted)
{
  ros::NodeHandle nh;
  Outputs out(nh, false);
  ros::Time t = start;
  ASSERT_TRUE(feedUntil(
      &t, [&] { return out.disparity(t) != nullptr; }, 60.0));
  diagnostic_msgs::DiagnosticStatus before;
  ros::WallDuration(1.5).sleep();  // a report after the warm-up's pairs
  ASSERT_TRUE(rig->pairing(&before)) << "no stereo pairing status on /diagnostics";
  rig->resetWarn();
  // Within the limit (half a frame at 30 fps and more), beyond it, and exact pairs after.
  const std::vector<double> within = {0.0167, -0.0167, 0.019, -0.019, 0.005};
  const std::vector<double> beyond = {0.025, -0.03, 0.05, -0.021};
  std::vector<ros::Time> used, dropped;
  auto send = [&](double skew, std::vector<ros::Time>* into)
  {
    t += ros::Duration(0.25);
    rig->publish(t, skew);
    into->push_back(t);
    ros::WallDuration(0.25).sleep();
  };
  for (double s : within)
    send(s, &used);
  for (double s : beyond)
    send(s, &dropped);
  for (int i = 0; i < 3; ++i)
    send(0.0, &used);
  EXPECT_TRUE(waitFor([&] { return out.disparity(used.back()) != nullptr; }, 20.0));
  for (const auto& u : used)
    EXPECT_TRUE(out.disparity(u) != nullptr) << "no disparity for a pair within the limit at " << u;
  for (const auto& d : dropped)
    EXPECT_TRUE(out.disparity(d) == nullptr) << "a disparity for a pair beyond the limit at " << d;
  diagnostic_msgs::DiagnosticStatus after;
  const double drops_before = value(before, "dropped for skew");
  const double pairs_before = value(before, "pairs used");
  EXPECT_TRUE(waitFor(
      [&]
      {
        return rig->pairing(&after) && value(after, "dropped for skew") >= drops_before + 8 &&
               value(after, "pairs used") >= pairs_before + static_cast<double>(used.size());
      },
      10.0));
  const double used_delta = value(after, "pairs used") - pairs_before;
  const double drop_delta = value(after, "dropped for skew") - drops_before;
  std::printf(
      "pairing: %.0f pairs used, %.0f frames dropped for skew (of %zu pairs within and %zu beyond %.0f ms); "
      "max |skew| %.3f ms, mean %.3f ms\n",
      used_delta, drop_delta, used.size(), dropped.size(), 1e3 * kMaxSkew, value(after, "max |skew| (ms)"),
      value(after, "mean |skew| (ms)"));
  EXPECT_EQ(used_delta, static_cast<double>(used.size()));
  EXPECT_EQ(drop_delta, 2.0 * static_cast<double>(dropped.size()));  // both frames of each
  EXPECT_NEAR(value(after, "max |skew| (ms)"), 19.0, 1e-3);
  EXPECT_NEAR(value(after, "max stereo skew (ms)"), 1e3 * kMaxSkew, 1e-9);
  EXPECT_TRUE(rig->sawWarn());
}

TEST(Stereo, BadInputIsRefusedAndCountedNotACrash)
{
  ros::NodeHandle nh;
  Outputs out(nh, false);
  ros::Time t = start;
  ASSERT_TRUE(feedUntil(
      &t, [&] { return out.disparity(t) != nullptr; }, 60.0));
  diagnostic_msgs::DiagnosticStatus before, after;
  ros::WallDuration(1.5).sleep();
  ASSERT_TRUE(rig->pairing(&before));
  const Scene& s = rig->scene();
  sensor_msgs::Image mono_l = image(s.left, "mono8", false, "stereo_left_optical_frame");
  sensor_msgs::Image mono_r = image(s.right, "mono8", false, "stereo_right_optical_frame");
  sensor_msgs::CameraInfo info_l = cameraInfo(false), info_r = cameraInfo(true);
  auto pair = [&](const sensor_msgs::Image& l, const sensor_msgs::CameraInfo& il, const sensor_msgs::Image& r,
                  const sensor_msgs::CameraInfo& ir)
  {
    t += ros::Duration(0.25);
    rig->publishRect(0, l, il, t);
    rig->publishRect(1, r, ir, t);
    ros::WallDuration(0.25).sleep();
  };
  sensor_msgs::CameraInfo uncalibrated = info_r;
  std::fill(uncalibrated.K.begin(), uncalibrated.K.end(), 0.0);
  std::fill(uncalibrated.P.begin(), uncalibrated.P.end(), 0.0);
  sensor_msgs::CameraInfo nan = info_l;
  nan.P[2] = std::numeric_limits<double>::quiet_NaN();
  sensor_msgs::Image small = mono_r;
  small.width = kW / 2;
  small.step = kW / 2;
  sensor_msgs::CameraInfo small_info = info_r;
  small_info.width = kW / 2;
  pair(image(s.left, "rgb8", false, "stereo_left_optical_frame"), info_l, mono_r, info_r);  // not mono
  pair(mono_l, info_l, mono_r, uncalibrated);
  pair(mono_l, nan, mono_r, info_r);
  pair(mono_l, info_l, small, small_info);  // sizes differ
  // Issue 30: regions of interest that differ (image_geometry's StereoCameraModel asserts
  // they are one, and an assert would take the whole manager down).
  sensor_msgs::CameraInfo roi_l = info_l;
  roi_l.roi.x_offset = 8;
  roi_l.roi.y_offset = 4;
  roi_l.roi.width = kW - 16;
  roi_l.roi.height = kH - 8;
  pair(mono_l, roi_l, mono_r, info_r);
  EXPECT_TRUE(waitFor(
      [&] { return rig->pairing(&after) && value(after, "refused inputs") >= value(before, "refused inputs") + 5; },
      10.0));
  std::printf("refused: %.0f bad pairs (last: %s)\n", value(after, "refused inputs") - value(before, "refused inputs"),
              [&]
              {
                for (const auto& kv : after.values)
                  if (kv.key == "last refusal")
                    return kv.value;
                return std::string();
              }()
                  .c_str());
  EXPECT_EQ(value(after, "refused inputs") - value(before, "refused inputs"), 5.0);
  const std::string last = [&]
  {
    for (const auto& kv : after.values)
      if (kv.key == "last refusal")
        return kv.value;
    return std::string();
  }();
  EXPECT_NE(last.find("ROIs differ"), std::string::npos) << last;
  // Still working.
  EXPECT_TRUE(feedUntil(
      &t, [&] { return out.disparity(t) != nullptr; }, 30.0));
  start = t;
}

TEST(Stereo, UpstreamIsReleasedWhenNobodyWatchesAgain)
{
  // The outputs' subscribers of the tests above are gone.
  EXPECT_TRUE(waitFor([] { return rig->upstreamSubscribers() == 0; }, 20.0))
      << rig->upstreamSubscribers() << " subscribers left";
}

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "stereo_rostest");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  Rig r(nh);
  rig = &r;
  start = ros::Time::now();
  const int result = RUN_ALL_TESTS();
  rig = nullptr;
  ros::shutdown();
  return result;
}
