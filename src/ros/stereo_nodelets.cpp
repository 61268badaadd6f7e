// servosila_engineer/Disparity and servosila_engineer/PointCloud2: stereo_image_proc's
// disparity and point_cloud2 nodelets, same topics and parameters, but the left and
// right frames are paired by capture stamp with a hard limit on their skew
// (stereo_image_proc's ExactTime never pairs free-running cameras, its ApproximateTime
// pairs them however far apart they are).
//
// Disparity, in its namespace (normally /stereo):
//   subscribes left/image_rect, left/camera_info, right/image_rect, right/camera_info
//   (mono8 or 8UC1, rectified; only while `disparity` has subscribers), publishes
//   `disparity` (stereo_msgs/DisparityImage, header = the left image's).
//   Parameters: stereo_image_proc's DisparityConfig through dynamic_reconfigure
//   (stereo_algorithm, prefilter_size, prefilter_cap, correlation_window_size,
//   min_disparity, disparity_range, uniqueness_ratio, texture_threshold, speckle_size,
//   speckle_range, fullDP, P1, P2, disp12MaxDiff; its defaults), ~queue_size (5: the
//   subscribers' queues and the most frames waiting per side), ~approximate_sync
//   (accepted and ignored: the pairing is always by capture stamp within
//   ~max_stereo_skew), ~max_stereo_skew (s, 0.02: just over half a frame at 30 fps, so
//   a free-running pair always pairs), ~downsampling_factor (only 1, its default).
//   Each image is paired with the camera_info of exactly its stamp; the left and right
//   frames as include/servosila_engineer/stereo/stereo_pairing.h says. The right
//   camera_info may name the right camera's frame (the robot's does): the stereo model
//   is the left's (stereo_image_proc's nodelet aborts the manager on it, see below).
// PointCloud2, in the same namespace:
//   subscribes left/image_rect_color, left/camera_info, right/camera_info, disparity
//   (only while `points2` has subscribers), publishes `points2` (sensor_msgs/PointCloud2,
//   organised like the disparity image, fields x, y, z (m, float32) and rgb (packed in a
//   float32 as stereo_image_proc does), header = the left image's: the left optical
//   frame and the left capture stamp). Pixels without a valid disparity are NaN points
//   (is_dense false), as in stereo_image_proc. The colour image, the left camera_info and
//   the disparity are matched by exact stamp; the geometry is the disparity's own (f, T,
//   d pre-adjusted for the principal points) with the left camera_info's centre and focal
//   lengths, so the right camera_info (the latest, whatever its stamp) is only checked
//   against it. Parameters: ~queue_size (30: the colour images wait there for their
//   disparity, one disparity computation later), ~approximate_sync (accepted and ignored).
// Both report on /diagnostics (hardware id: the namespace): "stereo pairing" and "point
// cloud", WARN while frames are dropped or input refused (since the last report), with
// cumulative counts. Bad input (sizes, encodings, uncalibrated or non-finite
// camera_info, not a rectified pair) is refused with a throttled error and counted.
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <pluginlib/class_list_macros.hpp>

#include <boost/make_shared.hpp>
#include <boost/thread/recursive_mutex.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <image_geometry/stereo_camera_model.h>
#include <image_transport/image_transport.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <stereo_image_proc/DisparityConfig.h>
#include <stereo_image_proc/processor.h>
#include <stereo_msgs/DisparityImage.h>

#include "servosila_engineer/ros/params.h"
#include "servosila_engineer/ros/point_cloud_fill.h"
#include "servosila_engineer/stereo/stereo_pairing.h"

