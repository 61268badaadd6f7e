#include "servosila_engineer/ros/sim_camera.h"

#include <linux/videodev2.h>

#include <chrono>
#include <cmath>
#include <future>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include "servosila_engineer/camera/v4l2_output.h"
#include "servosila_engineer/grasp/renderer.h"
#include "servosila_engineer/image/convert.h"
#include "servosila_engineer/ros/grasp_pose.h"
#include "servosila_engineer/ros/params.h"

namespace servosila_engineer
{
namespace
{
std::string describe(const grasp::SceneObject& o)
{
  char b[160];
  if (o.type == grasp::ObjectType::kBox)
    std::snprintf(b, sizeof b, "box %.3f x %.3f m at x %.3f z %.3f, yaw %.1f deg", o.height, o.length, o.x, o.z, o.yaw);
  else
    std::snprintf(b, sizeof b, "%s at x %.3f z %.3f", grasp::objectName(o.type), o.x, o.z);
  return b;
}

std::string describe(const grasp::GripperPose& p)
{
  char b[128];
  std::snprintf(b, sizeof b, "grasp x %.4f y %.4f z %.4f roll %.1f yaw %.1f", p.x, p.y, p.z, p.roll, p.yaw);
  return b;
}

}  // namespace

SimCamera::SimCamera(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), pnh_(private_nh), it_(nh), updater_(nh, private_nh, private_nh.getNamespace())
{
}

SimCamera::~SimCamera()
{
  stop();
}

SimCameraParams SimCamera::readParams() const
{
  SimCameraParams p;
  std::string object = grasp::objectName(p.object.type);
  readParam(pnh_, "object", &object, "a string (box, cylinder or glass)");
  if (!grasp::parseObjectType(object, &p.object.type))
    badParam(pnh_, "object", "'" + object + "' is not box, cylinder or glass");
  readParam(pnh_, "height", &p.object.height, "a number (m)");
  readParam(pnh_, "length", &p.object.length, "a number (m)");
  readParam(pnh_, "x", &p.object.x, "a number (m)");
  readParam(pnh_, "z", &p.object.z, "a number (m)");
  readParam(pnh_, "yaw", &p.object.yaw, "a number (degrees)");
  const std::string why = grasp::checkSceneObject(p.object);
  if (!why.empty())
    badParam(pnh_, "object", why);
  readParam(pnh_, "gripper", &p.gripper, "true or false");
  readParam(pnh_, "rate", &p.rate, "a number (Hz)");
  if (!std::isfinite(p.rate) || p.rate <= 0.0 || p.rate > 200.0)
    badParam(pnh_, "rate", "must be in (0, 200] Hz");
  readParam(pnh_, "image_width", &p.width, "an integer (px)");
  readParam(pnh_, "image_height", &p.height, "an integer (px)");
  if (p.width < 16 || p.width > 4096 || p.width % 2 || p.height < 16 || p.height > 4096)
    badParam(pnh_, "image_width",
             "the image must be 16..4096 px each way, with an even width (" + std::to_string(p.width) + "x" +
                 std::to_string(p.height) + ")");
  readParam(pnh_, "frame_id", &p.frame_id, "a string");
  readParam(pnh_, "world_frame", &p.world_frame, "a string");
  readParam(pnh_, "output_device", &p.output_device, "a string (a V4L2 output device, or empty)");
  return p;
}

void SimCamera::start()
{
  params_ = readParams();
  scene_ = params_.object;
  image_pub_ = it_.advertiseCamera("image_raw", 1);
  truth_pub_ = nh_.advertise<geometry_msgs::PoseStamped>("grasp_truth", 1);
  updater_.setHardwareID("OSMesa " + std::to_string(params_.width) + "x" + std::to_string(params_.height));
  updater_.add("scene", this, &SimCamera::diagnose);
  // The GL context and the device belong to the render thread; it reports whether
  // it got them before start() returns.
  std::promise<std::string> ready;
  std::future<std::string> started = ready.get_future();
  running_ = true;
  thread_ = std::thread([this, &ready] { renderLoop(&ready); });
  const std::string e = started.get();
  if (!e.empty())
  {
    running_ = false;
    thread_.join();
    throw std::runtime_error("sim_camera: " + e);
  }
  scene_srv_ = pnh_.advertiseService("set_scene", &SimCamera::setScene, this);
  diag_timer_ = nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
}

void SimCamera::renderLoop(std::promise<std::string>* ready_promise)
{
  std::promise<std::string>& ready = *ready_promise;
  grasp::SceneRenderer renderer(params_.width, params_.height);
  if (!renderer.ok())
  {
    ready.set_value("cannot render: " + renderer.error());
    return;
  }
  camera::V4L2Output output;
  if (!params_.output_device.empty())
  {
    const std::string e = output.open(params_.output_device, static_cast<std::uint32_t>(params_.width),
                                      static_cast<std::uint32_t>(params_.height), V4L2_PIX_FMT_YUYV, params_.rate);
    if (!e.empty())
    {
      ready.set_value("~output_device: " + e);
      return;
    }
  }
  ROS_INFO("sim_camera: %s, %dx%d at %.1f Hz%s; %s", renderer.context()->describe().c_str(), params_.width,
           params_.height, params_.rate,
           params_.output_device.empty() ? "" : (", feeding " + params_.output_device + " (YUYV)").c_str(),
           describe(params_.object).c_str());
  ready.set_value("");
  std::vector<std::uint8_t> yuyv;
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / params_.rate));
  auto next = Clock::now();
  while (running_)
  {
    next += period;
    const auto now = Clock::now();
    if (next < now - period)
      next = now;  // fell behind: do not try to catch up
    std::this_thread::sleep_until(next);
    const bool images = image_pub_.getNumSubscribers() > 0, truth = truth_pub_.getNumSubscribers() > 0;
    if (!images && !truth && !output.isOpen())
      continue;  // nobody looks: no rendering
    grasp::SceneObject object;
    {
      std::lock_guard<std::mutex> l(mutex_);
      object = scene_;
    }
    const grasp::GripperPose pose = grasp::groundTruthGrasp(object);
    const auto t0 = Clock::now();
    grasp::RgbaFrame f;
    std::string e = renderer.renderRgba(object, params_.gripper ? &pose : nullptr, &f);
    const ros::Time stamp = ros::Time::now();
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (e.empty() && output.isOpen())
    {
      e = image::rgbToYuyv(f.data, f.width, f.height, f.stride, 4, &yuyv);
      if (e.empty())
        e = output.write(yuyv.data(), yuyv.size());
    }
    if (e.empty() && images)
      publishImage(f, stamp);
    if (e.empty() && (truth || output.isOpen()))
      publishTruth(pose, stamp);
    std::lock_guard<std::mutex> l(mutex_);
    if (!e.empty())
    {
      if (e != last_error_)
        ROS_ERROR("sim_camera: %s", e.c_str());
      last_error_ = e;
      continue;
    }
    last_error_.clear();
    ++frames_;
    output_frames_ += output.isOpen() ? 1 : 0;
    render_ms_ = ms;
  }
}

