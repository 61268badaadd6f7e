// The GUI's ROS side. It lives in its own QThread, with an AsyncSpinner for the
// callbacks, so that the widget thread never waits on the network:
//  - publishVelocity (a queued slot) publishes cmd_vel;
//  - subscribeImage (a queued slot) subscribes any sensor_msgs/Image topic for one of
//    the window's camera views; frames are converted off the widget thread, and for
//    each view a frame is dropped while the previous one is still waiting to be shown
//    (its bytes still count for the view's bitrate);
//  - publishEStop (a queued slot) publishes the bridge's e_stop (next to cmd_vel:
//    /robot/cmd_vel -> /robot/e_stop), and its latched e_stop_state comes back;
//  - publishJoints, publishGripper and publishHeadlight (queued slots) publish the
//    bridge's joint_velocity_cmd, gripper_cmd and headlight beside cmd_vel, and its
//    latched headlight_state comes back;
//  - telemetry and /diagnostics (the bridge's "link" status) become signals; the motor
//    rows carry each joint's angle from the bridge's joint_states (beside telemetry:
//    /robot/telemetry -> /robot/joint_states) and each track's speed in m/s; the
//    joints' angles also go to the arm panel's bars (jointsReady);
// Every signal crosses to the widgets queued.
#pragma once

#include <ros/ros.h>

#include <QImage>
#include <QObject>
#include <QString>
#include <QVector>

#include <array>
#include <atomic>
#include <mutex>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>

#include <map>

#include "servosila_engineer/Telemetry.h"
#include "servosila_engineer/gui/main_window.h"

namespace servosila_engineer
{
namespace gui
{
class RosLink : public QObject
{
  Q_OBJECT
public:
  RosLink(const QString& cmd_vel_topic, const QString& telemetry_topic, QObject* parent = nullptr);
  /// Twists published on cmd_vel so far (any thread).
  std::uint64_t velocityPublished() const { return velocity_published_; }

public slots:
  void start();  // advertise and subscribe (in the link's thread)
  void publishVelocity(double linear, double angular);
  /// true engages, false releases the bridge's e-stop (its e_stop topic).
  void publishEStop(bool engage);
  /// rad/s by teleop::Joint (joint_velocity_cmd names them).
  void publishJoints(const QVector<double>& rad_s);
  void publishGripper(int direction);
  void publishHeadlight(bool on);
  /// The topic of a camera view ("" unsubscribes).
  void subscribeImage(int view, const QString& topic);
  /// The widgets showed the view's last frame: the next may come.
  void frameShown(int view) { views_[view].pending = false; }

signals:
  void frameReady(int view, const servosila_engineer::gui::ViewFrame& frame);
  void telemetryReady(const QVector<servosila_engineer::gui::MotorRow>& rows);
  void linkReady(bool up, const QString& message);
  void eStopStateReady(bool engaged);
  void headlightStateReady(bool on);
  /// The five joints' positions (rad by teleop::Joint; NaN if not in joint_states).
  void jointsReady(const QVector<double>& rad);

private:
  /// generation: the subscription's (a callback of an older one is dropped).
  void onImage(int view, std::uint64_t generation, const sensor_msgs::ImageConstPtr& msg);
  void onTelemetry(const servosila_engineer::Telemetry::ConstPtr& msg);
  void onJointStates(const sensor_msgs::JointState::ConstPtr& msg);
  void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& msg);

  QString cmd_vel_topic_, telemetry_topic_;
  struct View
  {
    ros::Subscriber sub;
    std::atomic<bool> pending{false};
    std::atomic<int> frames{0};
    std::atomic<std::int64_t> bytes{0};  // since the last frame sent
    std::uint64_t generation = 0;        // of the subscription, under mutex_
    QString topic;                       // under mutex_
  };
  std::mutex mutex_;  // the image subscribers, their generations and topics
  ros::NodeHandle nh_;
  ros::Publisher cmd_pub_, e_stop_pub_, joints_pub_, gripper_pub_, headlight_pub_;
  ros::Subscriber telemetry_sub_, diag_sub_, e_stop_state_sub_, joint_states_sub_, headlight_state_sub_;
  std::mutex joints_mutex_;
  std::map<std::string, double> joint_rad_;  // the bridge's joint_states, by name
  std::array<View, kCameraViews> views_;
  std::atomic<std::uint64_t> velocity_published_{0};
};

/// Connects a window and a link (already in its thread) both ways, queued: commands
/// and the views' topics to the link, frames, telemetry and link states to the window.
void connectWindow(MainWindow* window, RosLink* link);

}  // namespace gui
}  // namespace servosila_engineer