namespace servosila_engineer
{
namespace
{
namespace enc = sensor_msgs::image_encodings;
/// The largest image side taken (px): as the camera driver's, so that no size can ask for gigabytes.
constexpr std::uint32_t kMaxSide = 16384;
using sensor_msgs::CameraInfoConstPtr;
using sensor_msgs::ImageConstPtr;
using stereo::DropReason;
using stereo::Side;
using stereo_msgs::DisparityImageConstPtr;

// An image with the camera_info of its stamp.
struct CameraFrame
{
  ImageConstPtr image;
  CameraInfoConstPtr info;
};

using FramePairer = stereo::StampPairer<ImageConstPtr, CameraInfoConstPtr>;

stereo::PairingOptions exactOptions(int queue_size)
{
  stereo::PairingOptions o;
  o.max_skew = 0.0;  // an image and its camera_info carry the same capture stamp
  o.max_queue = static_cast<std::size_t>(queue_size);
  return o;
}

// Refused inputs by reason, and whether any came since the last report.
class Refusals
{
public:
  std::uint64_t add(const std::string& reason)
  {
    ++total_;
    ++recent_;
    last_ = reason;
    return ++by_reason_[reason];
  }
  std::uint64_t total() const { return total_; }
  /// Adds the counts to s; returns how many came since the last call.
  std::uint64_t report(diagnostic_updater::DiagnosticStatusWrapper& s)
  {
    s.add("refused inputs", total_);
    if (!last_.empty())
      s.add("last refusal", last_);
    for (const auto& r : by_reason_)
      s.add("refused: " + r.first, r.second);
    const std::uint64_t recent = recent_;
    recent_ = 0;
    return recent;
  }

private:
  std::uint64_t total_ = 0, recent_ = 0;
  std::string last_;
  std::map<std::string, std::uint64_t> by_reason_;
};

bool finite(const double* v, std::size_t n)
{
  return std::all_of(v, v + n, [](double x) { return std::isfinite(x); });
}

// "" if the image is usable and its camera_info calibrated for it; else why not.
std::string checkFrame(const sensor_msgs::Image& image, const sensor_msgs::CameraInfo& info, bool mono)
{
  if (image.width == 0 || image.height == 0)
    return "empty image";
  if (image.width > kMaxSide || image.height > kMaxSide)
    return "image of " + std::to_string(image.width) + "x" + std::to_string(image.height) + ": more than " +
           std::to_string(kMaxSide) + " px on a side";
  if (mono && image.encoding != enc::MONO8 && image.encoding != enc::TYPE_8UC1)
    return "encoding '" + image.encoding + "' is not mono8 (or 8UC1)";
  int bytes = 0;
  try
  {
    bytes = enc::numChannels(image.encoding) * enc::bitDepth(image.encoding) / 8;
  }
  catch (const std::exception&)
  {
    return "unknown encoding '" + image.encoding + "'";
  }
  // In 64 bits: a width of 2^30 must not wrap to a small row.
  if (std::uint64_t{image.step} < std::uint64_t{image.width} * static_cast<std::uint64_t>(bytes) ||
      std::uint64_t{image.data.size()} < std::uint64_t{image.step} * image.height)
    return "image data shorter than its width, step and height say";
  if (info.width != image.width || info.height != image.height)
    return "camera_info is " + std::to_string(info.width) + "x" + std::to_string(info.height) + ", the image " +
           std::to_string(image.width) + "x" + std::to_string(image.height);
  if (!finite(info.K.data(), 9) || !finite(info.P.data(), 12) || !finite(info.R.data(), 9) ||
      !finite(info.D.data(), info.D.size()))
    return "camera_info holds NaN or infinity";
  if (info.K[0] <= 0 || info.K[4] <= 0 || info.P[0] <= 0 || info.P[5] <= 0)
    return "uncalibrated camera_info (zero K or P)";
  if (info.P[8] != 0 || info.P[9] != 0 || info.P[10] != 1 || info.P[11] != 0)
    return "camera_info P's last row is not (0 0 1 0)";  // (image_geometry asserts P[11] == 0)
  return "";
}

// "" if the two frames are a rectified stereo pair the block matcher can use.
std::string checkPair(const CameraFrame& l, const CameraFrame& r)
{
  std::string why = checkFrame(*l.image, *l.info, true);
  if (!why.empty())
    return "left: " + why;
  why = checkFrame(*r.image, *r.info, true);
  if (!why.empty())
    return "right: " + why;
  if (l.image->width != r.image->width || l.image->height != r.image->height)
    return "left and right image sizes differ";
  if (r.info->P[3] >= 0)
    return "right camera_info P[3] must be -fx * baseline < 0 (a left/right swap or no baseline)";
  // Rectified: the same focal lengths and rows (cy); cx may differ (pre-adjusted below).
  const double fx = l.info->P[0];
  if (std::fabs(r.info->P[0] - fx) > 1e-3 * fx || std::fabs(r.info->P[5] - l.info->P[5]) > 1e-3 * fx ||
      std::fabs(r.info->P[6] - l.info->P[6]) > 0.5)
    return "left and right projections differ in fx, fy or cy: not a rectified pair";
  if (l.info->binning_x > 1 || l.info->binning_y > 1 || r.info->binning_x > 1 || r.info->binning_y > 1)
    return "binned camera_info: rectify full images";
  // image_geometry's StereoCameraModel asserts one region of interest for both (an
  // assert would abort the whole nodelet manager).
  const sensor_msgs::RegionOfInterest &lr = l.info->roi, &rr = r.info->roi;
  if (lr.x_offset != rr.x_offset || lr.y_offset != rr.y_offset || lr.width != rr.width || lr.height != rr.height ||
      lr.do_rectify != rr.do_rectify)
    return "left and right camera_info ROIs differ (left " + std::to_string(lr.width) + "x" +
           std::to_string(lr.height) + "+" + std::to_string(lr.x_offset) + "+" + std::to_string(lr.y_offset) +
           ", right " + std::to_string(rr.width) + "x" + std::to_string(rr.height) + "+" + std::to_string(rr.x_offset) +
           "+" + std::to_string(rr.y_offset) + "): crop both alike";
  return "";
}

// The right camera_info as image_geometry's StereoCameraModel must have it: in the
// left's frame and with exactly the left's fx, fy and cy (it asserts all four, and an
// assert aborts the whole nodelet manager: with the robot's right camera in
// stereo_right_optical_frame, stereo_image_proc's own nodelet would). checkPair has
// made sure they agree within its tolerance; the model needs the right P's Tx and cx.
CameraInfoConstPtr forStereoModel(const sensor_msgs::CameraInfo& left, const CameraInfoConstPtr& right)
{
  if (right->header.frame_id == left.header.frame_id && right->P[0] == left.P[0] && right->P[5] == left.P[5] &&
      right->P[6] == left.P[6])
    return right;
  auto r = boost::make_shared<sensor_msgs::CameraInfo>(*right);
  r->header.frame_id = left.header.frame_id;
  r->P[0] = left.P[0];
  r->P[5] = left.P[5];
  r->P[6] = left.P[6];
  return r;
}

// The per-side image <-> camera_info matching and the left <-> right pairing, the
// Disparity nodelet's inputs.
struct StereoInputs
{
  using StereoPairer = stereo::StampPairer<CameraFrame, CameraFrame>;

