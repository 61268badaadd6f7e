#include "servosila_engineer/ros/grasp_estimator.h"

#include <ros/package.h>

#include <chrono>
#include <cmath>

#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/image_encodings.h>

#include "servosila_engineer/GraspDescriptors.h"
#include "servosila_engineer/image/convert.h"
#include "servosila_engineer/ros/grasp_pose.h"
#include "servosila_engineer/ros/params.h"

namespace servosila_engineer
{
GraspEstimator::GraspEstimator(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), pnh_(private_nh), it_(nh), pit_(private_nh), updater_(nh, private_nh, private_nh.getNamespace())
{
}

GraspEstimator::~GraspEstimator()
{
  stop();
}

void GraspEstimator::stop()
{
  sub_.shutdown();
  diag_timer_.stop();
}

GraspEstimatorParams GraspEstimator::readParams() const
{
  GraspEstimatorParams p;
  const std::string pkg = ros::package::getPath("servosila_engineer");
  p.model = pkg.empty() ? std::string("config/grasp_model.yaml") : pkg + "/config/grasp_model.yaml";
  readParam(pnh_, "model", &p.model, "a string (a grasp_sim model file)");
  readParam(pnh_, "world_frame", &p.world_frame, "a string");
  readParam(pnh_, "hue_min", &p.segment.hue_min, "a number in [0, 1)");
  readParam(pnh_, "hue_max", &p.segment.hue_max, "a number in (0, 1]");
  if (!(p.segment.hue_min >= 0.0 && p.segment.hue_min < p.segment.hue_max && p.segment.hue_max <= 1.0))
    badParam(pnh_, "hue_min",
             "the hue band (" + std::to_string(p.segment.hue_min) + ", " + std::to_string(p.segment.hue_max) +
                 ") must lie in [0, 1] with ~hue_min < ~hue_max");
  int min_area = static_cast<int>(p.segment.min_area);
  readParam(pnh_, "min_area", &min_area, "an integer (px)");
  if (min_area < 0)
    badParam(pnh_, "min_area", "must be >= 0 px");
  p.segment.min_area = static_cast<std::size_t>(min_area);
  readParam(pnh_, "queue_size", &p.queue_size, "an integer");
  if (p.queue_size < 1)
    badParam(pnh_, "queue_size", "must be >= 1");
  return p;
}

void GraspEstimator::start()
{
  params_ = readParams();
  const std::string e = grasp::loadModel(params_.model, &model_);
  if (!e.empty())
    throw std::runtime_error("grasp_estimator: cannot use the model (~model): " + e);
  const auto& sizes = model_.net.sizes();
  if (sizes.front() != 7 || sizes.back() != 4)
    throw std::runtime_error("grasp_estimator: " + params_.model + ": the network has " +
                             std::to_string(sizes.front()) + " inputs and " + std::to_string(sizes.back()) +
                             " outputs; the estimator needs 7 descriptors in and x y z roll out");
  finder_ = grasp::RegionFinder(params_.segment);
  pose_pub_ = nh_.advertise<geometry_msgs::PoseStamped>("grasp_pose", 5);
  descriptors_pub_ = nh_.advertise<GraspDescriptors>("grasp_descriptors", 5);
  debug_pub_ = pit_.advertise("debug_image", 1);
  updater_.setHardwareID(params_.model);
  updater_.add("grasp estimator", this, &GraspEstimator::diagnose);
  sub_ = it_.subscribe("image_raw", static_cast<std::uint32_t>(params_.queue_size), &GraspEstimator::onImage, this);
  diag_timer_ = nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  ROS_INFO("grasp_estimator: model %s, images from %s", params_.model.c_str(), sub_.getTopic().c_str());
}

void GraspEstimator::onImage(const sensor_msgs::ImageConstPtr& msg)
{
  const auto t0 = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> l(mutex_);
  ++frames_;
  encoding_ = msg->encoding;
  const int w = static_cast<int>(msg->width), h = static_cast<int>(msg->height);
  const std::uint8_t* pixels = nullptr;
  std::size_t stride = 0;
  // rgb8 is segmented in place; everything else is converted first.
  std::string e;
  if (msg->encoding == sensor_msgs::image_encodings::RGB8 && msg->step >= msg->width * 3 &&
      msg->data.size() >= static_cast<std::size_t>(msg->step) * msg->height)
  {
    pixels = msg->data.data();
    stride = msg->step;
  }
  else
  {
    e = image::toRgb(msg->data.data(), msg->data.size(), w, h, msg->step, msg->encoding, &rgb_);
    pixels = rgb_.data();
    stride = static_cast<std::size_t>(w) * 3;
  }
  if (!e.empty())
  {
    ++bad_;
    last_bad_ = true;
    last_problem_ = sub_.getTopic() + ": " + e;
    ROS_ERROR_THROTTLE(5.0, "grasp_estimator: %s", last_problem_.c_str());
    return;
  }
  last_bad_ = false;
  grasp::Descriptors d;
  std::string why;
  const bool found = finder_.describe(pixels, w, h, stride, &d, &why);
  last_found_ = found;
  if (found)
  {
    ++found_;
    const auto f = d.features();
    const Eigen::VectorXd y = model_.predict(Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(f.data(), 7)));
    geometry_msgs::PoseStamped pose;
    pose.header.stamp = msg->header.stamp;
    pose.header.frame_id = params_.world_frame;
    pose.pose.position.x = y(0);
    pose.pose.position.y = y(1);
    pose.pose.position.z = y(2);
    // The network predicts x, y, z and roll; every object of the thesis's sets had
    // yaw 0, and so has the gripper here.
    pose.pose.orientation = gripperOrientation(y(3), 0.0, 0.0);
    GraspDescriptors dm;
    dm.header = msg->header;
    dm.centroid_x = d.centroid_x;
    dm.centroid_y = d.centroid_y;
    dm.orientation = d.orientation;
    dm.major_axis = d.major_axis;
    dm.minor_axis = d.minor_axis;
    dm.axis_ratio = d.axis_ratio;
    dm.eccentricity = d.eccentricity;
    dm.area = static_cast<std::uint32_t>(d.area);
    if (y.allFinite())
      pose_pub_.publish(pose);
    descriptors_pub_.publish(dm);
  }
  else
  {
    ++not_found_;
    last_problem_ = "no object found: " + why;
  }
  if (debug_pub_.getNumSubscribers() > 0)
  {
    if (pixels != rgb_.data())
      rgb_.assign(pixels, pixels + static_cast<std::size_t>(h) * stride);  // rgb8 in place: copy it
    publishDebug(*msg, rgb_, found, d);
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ms_last_ = ms;
  ms_max_ = std::max(ms_max_, ms);
  ms_sum_ += ms;
}

void GraspEstimator::publishDebug(const sensor_msgs::Image& in, const std::vector<std::uint8_t>& rgb, bool found,
                                  const grasp::Descriptors& d)
{
  sensor_msgs::ImagePtr out(new sensor_msgs::Image);
  out->header = in.header;
  out->width = in.width;
  out->height = in.height;
  out->encoding = sensor_msgs::image_encodings::RGB8;
  out->step = in.width * 3;
  out->data.resize(static_cast<std::size_t>(out->step) * out->height);
  const std::size_t stride = rgb.size() / std::max<std::uint32_t>(1, in.height);
  const std::vector<std::uint8_t>& mask = finder_.mask();
  for (std::uint32_t r = 0; r < in.height; ++r)
    for (std::uint32_t c = 0; c < in.width; ++c)
    {
      const std::uint8_t* p = &rgb[r * stride + c * 3];
      std::uint8_t* q = &out->data[r * out->step + c * 3];
      if (mask[r * in.width + c])
      {
        // The mask in magenta over a dimmed image.
        q[0] = static_cast<std::uint8_t>((p[0] + 255) / 2);
        q[1] = static_cast<std::uint8_t>(p[1] / 4);
        q[2] = static_cast<std::uint8_t>((p[2] + 255) / 2);
      }
      else
      {
        q[0] = static_cast<std::uint8_t>(p[0] / 2);
        q[1] = static_cast<std::uint8_t>(p[1] / 2);
        q[2] = static_cast<std::uint8_t>(p[2] / 2);
      }
    }
  if (found)
  {
    // A cross at the centroid (1-based in the descriptors).
    const int cx = static_cast<int>(std::lround(d.centroid_x)) - 1,
              cy = static_cast<int>(std::lround(d.centroid_y)) - 1;
    for (int k = -10; k <= 10; ++k)
      for (const auto& pt : {std::make_pair(cx + k, cy), std::make_pair(cx, cy + k)})
        if (pt.first >= 0 && pt.second >= 0 && pt.first < static_cast<int>(in.width) &&
            pt.second < static_cast<int>(in.height))
        {
          std::uint8_t* q = &out->data[static_cast<std::size_t>(pt.second) * out->step + pt.first * 3];
          q[0] = 0;
          q[1] = 255;
          q[2] = 0;
        }
  }
  debug_pub_.publish(out);
}

void GraspEstimator::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::lock_guard<std::mutex> l(mutex_);
  if (frames_ == 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no image yet on " + sub_.getTopic());
  else if (last_bad_)
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, last_problem_);
  else if (!last_found_)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, last_problem_);
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "object found");
  status.add("images", frames_);
  status.add("object found", found_);
  status.add("no object found", not_found_);
  status.add("unusable images", bad_);
  status.add("encoding", encoding_);
  status.add("processing ms (last)", ms_last_);
  const unsigned long processed = found_ + not_found_;
  status.add("processing ms (mean)", processed ? ms_sum_ / static_cast<double>(processed) : 0.0);
  status.add("processing ms (max)", ms_max_);
  status.add("last problem", last_problem_.empty() ? std::string("none") : last_problem_);
}

}  // namespace servosila_engineer
