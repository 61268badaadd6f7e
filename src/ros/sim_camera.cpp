#include "servosila_engineer/ros/sim_camera.h"

#include <linux/videodev2.h>

#include <chrono>
#include <cmath>
#include <future>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <ros/package.h>

#include "servosila_engineer/camera/v4l2_output.h"
#include "servosila_engineer/grasp/mlp.h"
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

std::string describeRobot(const grasp::GripperPose& p, const std::string& frame)
{
  char b[160];
  std::snprintf(b, sizeof b, "grasp in %s: x %.4f y %.4f z %.4f, approach pitch %.1f deg", frame.c_str(), p.x, p.y, p.z,
                p.pitch);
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
  std::string view = "thesis";
  readParam(pnh_, "view", &view, "a string (thesis or robot)");
  if (view != "thesis" && view != "robot")
    badParam(pnh_, "view", "'" + view + "' is not thesis or robot");
  p.robot_view = view == "robot";
  if (p.robot_view)
  {
    const std::string pkg = ros::package::getPath("servosila_engineer");
    p.model = (pkg.empty() ? std::string("config") : pkg + "/config") + "/grasp_model_robot.yaml";
    readParam(pnh_, "model", &p.model, "a string (a grasp_sim model file with a robot_view block)");
    readParam(pnh_, "use_tf", &p.use_tf, "true or false");
    grasp::Model model;
    const std::string e = grasp::loadModel(p.model, &model);
    if (!e.empty())
      badParam(pnh_, "model", e);
    if (!model.has_robot_view)
      badParam(pnh_, "model", p.model + " has no robot_view block: it is a model of the thesis's view");
    p.view = model.robot_view;
    p.frame_id = p.view.camera_frame;
    p.world_frame = p.view.frame;
    p.width = p.view.intrinsics.width;
    p.height = p.view.intrinsics.height;
    if (!p.output_device.empty())
      badParam(pnh_, "output_device", "the robot view publishes ROS images only");
  }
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
  if (params_.robot_view)
  {
    tf_buffer_.reset(new tf2_ros::Buffer());
    tf_listener_.reset(new tf2_ros::TransformListener(*tf_buffer_, nh_));
    thread_ = std::thread([this, &ready] { robotRenderLoop(&ready); });
  }
  else
  {
    thread_ = std::thread([this, &ready] { renderLoop(&ready); });
  }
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
    recordFrame(e, ms, output.isOpen());
  }
}

bool SimCamera::cameraPose(grasp::RigidPose* pose, ros::Time* stamp, std::string* why)
{
  if (!params_.use_tf)
  {
    *pose = params_.view.camera_pose;
    *stamp = ros::Time::now();
    return true;
  }
  try
  {
    const geometry_msgs::TransformStamped t =
        tf_buffer_->lookupTransform(params_.view.frame, params_.view.camera_frame, ros::Time(0));
    pose->t = {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z};
    pose->q = {t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w};
    // The pose of that moment: the image is stamped with it, so that tf at the image's
    // stamp gives the camera it was drawn from (robot_state_publisher stamps tf with
    // joint_states' stamps).
    *stamp = t.header.stamp.isZero() ? ros::Time::now() : t.header.stamp;
    return true;
  }
  catch (const tf2::TransformException& e)
  {
    *why = std::string("no camera pose from tf (") + params_.view.frame + " <- " + params_.view.camera_frame +
           "): " + e.what();
    return false;
  }
}