  StereoInputs(const stereo::PairingOptions& stereo_options, int queue_size)
      : sides{FramePairer(exactOptions(queue_size)), FramePairer(exactOptions(queue_size))}, pairs(stereo_options)
  {
  }
  void clear()
  {
    sides[0].clear();
    sides[1].clear();
    pairs.clear();
  }
  // The stereo pairs that the side's new image/camera_info pairs completed.
  std::vector<StereoPairer::Pair> add(Side side, std::vector<FramePairer::Pair> frames)
  {
    std::vector<StereoPairer::Pair> out;
    for (auto& f : frames)
    {
      CameraFrame frame{std::move(f.left), std::move(f.right)};
      std::vector<StereoPairer::Pair> more;
      if (side == Side::kLeft)
        more = pairs.addLeft(f.left_stamp, std::move(frame));
      else
        more = pairs.addRight(f.left_stamp, std::move(frame));
      for (auto& p : more)
        out.push_back(std::move(p));
    }
    return out;
  }

  FramePairer sides[2];
  StereoPairer pairs;
};

}  // namespace

class DisparityNodelet : public nodelet::Nodelet
{
private:
  using Config = stereo_image_proc::DisparityConfig;
  using StereoPair = StereoInputs::StereoPairer::Pair;

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    stereo::PairingOptions options;
    try
    {
      readParams(pnh, &options);
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      throw;
    }
    inputs_.reset(new StereoInputs(options, queue_size_));
    reconfigure_.reset(new dynamic_reconfigure::Server<Config>(config_mutex_, pnh));
    reconfigure_->setCallback([this](Config& c, std::uint32_t level) { configure(c, level); });
    updater_.reset(new diagnostic_updater::Updater(nh, pnh, pnh.getNamespace()));
    updater_->setHardwareID(nh.getNamespace());
    updater_->add("stereo pairing", [this](diagnostic_updater::DiagnosticStatusWrapper& s) { report(s); });
    timer_ = nh.createWallTimer(ros::WallDuration(0.25), [this](const ros::WallTimerEvent&) { updater_->update(); });
    it_.reset(new image_transport::ImageTransport(nh));
    // No connect() between advertising and pub_ being assigned.
    std::lock_guard<std::mutex> lock(connect_mutex_);
    auto cb = [this](const ros::SingleSubscriberPublisher&) { connect(); };
    pub_ = nh.advertise<stereo_msgs::DisparityImage>("disparity", 1, cb, cb);
  }

