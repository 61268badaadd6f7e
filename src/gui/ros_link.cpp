#include "servosila_engineer/gui/ros_link.h"

#include <cmath>

#include <geometry_msgs/Twist.h>
#include <ros/serialization.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int8.h>

#include "servosila_engineer/protocol/packets.h"
#include "servosila_engineer/protocol/si_conversion.h"
#include "servosila_engineer/teleop/arm_controller.h"

namespace servosila_engineer
{
namespace gui
{
RosLink::RosLink(const QString& cmd_vel_topic, const QString& telemetry_topic, QObject* parent)
    : QObject(parent), cmd_vel_topic_(cmd_vel_topic), telemetry_topic_(telemetry_topic)
{
  qRegisterMetaType<ViewFrame>();
}

namespace
{
// "e_stop" beside the cmd_vel topic: /robot/cmd_vel -> /robot/e_stop.
std::string sibling(const QString& topic, const char* name)
{
  const std::string t = topic.trimmed().toStdString();
  const std::size_t slash = t.rfind('/');
  return slash == std::string::npos ? std::string(name) : t.substr(0, slash + 1) + name;
}

}  // namespace

void RosLink::start()
{
  cmd_pub_ = nh_.advertise<geometry_msgs::Twist>(cmd_vel_topic_.toStdString(), 10);
  e_stop_pub_ = nh_.advertise<std_msgs::Bool>(sibling(cmd_vel_topic_, "e_stop"), 10);
  e_stop_state_sub_ =
      nh_.subscribe<std_msgs::Bool>(sibling(cmd_vel_topic_, "e_stop_state"), 1,
                                    [this](const std_msgs::Bool::ConstPtr& m) { emit eStopStateReady(m->data); });
  telemetry_sub_ = nh_.subscribe(telemetry_topic_.toStdString(), 5, &RosLink::onTelemetry, this);
  joints_pub_ = nh_.advertise<sensor_msgs::JointState>(sibling(cmd_vel_topic_, "joint_velocity_cmd"), 10);
  gripper_pub_ = nh_.advertise<std_msgs::Int8>(sibling(cmd_vel_topic_, "gripper_cmd"), 10);
  headlight_pub_ = nh_.advertise<std_msgs::Bool>(sibling(cmd_vel_topic_, "headlight"), 10);
  headlight_state_sub_ =
      nh_.subscribe<std_msgs::Bool>(sibling(cmd_vel_topic_, "headlight_state"), 1,
                                    [this](const std_msgs::Bool::ConstPtr& m) { emit headlightStateReady(m->data); });
  joint_states_sub_ =
      nh_.subscribe<sensor_msgs::JointState>(sibling(telemetry_topic_, "joint_states"), 5,
                                             [this](const sensor_msgs::JointState::ConstPtr& m) { onJointStates(m); });
  diag_sub_ = nh_.subscribe("/diagnostics", 20, &RosLink::onDiagnostics, this);
}

void RosLink::publishVelocity(double linear, double angular)
{
  geometry_msgs::Twist t;
  t.linear.x = linear;
  t.angular.z = angular;
  cmd_pub_.publish(t);
  ++velocity_published_;
}

void RosLink::publishEStop(bool engage)
{
  std_msgs::Bool b;
  b.data = engage;
  e_stop_pub_.publish(b);
}

void RosLink::publishJoints(const QVector<double>& rad_s)
{
  sensor_msgs::JointState j;
  j.header.stamp = ros::Time::now();
  for (int i = 0; i < rad_s.size() && i < static_cast<int>(teleop::kNumJoints); ++i)
  {
    j.name.push_back(teleop::jointName(static_cast<teleop::Joint>(i)));
    j.velocity.push_back(rad_s[i]);
  }
  joints_pub_.publish(j);
}

void RosLink::publishGripper(int direction)
{
  std_msgs::Int8 g;
  g.data = static_cast<std::int8_t>(direction > 0 ? 1 : (direction < 0 ? -1 : 0));
  gripper_pub_.publish(g);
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
  if (v.pending.exchange(true))
    return;  // the widgets are behind: this one is dropped, the next will do
  ViewFrame f;
  f.image = imageFromFrame(msg->data.data(), msg->data.size(), static_cast<int>(msg->width),
                           static_cast<int>(msg->height), msg->step, msg->encoding, msg->is_bigendian != 0, &f.error);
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
  QObject::connect(window, &MainWindow::velocityCommanded, link, &RosLink::publishVelocity);
  QObject::connect(window, &MainWindow::imageTopicChanged, link, &RosLink::subscribeImage);
  QObject::connect(window, &MainWindow::eStopRequested, link, &RosLink::publishEStop);
  QObject::connect(link, &RosLink::eStopStateReady, window, &MainWindow::showBridgeEStop);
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
    QMetaObject::invokeMethod(link, "subscribeImage", Qt::QueuedConnection, Q_ARG(int, i),
                              Q_ARG(QString, window->imageTopic(i)));
}

}  // namespace gui
}  // namespace servosila_engineer