void SimCamera::publishTruth(const grasp::GripperPose& pose, const ros::Time& stamp)
{
  geometry_msgs::PoseStamped p;
  p.header.stamp = stamp;
  p.header.frame_id = params_.world_frame;
  p.pose.position.x = pose.x;
  p.pose.position.y = pose.y;
  p.pose.position.z = pose.z;
  p.pose.orientation = gripperOrientation(pose.roll, pose.yaw, pose.pitch);
  truth_pub_.publish(p);
}

void SimCamera::publishImage(const grasp::RgbaFrame& f, const ros::Time& stamp)
{
  sensor_msgs::ImagePtr img(new sensor_msgs::Image);
  img->header.stamp = stamp;
  img->header.frame_id = params_.frame_id;
  img->width = static_cast<std::uint32_t>(f.width);
  img->height = static_cast<std::uint32_t>(f.height);
  img->encoding = sensor_msgs::image_encodings::RGB8;
  img->step = img->width * 3;
  img->data.resize(static_cast<std::size_t>(img->step) * img->height);
  grasp::rgbaToRgb(f, img->data.data());
  // An orthographic camera: no pinhole model, so K and P stay zero (the scene's
  // projection is in README, "sim_camera").
  sensor_msgs::CameraInfoPtr info(new sensor_msgs::CameraInfo);
  info->header = img->header;
  info->width = img->width;
  info->height = img->height;
  image_pub_.publish(img, info);
}

void SimCamera::stop()
{
  running_ = false;
  if (thread_.joinable())
    thread_.join();
  diag_timer_.stop();
  scene_srv_.shutdown();
}

bool SimCamera::setScene(SetScene::Request& req, SetScene::Response& res)
{
  grasp::SceneObject o;
  if (!grasp::parseObjectType(req.object, &o.type))
  {
    res.success = false;
    res.message = "object '" + req.object + "' is not box, cylinder or glass";
    return true;
  }
  o.height = req.height;
  o.length = req.length;
  o.x = req.x;
  o.z = req.z;
  o.yaw = req.yaw;
  const std::string why = grasp::checkSceneObject(o);
  if (!why.empty())
  {
    res.success = false;
    res.message = why;
    return true;
  }
  {
    std::lock_guard<std::mutex> l(mutex_);
    scene_ = o;
    ++scene_serial_;
  }
  res.success = true;
  res.message = describe(o) + "; " + describe(grasp::groundTruthGrasp(o));
  ROS_INFO("sim_camera: %s", res.message.c_str());
  return true;
}

void SimCamera::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::lock_guard<std::mutex> l(mutex_);
  if (last_error_.empty())
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, describe(scene_));
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, last_error_);
  status.add("frames rendered", frames_);
  status.add("frames written to the output device", output_frames_);
  status.add("render ms (last frame)", render_ms_);
  status.add("scene changes", scene_serial_);
  status.add("ground truth", describe(grasp::groundTruthGrasp(scene_)));
  status.add("output device", params_.output_device.empty() ? std::string("none") : params_.output_device);
}

}  // namespace servosila_engineer