  void readParams(const ros::NodeHandle& pnh, stereo::PairingOptions* options)
  {
    bool approximate = false;
    int downsampling = 1;
    readParam(pnh, "queue_size", &queue_size_, "an integer");
    readParam(pnh, "approximate_sync", &approximate, "a boolean");
    readParam(pnh, "max_stereo_skew", &options->max_skew, "a number (s)");
    readParam(pnh, "downsampling_factor", &downsampling, "an integer");
    if (queue_size_ < 1 || queue_size_ > 1000)
      badParam(pnh, "queue_size", "must be in 1..1000");
    if (!std::isfinite(options->max_skew) || options->max_skew < 0.0 || options->max_skew > 1.0)
      badParam(pnh, "max_stereo_skew", "must be in 0..1 s");
    if (downsampling != 1)
      badParam(pnh, "downsampling_factor", "only 1 is supported");
    if (approximate)
      NODELET_INFO(
          "~approximate_sync is accepted for stereo_image_proc's sake and changes nothing: frames pair by "
          "capture stamp within ~max_stereo_skew (%.1f ms)",
          1e3 * options->max_skew);
    options->max_queue = static_cast<std::size_t>(queue_size_);
  }

  // Subscribes while `disparity` has subscribers (as image_proc does).
  void connect()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    if (pub_.getNumSubscribers() == 0)
    {
      for (auto& s : image_subs_)
        s.shutdown();
      for (auto& s : info_subs_)
        s.shutdown();
      std::lock_guard<std::mutex> l(mutex_);
      inputs_->clear();  // stale frames must not pair with the next ones
      subscribed_ = false;
      return;
    }
    if (subscribed_)
      return;
    ros::NodeHandle& nh = getNodeHandle();
    const image_transport::TransportHints hints("raw", ros::TransportHints(), getPrivateNodeHandle());
    const auto queue = static_cast<std::uint32_t>(queue_size_);
    for (const Side side : {Side::kLeft, Side::kRight})
    {
      const std::size_t i = static_cast<std::size_t>(side);
      const std::string ns = side == Side::kLeft ? "left/" : "right/";
      image_subs_[i] = it_->subscribe(
          ns + "image_rect", queue, [this, side](const ImageConstPtr& m) { onImage(side, m); }, ros::VoidPtr(), hints);
      info_subs_[i] = nh.subscribe<sensor_msgs::CameraInfo>(
          ns + "camera_info", queue, [this, side](const CameraInfoConstPtr& m) { onInfo(side, m); });
    }
    subscribed_ = true;
  }

  void onImage(Side side, const ImageConstPtr& m)
  {
    std::vector<StereoPair> pairs;
    {
      std::lock_guard<std::mutex> l(mutex_);
      auto& s = inputs_->sides[static_cast<std::size_t>(side)];
      pairs = inputs_->add(side, s.addLeft(m->header.stamp.toSec(), m));
    }
    for (const auto& p : pairs)
      process(p);
  }

  void onInfo(Side side, const CameraInfoConstPtr& m)
  {
    std::vector<StereoPair> pairs;
    {
      std::lock_guard<std::mutex> l(mutex_);
      auto& s = inputs_->sides[static_cast<std::size_t>(side)];
      pairs = inputs_->add(side, s.addRight(m->header.stamp.toSec(), m));
    }
    for (const auto& p : pairs)
      process(p);
  }

  void refuse(const std::string& why)
  {
    std::uint64_t n = 0;
    {
      std::lock_guard<std::mutex> l(mutex_);
      n = refusals_.add(why);
    }
    NODELET_ERROR_THROTTLE(5.0, "stereo pair refused (%llu so far for this reason): %s",
                           static_cast<unsigned long long>(n), why.c_str());
  }

  void process(const StereoPair& p)
  {
    const std::string why = checkPair(p.left, p.right);
    if (!why.empty())
      return refuse(why);
    auto disparity = boost::make_shared<stereo_msgs::DisparityImage>();
    disparity->header = p.left.image->header;
    disparity->image.header = p.left.image->header;
    try
    {
      image_geometry::StereoCameraModel model;
      model.fromCameraInfo(p.left.info, forStereoModel(*p.left.info, p.right.info));
      // mono8 and 8UC1 are shared, not copied.
      const cv::Mat left = cv_bridge::toCvShare(p.left.image)->image;
      const cv::Mat right = cv_bridge::toCvShare(p.right.image)->image;
      boost::recursive_mutex::scoped_lock lock(config_mutex_);
      processor_.processDisparity(left, right, model, *disparity);
      setValidWindow(disparity.get());
    }
    catch (const std::exception& e)  // OpenCV's and image_geometry's exceptions among them
    {
      return refuse(std::string("block matching failed: ") + e.what());
    }
    pub_.publish(disparity);
    std::lock_guard<std::mutex> l(mutex_);
    ++published_;
  }

  // The window where disparities can be valid (stereo_image_proc's rule, computed
  // once the image size is known: its nodelet computes it before and sends width 0).
  void setValidWindow(stereo_msgs::DisparityImage* d) const
  {
    const int border = processor_.getCorrelationWindowSize() / 2;
    const int min_d = processor_.getMinDisparity();
    const int left = processor_.getDisparityRange() + min_d + border - 1;
    const int right_margin = min_d >= 0 ? border + min_d : std::max(border, -min_d);
    const int right = static_cast<int>(d->image.width) - 1 - right_margin;
    const int top = border;
    const int bottom = static_cast<int>(d->image.height) - 1 - border;
    if (right <= left || bottom <= top)
      return;  // an image too small for the search range: no valid window
    d->valid_window.x_offset = static_cast<std::uint32_t>(left);
    d->valid_window.y_offset = static_cast<std::uint32_t>(top);
    d->valid_window.width = static_cast<std::uint32_t>(right - left);
    d->valid_window.height = static_cast<std::uint32_t>(bottom - top);
  }

  // stereo_image_proc's DisparityNodelet::configCb (called under config_mutex_).
  void configure(Config& config, std::uint32_t /*level*/)
  {
    config.prefilter_size |= 0x1;                                 // must be odd
    config.correlation_window_size |= 0x1;                        // must be odd
    config.disparity_range = (config.disparity_range / 16) * 16;  // must be a multiple of 16
    processor_.setPreFilterCap(config.prefilter_cap);
    processor_.setCorrelationWindowSize(config.correlation_window_size);
    processor_.setMinDisparity(config.min_disparity);
    processor_.setDisparityRange(config.disparity_range);
    processor_.setUniquenessRatio(static_cast<float>(config.uniqueness_ratio));
    processor_.setSpeckleSize(config.speckle_size);
    processor_.setSpeckleRange(config.speckle_range);
    if (config.stereo_algorithm == stereo_image_proc::Disparity_StereoBM)
    {
      processor_.setStereoType(stereo_image_proc::StereoProcessor::BM);
      processor_.setPreFilterSize(config.prefilter_size);
      processor_.setTextureThreshold(config.texture_threshold);
    }
    else
    {
      processor_.setStereoType(stereo_image_proc::StereoProcessor::SGBM);
      processor_.setSgbmMode(config.fullDP ? 1 : 0);
      processor_.setP1(static_cast<int>(config.P1));
      processor_.setP2(static_cast<int>(config.P2));
      processor_.setDisp12MaxDiff(config.disp12MaxDiff);
    }
    NODELET_INFO("disparity search %d..%d px, %s", config.min_disparity,
                 config.min_disparity + config.disparity_range - 1,
                 config.stereo_algorithm == stereo_image_proc::Disparity_StereoBM ? "StereoBM" : "StereoSGBM");
  }

  void report(diagnostic_updater::DiagnosticStatusWrapper& s)
  {
    std::lock_guard<std::mutex> l(mutex_);
    const stereo::PairingStats& st = inputs_->pairs.stats();
    const std::uint64_t skew_drops = st.droppedBy(DropReason::kNoPartner) + st.droppedBy(DropReason::kNearerFrame);
    const std::uint64_t other_drops = st.droppedBy(DropReason::kLate) + st.droppedBy(DropReason::kQueueFull);
    const std::uint64_t info_drops =
        inputs_->sides[0].stats().droppedTotal() + inputs_->sides[1].stats().droppedTotal();
    const std::uint64_t drops = skew_drops + other_drops + info_drops;
    s.add("subscribed", subscribed_);
    s.add("pairs used", st.pairs);
    s.add("restarts after the clock stepped back", st.clock_steps);
    s.add("dropped for skew", skew_drops);
    s.add("dropped for skew (left)", st.dropped[0][0] + st.dropped[0][1]);
    s.add("dropped for skew (right)", st.dropped[1][0] + st.dropped[1][1]);
    s.add("dropped late or queue full", other_drops);
    s.add("camera_info stamp mismatches", info_drops);
    s.addf("mean |skew| (ms)", "%.3f", 1e3 * st.meanAbsSkew());
    s.addf("max |skew| (ms)", "%.3f", 1e3 * st.max_abs_skew);
    s.addf("last skew (ms)", "%.3f", 1e3 * st.last_skew);
    s.addf("max stereo skew (ms)", "%.3f", 1e3 * inputs_->pairs.options().max_skew);
    s.add("disparity images", published_);
    const std::uint64_t refused = refusals_.report(s);
    const std::uint64_t new_drops = drops - reported_drops_;
    reported_drops_ = drops;
    if (new_drops > 0 || refused > 0)
      s.summaryf(diagnostic_msgs::DiagnosticStatus::WARN,
                 "%llu frames dropped, %llu pairs refused since the last report",
                 static_cast<unsigned long long>(new_drops), static_cast<unsigned long long>(refused));
    else
      s.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "pairing within %.1f ms",
                 1e3 * inputs_->pairs.options().max_skew);
  }

  int queue_size_ = 5;
  std::mutex connect_mutex_;             // the subscriptions
  std::mutex mutex_;                     // inputs_ and the counters
  boost::recursive_mutex config_mutex_;  // processor_ (dynamic_reconfigure locks it too)
  stereo_image_proc::StereoProcessor processor_;
  std::unique_ptr<StereoInputs> inputs_;
  Refusals refusals_;
  std::uint64_t published_ = 0, reported_drops_ = 0;
  bool subscribed_ = false;
  std::unique_ptr<dynamic_reconfigure::Server<Config>> reconfigure_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer timer_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Subscriber image_subs_[2];
  ros::Subscriber info_subs_[2];
  ros::Publisher pub_;
};

