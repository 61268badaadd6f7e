#include "servosila_engineer/ros/grasp_estimator.h"

#include <ros/package.h>

#include <chrono>
#include <cmath>
#include <sstream>

#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/image_encodings.h>

#include <opencv2/imgproc.hpp>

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
  readParam(pnh_, "frame", &p.frame, "a string (the frame grasp poses are wanted in)");
  if (pnh_.hasParam("observation_posture") && !pnh_.getParam("observation_posture", p.posture))
    badParam(pnh_, "observation_posture", "must be a list of numbers (rad: waist, shoulder, elbow, neck)");
  readParam(pnh_, "posture_tolerance", &p.posture_tolerance, "a number (rad)");
  readParam(pnh_, "camera_tolerance", &p.camera_tolerance, "a number (m)");
  readParam(pnh_, "camera_angle_tolerance", &p.camera_angle_tolerance, "a number (rad)");
  readParam(pnh_, "transform_timeout", &p.transform_timeout, "a number (s)");
  if (!(p.posture_tolerance > 0.0) || !(p.camera_tolerance > 0.0) || !(p.camera_angle_tolerance > 0.0) ||
      !(p.transform_timeout >= 0.0))
    badParam(pnh_, "posture_tolerance",
             "~posture_tolerance, ~camera_tolerance and ~camera_angle_tolerance must be > 0, ~transform_timeout >= 0");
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
                             " outputs; the estimator needs 7 descriptors in and 4 out (x y z roll, or x y z pitch)");
  robot_ = model_.has_robot_view;
  if (!robot_ && !pnh_.hasParam("world_frame"))
    params_.world_frame = model_.frame;
  if (robot_)
  {
    // The frame and the posture it was trained for must be the ones in use.
    params_.world_frame = model_.frame;
    if (!params_.frame.empty())
    {
      const std::string why = grasp::checkModelFrame(model_, params_.frame);
      if (!why.empty())
        throw std::runtime_error("grasp_estimator: " + params_.model + ": " + why + " (~frame)");
    }
    const grasp::ArmPosture& trained = model_.robot_view.posture;
    if (!params_.posture.empty())
    {
      std::string why;
      const double off = grasp::postureDeviation(model_, trained.joints, params_.posture, &why);
      if (params_.posture.size() != trained.joints.size() || !(off <= params_.posture_tolerance))
      {
        std::ostringstream m;
        m << "grasp_estimator: " << params_.model << " was trained for the observation posture";
        for (std::size_t i = 0; i < trained.joints.size(); ++i)
          m << " " << trained.joints[i] << " " << trained.positions[i];
        m << " rad; ~observation_posture is";
        for (double q : params_.posture)
          m << " " << q;
        m << (why.empty() ? "" : " (" + why + ")") << ": another posture needs a model trained for it";
        throw std::runtime_error(m.str());
      }
    }
    params_.segment.min_area = model_.robot_view.min_area;
    tf_buffer_.reset(new tf2_ros::Buffer());
    tf_listener_.reset(new tf2_ros::TransformListener(*tf_buffer_, nh_));
  }
  finder_ = grasp::RegionFinder(params_.segment);
  pose_pub_ = nh_.advertise<geometry_msgs::PoseStamped>("grasp_pose", 5);
  descriptors_pub_ = nh_.advertise<GraspDescriptors>("grasp_descriptors", 5);
  debug_pub_ = pit_.advertise("debug_image", 1);
  updater_.setHardwareID(params_.model);
  updater_.add("grasp estimator", this, &GraspEstimator::diagnose);
  sub_ = it_.subscribe("image_raw", static_cast<std::uint32_t>(params_.queue_size), &GraspEstimator::onImage, this);
  diag_timer_ = nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  ROS_INFO("grasp_estimator: model %s (%s view, poses in %s), images from %s", params_.model.c_str(),
           robot_ ? "the robot's" : "the thesis's", params_.world_frame.c_str(), sub_.getTopic().c_str());
}

