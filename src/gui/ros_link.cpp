#include "servosila_engineer/gui/ros_link.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include <geometry_msgs/Twist.h>
#include <ros/serialization.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int8.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>

#include "servosila_engineer/protocol/packets.h"
#include "servosila_engineer/protocol/si_conversion.h"
#include "servosila_engineer/ros/camera_info_copy.h"
#include "servosila_engineer/teleop/arm_controller.h"

namespace servosila_engineer
{
namespace gui
{
CameraCalibration calibrationFromCameraInfo(const sensor_msgs::CameraInfo& info)
{
  CameraCalibration c;
  copyCameraInfo(info, &c);
  return c;
}

RosLink::RosLink(const LinkTopics& topics, QObject* parent)
    : QObject(parent), topics_(resolved(topics)), release_(std::make_shared<ReleaseShared>())
{
  qRegisterMetaType<ViewFrame>();
  release_->link = this;
}

RosLink::~RosLink()
{
  // A release still waiting on the bridge reports to nobody (it ends with ROS).
  std::lock_guard<std::mutex> l(release_->mutex);
  release_->link = nullptr;
}

void RosLink::start()
{
  const std::string& cmd = topics_.cmd_vel;
  cmd_pub_ = nh_.advertise<geometry_msgs::Twist>(cmd, 10);
  joints_pub_ = nh_.advertise<sensor_msgs::JointState>(topics_.joint, 10);
  gripper_pub_ = nh_.advertise<std_msgs::Int8>(topics_.gripper, 10);
  pad_cmd_pub_ = nh_.advertise<geometry_msgs::Twist>(topics_.pad_cmd_vel, 10);
  pad_joints_pub_ = nh_.advertise<sensor_msgs::JointState>(topics_.pad_joint, 10);
  pad_gripper_pub_ = nh_.advertise<std_msgs::Int8>(topics_.pad_gripper, 10);
  e_stop_pub_ = nh_.advertise<std_msgs::Bool>(siblingTopic(cmd, "e_stop"), 10);
  e_stop_state_sub_ =
      nh_.subscribe<std_msgs::Bool>(siblingTopic(cmd, "e_stop_state"), 1,
                                    [this](const std_msgs::Bool::ConstPtr& m) { emit eStopStateReady(m->data); });
  active_source_sub_ = nh_.subscribe<std_msgs::String>(siblingTopic(cmd, "active_source"), 1,
                                                       [this](const std_msgs::String::ConstPtr& m)
                                                       { emit activeSourceReady(QString::fromStdString(m->data)); });
  telemetry_sub_ = nh_.subscribe(topics_.telemetry, 5, &RosLink::onTelemetry, this);
  headlight_pub_ = nh_.advertise<std_msgs::Bool>(siblingTopic(cmd, "headlight"), 10);
  headlight_state_sub_ =
      nh_.subscribe<std_msgs::Bool>(siblingTopic(cmd, "headlight_state"), 1,
                                    [this](const std_msgs::Bool::ConstPtr& m) { emit headlightStateReady(m->data); });
  joint_states_sub_ =
      nh_.subscribe<sensor_msgs::JointState>(siblingTopic(topics_.telemetry, "joint_states"), 5,
                                             [this](const sensor_msgs::JointState::ConstPtr& m) { onJointStates(m); });
  diag_sub_ = nh_.subscribe("/diagnostics", 20, &RosLink::onDiagnostics, this);
  heartbeat_check_ = new QTimer(this);
  connect(heartbeat_check_, &QTimer::timeout, this, &RosLink::checkHeartbeat);
  heartbeat_check_->start(3000);
  checkHeartbeat();
}

void RosLink::checkHeartbeat()
{
  // Cached: the first read subscribes to the parameter at the master, which pushes
  // every change; later reads do not leave the process.
  double timeout = 0.0;
  if (!ros::param::getCached(heartbeatParameter(topics_), timeout) || !std::isfinite(timeout) || timeout < 0.0)
    timeout = 0.0;
  if (timeout == heartbeat_timeout_)
    return;
  heartbeat_timeout_ = timeout;
  if (timeout > 0.0)
    ROS_INFO("teleop_gui: %s is %.3f s: sending the e-stop heartbeat every %.3f s", heartbeatParameter(topics_).c_str(),
             timeout, timeout / 4.0);
  else
    ROS_INFO("teleop_gui: %s off: no e-stop heartbeat", heartbeatParameter(topics_).c_str());
  // A quarter: two chances within each half timeout, whatever the jitter.
  emit heartbeatPeriodReady(timeout / 4.0);
}

void RosLink::publishHeartbeat()
{
  if (heartbeat_timeout_ <= 0.0)
    return;  // (the bridge's false used to release: never sent unasked)
  std_msgs::Bool b;
  b.data = false;
  e_stop_pub_.publish(b);
}

void RosLink::requestRelease(quint64 generation)
{
  const std::string service = releaseService(topics_);
  bool busy = false;
  {
    std::lock_guard<std::mutex> l(release_->mutex);
    busy = release_->running;
    release_->running = true;
  }
  if (busy)
  {
    // The last call has not returned (a bridge that took it and never answers; the
    // window gave up on it after its timeout): at most one call waits on the bridge.
    emit releaseFinished(generation, false,
                         QString("the last call to %1 has not returned yet (the bridge is not answering)")
                             .arg(QString::fromStdString(service)));
    return;
  }
  ++release_calls_;
  std::shared_ptr<ReleaseShared> shared = release_;
  // Its own thread: a bridge that does not answer holds neither the widgets nor the
  // e-stop's publishing. Detached: it reports through `shared`, which outlives both.
  // No timeout here: the window's EStopStation gives up after its own (3 s), and
  // drops this answer if it comes later (its generation is no longer awaited).
  std::thread(
      [shared, service, generation]
      {
        std_srvs::Trigger t;
        bool ok = false;
        QString message;
        if (!ros::service::exists(service, false))
          message = QString("no service %1 (is the bridge running?)").arg(QString::fromStdString(service));
        else if (!ros::service::call(service, t))
          message = QString("the call to %1 failed").arg(QString::fromStdString(service));
        else
        {
          ok = t.response.success;
          message = QString::fromStdString(t.response.message);
        }
        std::lock_guard<std::mutex> l(shared->mutex);
        shared->running = false;
        if (shared->link)
          emit shared->link->releaseFinished(generation, ok, message);
      })
      .detach();
}

void RosLink::publishVelocity(double linear, double angular)
{
  geometry_msgs::Twist t;
  t.linear.x = linear;
  t.angular.z = angular;
  cmd_pub_.publish(t);
  ++velocity_published_;
}

void RosLink::publishPadVelocity(double linear, double angular)
{
  geometry_msgs::Twist t;
  t.linear.x = linear;
  t.angular.z = angular;
  pad_cmd_pub_.publish(t);
}

void RosLink::publishEStop()
{
  std_msgs::Bool b;
  b.data = true;
  e_stop_pub_.publish(b);
}

void RosLink::publishJoints(const QVector<double>& rad_s)
{
  publishJointsOn(joints_pub_, rad_s);
}

void RosLink::publishPadJoints(const QVector<double>& rad_s)
{
  publishJointsOn(pad_joints_pub_, rad_s);
}

void RosLink::publishJointsOn(const ros::Publisher& pub, const QVector<double>& rad_s)
{
  sensor_msgs::JointState j;
  j.header.stamp = ros::Time::now();
  for (int i = 0; i < rad_s.size() && i < static_cast<int>(teleop::kNumJoints); ++i)
  {
    j.name.push_back(teleop::jointName(static_cast<teleop::Joint>(i)));
    j.velocity.push_back(rad_s[i]);
  }
  pub.publish(j);
}

namespace
{
std_msgs::Int8 gripperMessage(int direction)
{
  std_msgs::Int8 g;
  g.data = static_cast<std::int8_t>(direction > 0 ? 1 : (direction < 0 ? -1 : 0));
  return g;
}

}  // namespace

void RosLink::publishGripper(int direction)
{
  gripper_pub_.publish(gripperMessage(direction));
}

void RosLink::publishPadGripper(int direction)
{
  pad_gripper_pub_.publish(gripperMessage(direction));
}

void RosLink::publishHeadlight(bool on)
{
  std_msgs::Bool b;
  b.data = on;
  headlight_pub_.publish(b);
}

void RosLink::onJointStates(const sensor_msgs::JointState::ConstPtr& m)
{
  QVector<double> rad(static_cast<int>(teleop::kNumJoints), std::nan(""));
  std::lock_guard<std::mutex> l(joints_mutex_);
  for (std::size_t i = 0; i < m->name.size() && i < m->position.size(); ++i)
  {
    joint_rad_[m->name[i]] = m->position[i];
    teleop::Joint j;
    if (teleop::jointFromName(m->name[i], &j))
      rad[static_cast<int>(j)] = m->position[i];
  }
  emit jointsReady(rad);
}

void RosLink::subscribeImage(int view, const QString& topic)
{
  if (view < 0 || view >= kCameraViews)
    return;
  View& v = views_[view];
  ros::Subscriber old;
  std::uint64_t generation = 0;
  {
    // Under the lock only the bookkeeping: shutdown() waits for a running callback,
    // and onImage takes this lock, so the old subscriber is shut down outside it (a
    // frame it still delivers carries the old generation and is dropped).
    std::lock_guard<std::mutex> l(mutex_);
    old = v.sub;
    v.sub = ros::Subscriber();
    generation = ++v.generation;
    v.topic = topic.trimmed();
    v.pending = false;
    v.frames = 0;
    v.bytes = 0;
  }
  old.shutdown();
  const QString t = topic.trimmed();
  if (t.isEmpty())
    return;
  ros::Subscriber sub = nh_.subscribe<sensor_msgs::Image>(t.toStdString(), 1,
                                                          [this, view, generation](const sensor_msgs::ImageConstPtr& m)
                                                          { onImage(view, generation, m); });
  std::lock_guard<std::mutex> l(mutex_);
  if (v.generation == generation)
    v.sub = sub;  // (subscribeImage runs on the link's thread only; the check is for clarity)
}

void RosLink::setRectifiers(const std::array<std::shared_ptr<Rectifier>, kCameraViews>& rectifiers)
{
  for (int i = 0; i < kCameraViews; ++i)
    views_[i].rectifier = rectifiers[i];
}

void RosLink::subscribeCameraInfo(int view, const QString& topic)
{
  if (view < 0 || view >= kCameraViews)
    return;
  View& v = views_[view];
  const QString t = topic.trimmed();
  ros::Subscriber old;
  std::uint64_t generation = 0;
  {
    // As subscribeImage: the old subscriber shut down outside the lock, a callback of
    // it still running dropped by its generation.
    std::lock_guard<std::mutex> l(mutex_);
    if (t == v.info_topic)
      return;
    old = v.info_sub;
    v.info_sub = ros::Subscriber();
    generation = ++v.info_generation;
    v.info_topic = t;
    if (v.rectifier)
      v.rectifier->clearCalibration();  // another camera, or none
  }
  old.shutdown();
  if (t.isEmpty())
    return;
  ros::Subscriber sub = nh_.subscribe<sensor_msgs::CameraInfo>(
      t.toStdString(), 1,
      [this, view, generation](const sensor_msgs::CameraInfoConstPtr& m) { onCameraInfo(view, generation, m); });
  std::lock_guard<std::mutex> l(mutex_);
  if (v.info_generation == generation)
    v.info_sub = sub;
}

void RosLink::onCameraInfo(int view, std::uint64_t generation, const sensor_msgs::CameraInfoConstPtr& msg)
{
  View& v = views_[view];
  const CameraCalibration c = calibrationFromCameraInfo(*msg);
  // Under the lock: a camera_info of the subscription just replaced never lands after
  // the new one's clear. (setCalibration only compares and copies; the maps are built
  // where the frames are converted.)
  std::lock_guard<std::mutex> l(mutex_);
  if (generation == v.info_generation && v.rectifier)
    v.rectifier->setCalibration(c);
}

void RosLink::onImage(int view, std::uint64_t generation, const sensor_msgs::ImageConstPtr& msg)
{
  View& v = views_[view];
  QString topic;
  {
    // A callback of the subscription just replaced (already running when it was
    // shut down) is dropped here.
    std::lock_guard<std::mutex> l(mutex_);
    if (generation != v.generation)
      return;
    topic = v.topic;
  }
  ++v.frames;
  v.bytes += static_cast<std::int64_t>(ros::serialization::serializationLength(*msg));
  const ImageFrame in{msg->data.data(), msg->data.size(),      msg->width, msg->height, msg->step,
                      msg->encoding,    msg->is_bigendian != 0};
  if (v.pending.exchange(true))
  {
    // The widgets are behind: this one is dropped, the next will do. Its header is
    // still checked, so that every refused frame is counted.
    v.converter.check(in);
    return;
  }
  ViewFrame f;
  f.image = imageFromFrame(in, &v.converter, &f.error);
  if (f.error.isEmpty() && v.rectifier)
    f.image = v.rectifier->apply(f.image, &f.rectification);  // off: the frame itself
  f.has_stamp = !msg->header.stamp.isZero();
  if (f.has_stamp)
    f.age_at_convert = (ros::Time::now() - msg->header.stamp).toSec();
  f.converted_ns = steadyNs();
  f.frames = v.frames.exchange(0);
  f.bytes = v.bytes.exchange(0);
  f.encoding = QString::fromStdString(msg->encoding);
  f.topic = topic;
  emit frameReady(view, f);
}

void RosLink::onTelemetry(const servosila_engineer::Telemetry::ConstPtr& msg)
{
  QVector<MotorRow> rows;
  for (const auto& m : msg->motors)
  {
    MotorRow r;
    r.device_id = m.device_id;
    const std::string name = protocol::deviceName(m.device_id);
    r.name = QString::fromStdString(name.empty() ? "?" : name);
    r.state = m.state;
    r.mode = m.mode;
    r.position = m.position;
    r.speed = m.speed;
    r.amps = m.amps;
    r.fault = m.fault_detected;
    r.faults = m.faults_counter;
    if (name == "right_track" || name == "left_track")
    {
      // At the bridge's default scale (the paper's 72021.73913 API units per m/s).
      r.si = QString::asprintf("%+.3f m/s", protocol::linearSpeedOf(m.speed, protocol::SpeedScaling{}));
    }
    else
    {
      std::lock_guard<std::mutex> l(joints_mutex_);
      const auto it = joint_rad_.find(name);
      if (it != joint_rad_.end())
        r.si = QString::asprintf("%.1f deg", it->second * 180.0 / M_PI);
    }
    rows.push_back(r);
  }
  emit telemetryReady(rows);
}

void RosLink::onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& msg)
{
  // The bridge's status is "<its node>: link", with a "link" value up or down.
  for (const auto& s : msg->status)
  {
    const std::string suffix = ": link";
    if (s.name.size() < suffix.size() || s.name.compare(s.name.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    for (const auto& kv : s.values)
      if (kv.key == "link")
        emit linkReady(kv.value == "up", QString::fromStdString(s.message));
  }
}

void connectWindow(MainWindow* window, RosLink* link)
{
  window->setReleaseName(QString::fromStdString(releaseService(link->topics())));
  QObject::connect(window, &MainWindow::velocityCommanded, link, &RosLink::publishVelocity);
  QObject::connect(window, &MainWindow::imageTopicChanged, link, &RosLink::subscribeImage);
  std::array<std::shared_ptr<Rectifier>, kCameraViews> rectifiers;
  for (int i = 0; i < kCameraViews; ++i)
    rectifiers[i] = window->rectifier(i);
  link->setRectifiers(rectifiers);  // (before any queued call reaches the link's thread)
  QObject::connect(window, &MainWindow::cameraInfoTopicChanged, link, &RosLink::subscribeCameraInfo);
  QObject::connect(window, &MainWindow::padVelocityCommanded, link, &RosLink::publishPadVelocity);
  QObject::connect(window, &MainWindow::padJointVelocitiesCommanded, link, &RosLink::publishPadJoints);
  QObject::connect(window, &MainWindow::padGripperCommanded, link, &RosLink::publishPadGripper);
  QObject::connect(window, &MainWindow::eStopRequested, link, &RosLink::publishEStop);
  QObject::connect(window, &MainWindow::releaseRequested, link, &RosLink::requestRelease);
  QObject::connect(window, &MainWindow::heartbeat, link, &RosLink::publishHeartbeat);
  QObject::connect(link, &RosLink::eStopStateReady, window, &MainWindow::showBridgeEStop);
  QObject::connect(link, &RosLink::releaseFinished, window, &MainWindow::showReleaseResult);
  QObject::connect(link, &RosLink::heartbeatPeriodReady, window, &MainWindow::setHeartbeatPeriod);
  QObject::connect(link, &RosLink::activeSourceReady, window, &MainWindow::showActiveSource);
  QObject::connect(window, &MainWindow::jointVelocitiesCommanded, link, &RosLink::publishJoints);
  QObject::connect(window, &MainWindow::gripperCommanded, link, &RosLink::publishGripper);
  QObject::connect(window, &MainWindow::headlightRequested, link, &RosLink::publishHeadlight);
  QObject::connect(link, &RosLink::headlightStateReady, window, &MainWindow::showHeadlight);
  QObject::connect(link, &RosLink::jointsReady, window, &MainWindow::showJoints);
  QObject::connect(link, &RosLink::frameReady, window,
                   [window, link](int view, const ViewFrame& f)
                   {
                     window->showTopicFrame(view, f);
                     link->frameShown(view);
                   });
  QObject::connect(link, &RosLink::telemetryReady, window, &MainWindow::showTelemetry);
  QObject::connect(link, &RosLink::linkReady, window, &MainWindow::showLink);
  QMetaObject::invokeMethod(link, "start", Qt::QueuedConnection);
  for (int i = 0; i < kCameraViews; ++i)
  {
    QMetaObject::invokeMethod(link, "subscribeImage", Qt::QueuedConnection, Q_ARG(int, i),
                              Q_ARG(QString, window->imageTopic(i)));
    QMetaObject::invokeMethod(link, "subscribeCameraInfo", Qt::QueuedConnection, Q_ARG(int, i),
                              Q_ARG(QString, window->cameraInfoTopic(i)));
  }
}

}  // namespace gui
}  // namespace servosila_engineer
