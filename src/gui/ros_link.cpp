#include "ros_link.h"

#include <geometry_msgs/Twist.h>

#include "servosila_engineer/protocol/packets.h"

namespace servosila_engineer
{
namespace gui
{
RosLink::RosLink(const QString& cmd_vel_topic, const QString& telemetry_topic, QObject* parent)
    : QObject(parent), cmd_vel_topic_(cmd_vel_topic), telemetry_topic_(telemetry_topic)
{
}

void RosLink::start()
{
  cmd_pub_ = nh_.advertise<geometry_msgs::Twist>(cmd_vel_topic_.toStdString(), 10);
  telemetry_sub_ = nh_.subscribe(telemetry_topic_.toStdString(), 5, &RosLink::onTelemetry, this);
  diag_sub_ = nh_.subscribe("/diagnostics", 20, &RosLink::onDiagnostics, this);
}

void RosLink::publishVelocity(double linear, double angular)
{
  geometry_msgs::Twist t;
  t.linear.x = linear;
  t.angular.z = angular;
  cmd_pub_.publish(t);
}

void RosLink::subscribeImage(const QString& topic)
{
  std::lock_guard<std::mutex> l(mutex_);
  image_sub_.shutdown();
  frame_pending_ = false;
  if (!topic.trimmed().isEmpty())
    image_sub_ = nh_.subscribe(topic.trimmed().toStdString(), 1, &RosLink::onImage, this);
}

void RosLink::onImage(const sensor_msgs::ImageConstPtr& msg)
{
  if (frame_pending_.exchange(true))
    return;  // the widgets are behind: this one is dropped, the next will do
  QString error;
  const QImage img = imageFromFrame(msg->data.data(), msg->data.size(), static_cast<int>(msg->width),
                                    static_cast<int>(msg->height), msg->step, msg->encoding, &error);
  emit frameReady(img, msg->header.stamp.toSec(), ros::Time::now().toSec(), QString::fromStdString(msg->encoding),
                  error);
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
  QObject::connect(link, &RosLink::frameReady, window,
                   [window, link](const QImage& img, double stamp, double now, const QString& enc, const QString& err)
                   {
                     window->showFrame(img, stamp, now, enc, err);
                     link->frameShown();
                   });
  QObject::connect(link, &RosLink::telemetryReady, window, &MainWindow::showTelemetry);
  QObject::connect(link, &RosLink::linkReady, window, &MainWindow::showLink);
  QMetaObject::invokeMethod(link, "start", Qt::QueuedConnection);
  QMetaObject::invokeMethod(link, "subscribeImage", Qt::QueuedConnection, Q_ARG(QString, window->imageTopic()));
}

}  // namespace gui
}  // namespace servosila_engineer