namespace
{
/// The orientation of a predicted grasp y (x y z and the network's fourth output).
geometry_msgs::Quaternion graspOrientation(const Eigen::VectorXd& y, bool robot_view)
{
  if (robot_view)
  {
    // x y z and the approach pitch (degrees) in the model's frame; the azimuth
    // towards the object (a 4-joint arm has no roll).
    // (A pitch past straight down or up would turn the approach back: clamped.)
    const double pitch = std::max(-90.0, std::min(90.0, y(3)));
    return approachOrientation(std::atan2(y(1), y(0)), pitch * M_PI / 180.0);
  }
  else
  {
    // The network predicts x, y, z and roll; every object of the thesis's sets had
    // yaw 0, and so has the gripper here.
    return gripperOrientation(y(3), 0.0, 0.0);
  }
}

/// The descriptors of an image as a message, with the image's header.
GraspDescriptors descriptorsMessage(const std_msgs::Header& header, const grasp::Descriptors& d)
{
  GraspDescriptors dm;
  dm.header = header;
  dm.centroid_x = d.centroid_x;
  dm.centroid_y = d.centroid_y;
  dm.orientation = d.orientation;
  dm.major_axis = d.major_axis;
  dm.minor_axis = d.minor_axis;
  dm.axis_ratio = d.axis_ratio;
  dm.eccentricity = d.eccentricity;
  dm.area = static_cast<std::uint32_t>(d.area);
  return dm;
}
}  // namespace

std::string GraspImageInput::take(const sensor_msgs::Image& msg, Pixels* out)
{
  *out = Pixels();
  std::string e = image::checkImage(msg.width, msg.height, msg.step, msg.data.size(), msg.encoding);
  // (checkImage keeps the sizes within image::kMaxImageSide: the int conversions are exact.)
  const int w = static_cast<int>(msg.width), h = static_cast<int>(msg.height);
  if (e.empty() && msg.encoding == sensor_msgs::image_encodings::RGB8)
  {
    // rgb8 is segmented in place.
    *out = Pixels{msg.data.data(), msg.step, w, h};
    return e;
  }
  if (e.empty())
    e = image::toRgb(msg.data.data(), msg.data.size(), w, h, msg.step, msg.encoding, &rgb_);
  if (!e.empty())
  {
    ++refused_;
    return e;
  }
  *out = Pixels{rgb_.data(), static_cast<std::size_t>(w) * 3, w, h};
  return e;
}

void GraspEstimator::onImage(const sensor_msgs::ImageConstPtr& msg)
{
  const auto t0 = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> l(mutex_);
  ++frames_;
  encoding_ = msg->encoding;
  GraspImageInput::Pixels px;
  const std::string e = input_.take(*msg, &px);
  if (!e.empty())
  {
    ++bad_;
    last_bad_ = true;
    last_problem_ = sub_.getTopic() + ": image refused: " + e;
    ROS_WARN_THROTTLE(5.0, "grasp_estimator: %s (%llu refused so far)", last_problem_.c_str(),
                      static_cast<unsigned long long>(input_.refused()));
    return;
  }
  last_bad_ = false;
  // What the segmentation sees: the image, or the robot view's scaled copy of it.
  GraspImageInput::Pixels view = px;
  if (robot_)
  {
    if (!fromTrainedCameraPoseLocked(*msg))
      return;
    if (!scaleToModelViewLocked(&view))
      return;
  }
  grasp::Descriptors d;
  std::string why;
  const bool found = finder_.describe(view.data, view.width, view.height, view.stride, &d, &why);
  last_found_ = found;
  if (found)
  {
    ++found_;
    publishGraspLocked(*msg, d);
  }
  else
  {
    ++not_found_;
    last_problem_ = "no object found: " + why;
  }
  if (debug_pub_.getNumSubscribers() > 0 && view.width == px.width && view.height == px.height)
    publishDebug(*msg, px, found, d);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ms_last_ = ms;
  ms_max_ = std::max(ms_max_, ms);
  ms_sum_ += ms;
}

bool GraspEstimator::fromTrainedCameraPoseLocked(const sensor_msgs::Image& msg)
{
  const std::string off = checkCameraPose(msg);
  if (!off.empty())
  {
    ++other_posture_;
    last_found_ = false;
    last_problem_ = off;
    ROS_WARN_THROTTLE(5.0, "grasp_estimator: %s: no grasp_pose", off.c_str());
    return false;
  }
  return true;
}