namespace
{
// "" if the disparity image is a float image of the colour image's size; else why not.
std::string checkDisparity(const stereo_msgs::DisparityImage& d, const sensor_msgs::Image& color)
{
  const sensor_msgs::Image& i = d.image;
  if (i.encoding != enc::TYPE_32FC1)
    return "disparity encoding '" + i.encoding + "' is not 32FC1";
  if (i.width == 0 || i.height == 0 || i.width > kMaxSide || i.height > kMaxSide)
    return "disparity image of " + std::to_string(i.width) + "x" + std::to_string(i.height);
  if (std::uint64_t{i.step} < std::uint64_t{i.width} * 4 ||
      std::uint64_t{i.data.size()} < std::uint64_t{i.step} * i.height)
    return "disparity data shorter than its width, step and height say";
  if (i.width != color.width || i.height != color.height)
    return "disparity and colour image sizes differ";
  if (!std::isfinite(d.f) || !std::isfinite(d.T) || d.f <= 0 || d.T <= 0 || !std::isfinite(d.min_disparity) ||
      !std::isfinite(d.max_disparity))
    return "disparity with no valid f, T or search range";
  return "";
}

// The colour channels' layout: *channels bytes a pixel, red at byte *r and so on. The
// cloud's rgb packs them as stereo_image_proc does: 0x00RRGGBB in a float32.
bool colourReader(const std::string& encoding, int* channels, int* r, int* g, int* b)
{
  if (encoding == enc::MONO8 || encoding == enc::TYPE_8UC1)
    *channels = 1, *r = *g = *b = 0;
  else if (encoding == enc::RGB8)
    *channels = 3, *r = 0, *g = 1, *b = 2;
  else if (encoding == enc::BGR8)
    *channels = 3, *r = 2, *g = 1, *b = 0;
  else if (encoding == enc::RGBA8)
    *channels = 4, *r = 0, *g = 1, *b = 2;
  else if (encoding == enc::BGRA8)
    *channels = 4, *r = 2, *g = 1, *b = 0;
  else
    return false;
  return true;
}

}  // namespace