void SimCamera::robotRenderLoop(std::promise<std::string>* ready_promise)
{
  std::promise<std::string>& ready = *ready_promise;
  grasp::RobotSceneRenderer renderer(params_.view);
  if (!renderer.ok())
  {
    ready.set_value("cannot render: " + renderer.error());
    return;
  }
  const grasp::CameraIntrinsics& k = params_.view.intrinsics;
  ROS_INFO("sim_camera: the robot's view of %s, %dx%d (fx %.1f) at %.1f Hz, the camera %s; %s", params_.model.c_str(),
           k.width, k.height, k.fx, params_.rate,
           params_.use_tf ? ("from tf (" + params_.view.frame + " <- " + params_.view.camera_frame + ")").c_str()
                          : "at the model's posture",
           describe(params_.object).c_str());
  ready.set_value("");
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / params_.rate));
  auto next = Clock::now();
  ros::Time last_stamp;
  while (running_)
  {
    next += period;
    const auto now = Clock::now();
    if (next < now - period)
      next = now;
    std::this_thread::sleep_until(next);
    const bool images = image_pub_.getNumSubscribers() > 0, truth = truth_pub_.getNumSubscribers() > 0;
    if (!images && !truth)
      continue;
    grasp::SceneObject object;
    {
      std::lock_guard<std::mutex> l(mutex_);
      object = scene_;
    }
    grasp::RigidPose pose;
    ros::Time stamp;
    std::string e;
    if (!cameraPose(&pose, &stamp, &e))
    {
      std::lock_guard<std::mutex> l(mutex_);
      ++no_pose_;
      if (e != last_error_)
        ROS_WARN("sim_camera: %s", e.c_str());
      last_error_ = e;
      continue;
    }
    renderer.setCameraPose(pose);
    const auto t0 = Clock::now();
    grasp::RgbaFrame f;
    e = renderer.render(object, &f);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (e.empty())
    {
      if (images)
        publishImage(f, stamp);
      publishRobotTruth(grasp::robotGroundTruth(object, params_.view.table), stamp);
    }
    recordFrame(e, ms, false);
  }
}

void SimCamera::recordFrame(const std::string& error, double render_ms, bool to_output)
{
  std::lock_guard<std::mutex> l(mutex_);
  if (!error.empty())
  {
    if (error != last_error_)
      ROS_ERROR("sim_camera: %s", error.c_str());
    last_error_ = error;
    return;
  }
  last_error_.clear();
  ++frames_;
  output_frames_ += to_output ? 1 : 0;
  render_ms_ = render_ms;
}

void SimCamera::publishRobotTruth(const grasp::GripperPose& pose, const ros::Time& stamp)
{
  // The tool's pose: x (the approach) at the truth's pitch, its azimuth towards the
  // object from the base's origin (the 4-joint arm has no roll).
  geometry_msgs::PoseStamped p;
  p.header.stamp = stamp;
  p.header.frame_id = params_.view.frame;
  p.pose.position.x = pose.x;
  p.pose.position.y = pose.y;
  p.pose.position.z = pose.z;
  p.pose.orientation = approachOrientation(std::atan2(pose.y, pose.x), pose.pitch * M_PI / 180.0);
  truth_pub_.publish(p);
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
  // The thesis's camera is orthographic: no pinhole model, so K and P stay zero (the
  // scene's projection is in README, "sim_camera"). The robot's view is a pinhole
  // camera without distortion: the view's intrinsics.
  sensor_msgs::CameraInfoPtr info(new sensor_msgs::CameraInfo);
  info->header = img->header;
  info->width = img->width;
  info->height = img->height;
  if (params_.robot_view)
  {
    const grasp::CameraIntrinsics& k = params_.view.intrinsics;
    info->distortion_model = "plumb_bob";
    info->D.assign(5, 0.0);
    info->K = {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
    info->R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
    info->P = {k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  }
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
  res.message = describe(o) + "; " +
                (params_.robot_view ? describeRobot(grasp::robotGroundTruth(o, params_.view.table), params_.view.frame)
                                    : describe(grasp::groundTruthGrasp(o)));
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
  status.add("ground truth",
             params_.robot_view ? describeRobot(grasp::robotGroundTruth(scene_, params_.view.table), params_.view.frame)
                                : describe(grasp::groundTruthGrasp(scene_)));
  status.add("view", params_.robot_view ? "robot (" + params_.model + ")" : std::string("thesis"));
  status.add("frames without a camera pose", no_pose_);
  status.add("output device", params_.output_device.empty() ? std::string("none") : params_.output_device);
}

}  // namespace servosila_engineer