bool GraspEstimator::scaleToModelViewLocked(GraspImageInput::Pixels* view)
{
  const int w = view->width, h = view->height;
  // The network saw images of the view's size: scale to it (the same aspect only).
  const grasp::CameraIntrinsics& k = model_.robot_view.intrinsics;
  if (w != k.width || h != k.height)
  {
    if (std::fabs(static_cast<double>(w) * k.height - static_cast<double>(h) * k.width) >
        0.01 * static_cast<double>(w) * k.height)
    {
      ++bad_;
      last_bad_ = true;
      last_problem_ = sub_.getTopic() + ": " + std::to_string(w) + "x" + std::to_string(h) +
                      " does not have the aspect of the model's " + std::to_string(k.width) + "x" +
                      std::to_string(k.height);
      ROS_ERROR_THROTTLE(5.0, "grasp_estimator: %s", last_problem_.c_str());
      return false;
    }
    const cv::Mat in(h, w, CV_8UC3, const_cast<std::uint8_t*>(view->data), view->stride);
    scaled_.resize(static_cast<std::size_t>(k.width) * k.height * 3);
    cv::Mat out(k.height, k.width, CV_8UC3, scaled_.data());
    cv::resize(in, out, out.size(), 0, 0, cv::INTER_AREA);
    view->data = scaled_.data();
    view->stride = static_cast<std::size_t>(k.width) * 3;
    view->width = k.width;
    view->height = k.height;
  }
  return true;
}

void GraspEstimator::publishGraspLocked(const sensor_msgs::Image& msg, const grasp::Descriptors& d)
{
  const auto f = d.features();
  const Eigen::VectorXd y = model_.predict(Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(f.data(), 7)));
  geometry_msgs::PoseStamped pose;
  pose.header.stamp = msg.header.stamp;
  pose.header.frame_id = params_.world_frame;
  pose.pose.position.x = y(0);
  pose.pose.position.y = y(1);
  pose.pose.position.z = y(2);
  pose.pose.orientation = graspOrientation(y, robot_);
  const GraspDescriptors dm = descriptorsMessage(msg.header, d);
  if (y.allFinite())
    pose_pub_.publish(pose);
  descriptors_pub_.publish(dm);
}

std::string GraspEstimator::checkCameraPose(const sensor_msgs::Image& msg)
{
  const grasp::RobotView& v = model_.robot_view;
  if (msg.header.frame_id != v.camera_frame)
    return "the image is from '" + msg.header.frame_id + "', the model was trained on '" + v.camera_frame + "'";
  geometry_msgs::TransformStamped t;
  try
  {
    t = tf_buffer_->lookupTransform(v.frame, v.camera_frame, msg.header.stamp,
                                    ros::Duration(params_.transform_timeout));
  }
  catch (const tf2::TransformException& e)
  {
    return std::string("cannot check the camera's pose at the image's stamp: ") + e.what();
  }
  const auto& p = t.transform.translation;
  const double dx = p.x - v.camera_pose.t[0], dy = p.y - v.camera_pose.t[1], dz = p.z - v.camera_pose.t[2];
  const double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
  const auto& q = t.transform.rotation;
  const auto& m = v.camera_pose.q;
  const double dot = std::fabs(q.x * m[0] + q.y * m[1] + q.z * m[2] + q.w * m[3]);
  const double angle = 2.0 * std::acos(std::min(1.0, dot));  // rad between the two orientations
  if (dist <= params_.camera_tolerance && angle <= params_.camera_angle_tolerance)
    return std::string();
  char b[256];
  std::snprintf(b, sizeof b,
                "the image was taken from another posture: the camera is %.1f cm and %.1f deg from where the model "
                "was trained (tf %s <- %s)",
                dist * 100.0, angle * 180.0 / M_PI, v.frame.c_str(), v.camera_frame.c_str());
  return b;
}

void GraspEstimator::publishDebug(const sensor_msgs::Image& in, const GraspImageInput::Pixels& px, bool found,
                                  const grasp::Descriptors& d)
{
  // (in's sizes are px's: checked by GraspImageInput::take, at most image::kMaxImageSide.)
  sensor_msgs::ImagePtr out(new sensor_msgs::Image);
  out->header = in.header;
  out->width = in.width;
  out->height = in.height;
  out->encoding = sensor_msgs::image_encodings::RGB8;
  out->step = in.width * 3;
  out->data.resize(static_cast<std::size_t>(out->step) * out->height);
  const std::vector<std::uint8_t>& mask = finder_.mask();
  for (std::size_t r = 0; r < in.height; ++r)
    for (std::size_t c = 0; c < in.width; ++c)
    {
      const std::uint8_t* p = px.data + r * px.stride + c * 3;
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
  status.add("images refused", input_.refused());
  if (robot_)
    status.add("images from another posture", other_posture_);
  status.add("encoding", encoding_);
  status.add("processing ms (last)", ms_last_);
  const unsigned long processed = found_ + not_found_;
  status.add("processing ms (mean)", processed ? ms_sum_ / static_cast<double>(processed) : 0.0);
  status.add("processing ms (max)", ms_max_);
  status.add("last problem", last_problem_.empty() ? std::string("none") : last_problem_);
}

}  // namespace servosila_engineer