class PointCloud2Nodelet : public nodelet::Nodelet
{
private:
  using CloudPairer = stereo::StampPairer<CameraFrame, DisparityImageConstPtr>;

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    bool approximate = false;
    try
    {
      readParam(pnh, "queue_size", &queue_size_, "an integer");
      readParam(pnh, "approximate_sync", &approximate, "a boolean");
      if (queue_size_ < 1 || queue_size_ > 1000)
        badParam(pnh, "queue_size", "must be in 1..1000");
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      throw;
    }
    if (approximate)
      NODELET_INFO(
          "~approximate_sync is accepted for stereo_image_proc's sake and changes nothing: the colour "
          "image and the disparity carry the same (left) stamp");
    left_.reset(new FramePairer(exactOptions(queue_size_)));
    cloud_pairs_.reset(new CloudPairer(exactOptions(queue_size_)));
    updater_.reset(new diagnostic_updater::Updater(nh, pnh, pnh.getNamespace()));
    updater_->setHardwareID(nh.getNamespace());
    updater_->add("point cloud", [this](diagnostic_updater::DiagnosticStatusWrapper& s) { report(s); });
    timer_ = nh.createWallTimer(ros::WallDuration(0.25), [this](const ros::WallTimerEvent&) { updater_->update(); });
    it_.reset(new image_transport::ImageTransport(nh));
    std::lock_guard<std::mutex> lock(connect_mutex_);
    auto cb = [this](const ros::SingleSubscriberPublisher&) { connect(); };
    pub_ = nh.advertise<sensor_msgs::PointCloud2>("points2", 1, cb, cb);
  }

  // Subscribes while `points2` has subscribers.
  void connect()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    if (pub_.getNumSubscribers() == 0)
    {
      image_sub_.shutdown();
      left_info_sub_.shutdown();
      right_info_sub_.shutdown();
      disparity_sub_.shutdown();
      std::lock_guard<std::mutex> l(mutex_);
      left_->clear();
      cloud_pairs_->clear();
      subscribed_ = false;
      return;
    }
    if (subscribed_)
      return;
    ros::NodeHandle& nh = getNodeHandle();
    const auto queue = static_cast<std::uint32_t>(queue_size_);
    const image_transport::TransportHints hints("raw", ros::TransportHints(), getPrivateNodeHandle());
    image_sub_ = it_->subscribe(
        "left/image_rect_color", queue, [this](const ImageConstPtr& m) { onColour(m); }, ros::VoidPtr(), hints);
    left_info_sub_ = nh.subscribe<sensor_msgs::CameraInfo>("left/camera_info", queue,
                                                           [this](const CameraInfoConstPtr& m) { onLeftInfo(m); });
    right_info_sub_ = nh.subscribe<sensor_msgs::CameraInfo>("right/camera_info", queue,
                                                            [this](const CameraInfoConstPtr& m)
                                                            {
                                                              std::lock_guard<std::mutex> l(mutex_);
                                                              right_info_ = m;
                                                            });
    disparity_sub_ = nh.subscribe<stereo_msgs::DisparityImage>(
        "disparity", queue, [this](const DisparityImageConstPtr& m) { onDisparity(m); });
    subscribed_ = true;
  }

  template <typename M>
  static double stamp(const M& m)
  {
    return m->header.stamp.toSec();
  }

  void onColour(const ImageConstPtr& m)
  {
    std::vector<CloudPairer::Pair> pairs;
    {
      std::lock_guard<std::mutex> l(mutex_);
      pairs = withDisparities(left_->addLeft(stamp(m), m));
    }
    for (const auto& p : pairs)
      process(p);
  }

  void onLeftInfo(const CameraInfoConstPtr& m)
  {
    std::vector<CloudPairer::Pair> pairs;
    {
      std::lock_guard<std::mutex> l(mutex_);
      pairs = withDisparities(left_->addRight(stamp(m), m));
    }
    for (const auto& p : pairs)
      process(p);
  }

  // (under mutex_) The colour frames completed, paired with their disparities.
  std::vector<CloudPairer::Pair> withDisparities(std::vector<FramePairer::Pair> frames)
  {
    std::vector<CloudPairer::Pair> out;
    for (auto& f : frames)
      for (auto& p : cloud_pairs_->addLeft(f.left_stamp, CameraFrame{std::move(f.left), std::move(f.right)}))
        out.push_back(std::move(p));
    return out;
  }

  void onDisparity(const DisparityImageConstPtr& m)
  {
    std::vector<CloudPairer::Pair> pairs;
    {
      std::lock_guard<std::mutex> l(mutex_);
      pairs = cloud_pairs_->addRight(stamp(m), m);
    }
    for (const auto& p : pairs)
      process(p);
  }

  void process(const CloudPairer::Pair& p)
  {
    const sensor_msgs::Image& color = *p.left.image;
    std::string why = checkFrame(color, *p.left.info, false);
    if (why.empty())
      why = checkDisparity(*p.right, color);
    int channels = 0, r = 0, g = 0, b = 0;
    if (why.empty() && !colourReader(color.encoding, &channels, &r, &g, &b))
      why = "colour encoding '" + color.encoding + "' is not mono8, rgb8, bgr8, rgba8 or bgra8";
    if (!why.empty())
      return refuse(why);
    const CameraInfoConstPtr right_info = checkRightInfo(*p.right);
    image_geometry::PinholeCameraModel left;
    left.fromCameraInfo(p.left.info);
    // The disparity was adjusted by the principal points' offset (cx_left - cx_right):
    // its search range, and so which pixels are invalid, is the raw one.
    const double cx_offset = right_info && right_info->P[0] > 0 ? left.cx() - right_info->P[2] : 0.0;
    auto cloud = boost::make_shared<sensor_msgs::PointCloud2>();
    stereo::initCloud(color.header, color.width, color.height, cloud.get());
    stereo::fillPoints(*p.right, left, cx_offset, cloud.get());
    stereo::fillColours(color, channels, r, g, b, cloud.get());
    pub_.publish(cloud);
    std::lock_guard<std::mutex> l(mutex_);
    ++published_;
  }

  // The geometry is the disparity's; a right camera_info that disagrees with it is worth
  // a word (a recalibration on the fly), not a refusal.
  CameraInfoConstPtr checkRightInfo(const stereo_msgs::DisparityImage& d)
  {
    CameraInfoConstPtr right;
    {
      std::lock_guard<std::mutex> l(mutex_);
      right = right_info_;
    }
    if (!right || right->P[0] <= 0)
    {
      NODELET_WARN_THROTTLE(10.0,
                            "no right camera_info yet: invalid disparities are told by the search range "
                            "alone (no principal-point offset)");
      return right;
    }
    const double baseline = -right->P[3] / right->P[0];
    if (std::fabs(baseline - d.T) > 1e-4 || std::fabs(right->P[0] - d.f) > 1e-3 * right->P[0])
      NODELET_WARN_THROTTLE(10.0,
                            "right camera_info (fx %.3f, baseline %.4f m) differs from the disparity's "
                            "(f %.3f, T %.4f m): the cloud uses the disparity's",
                            right->P[0], baseline, static_cast<double>(d.f), static_cast<double>(d.T));
    return right;
  }

  void refuse(const std::string& why)
  {
    std::uint64_t n = 0;
    {
      std::lock_guard<std::mutex> l(mutex_);
      n = refusals_.add(why);
    }
    NODELET_ERROR_THROTTLE(5.0, "point cloud input refused (%llu so far for this reason): %s",
                           static_cast<unsigned long long>(n), why.c_str());
  }

  void report(diagnostic_updater::DiagnosticStatusWrapper& s)
  {
    std::lock_guard<std::mutex> l(mutex_);
    const std::uint64_t drops = left_->stats().droppedTotal() + cloud_pairs_->stats().droppedTotal();
    s.add("subscribed", subscribed_);
    s.add("clouds", published_);
    s.add("camera_info stamp mismatches", left_->stats().droppedTotal());
    s.add("colour images without their disparity", cloud_pairs_->stats().droppedOn(Side::kLeft));
    s.add("disparities without their colour image", cloud_pairs_->stats().droppedOn(Side::kRight));
    s.add("right camera_info received", right_info_ != nullptr);
    const std::uint64_t refused = refusals_.report(s);
    const std::uint64_t new_drops = drops - reported_drops_;
    reported_drops_ = drops;
    if (new_drops > 0 || refused > 0)
      s.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "%llu inputs dropped, %llu refused since the last report",
                 static_cast<unsigned long long>(new_drops), static_cast<unsigned long long>(refused));
    else
      s.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
  }

  int queue_size_ = 30;                       // colour images wait one disparity computation for theirs
  std::mutex connect_mutex_;                  // the subscriptions
  std::mutex mutex_;                          // the pairers, right_info_ and the counters
  std::unique_ptr<FramePairer> left_;         // colour image <-> left camera_info
  std::unique_ptr<CloudPairer> cloud_pairs_;  // (image, camera_info) <-> disparity
  CameraInfoConstPtr right_info_;
  Refusals refusals_;
  std::uint64_t published_ = 0, reported_drops_ = 0;
  bool subscribed_ = false;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer timer_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Subscriber image_sub_;
  ros::Subscriber left_info_sub_, right_info_sub_, disparity_sub_;
  ros::Publisher pub_;
};

}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::DisparityNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::PointCloud2Nodelet, nodelet::Nodelet)
