// The GUI's ROS side. It lives in its own QThread, with an AsyncSpinner for the
// callbacks, so that the widget thread never waits on the network. Its names are
// LinkTopics' (link_topics.h):
//  - publishVelocity (a queued slot) publishes cmd_vel (gui_vel: the bridge's "gui"
//    source); publishPadVelocity, publishPadJoints and publishPadGripper the GUI's
//    game pad on the pad topics (joy_vel ...: its `gamepad` source, gamepad_teleop's
//    too: run one of the two);
//  - subscribeImage (a queued slot) subscribes any sensor_msgs/Image topic for one of
//    the window's camera views; frames are converted off the widget thread, and for
//    each view a frame is dropped while the previous one is still waiting to be shown
//    (its bytes still count for the view's bitrate);
//  - subscribeCameraInfo (a queued slot) subscribes a view's camera_info while the view
//    is rectified, and hands each one (calibrationFromCameraInfo) to the view's
//    Rectifier (the window's, setRectifiers); a topic's frames are rectified here, in
//    onImage, as they are converted (an RTSP view's in GStreamer's thread);
//  - publishEStop (a queued slot) publishes true on the bridge's e_stop (next to
//    cmd_vel: /robot/gui_vel -> /robot/e_stop), and its latched e_stop_state and
//    active_source come back;
//  - requestRelease (a queued slot) calls the bridge's ~release (std_srvs/Trigger) in
//    a thread of its own, so that neither the widgets nor this thread (which carries
//    the e-stop) wait on it; releaseFinished gives the answer, with the window's
//    generation of the request. At most one call waits on the bridge: a request while
//    the last call has not returned is refused at once. The window's EStopStation
//    gives up on an answer after 3 s (and drops it if it comes later);
//  - the heartbeat: the bridge's ~e_stop_heartbeat_timeout, read at start and every
//    3 s (a cached parameter: the master pushes its changes; no call blocks here),
//    becomes heartbeatPeriodReady (a quarter of it, 0 = off); the window's clock then
//    drives publishHeartbeat, a false on e_stop, only while the timeout is set;
//  - publishJoints, publishGripper and publishHeadlight (queued slots) publish the
//    joint and gripper topics (gui_joint_velocity_cmd, gui_gripper_cmd) and the
//    bridge's headlight beside cmd_vel, and its latched headlight_state comes back;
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
#include <QTimer>
#include <QVector>

#include <array>
#include <atomic>
#include <memory>
#include <mutex>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>

#include <map>

#include "servosila_engineer/Telemetry.h"
#include "servosila_engineer/gui/frame_image.h"
#include "servosila_engineer/gui/link_topics.h"
#include "servosila_engineer/gui/main_window.h"
#include "servosila_engineer/gui/rectifier.h"

namespace servosila_engineer
{
namespace gui
{
/// A camera_info's calibration, ROS-free (binning and ROI are not used).
CameraCalibration calibrationFromCameraInfo(const sensor_msgs::CameraInfo& info);

class RosLink : public QObject
{
  Q_OBJECT
public:
  /// topics: resolved here (link_topics.h).
  explicit RosLink(const LinkTopics& topics, QObject* parent = nullptr);
  ~RosLink() override;
  const LinkTopics& topics() const { return topics_; }
  /// Twists published on cmd_vel so far (any thread).
  std::uint64_t velocityPublished() const { return velocity_published_; }
  /// ~release calls made so far (any thread).
  std::uint64_t releaseCalls() const { return release_calls_; }
  /// The views' rectifications (the window's): before start() and any subscription.
  void setRectifiers(const std::array<std::shared_ptr<Rectifier>, kCameraViews>& rectifiers);

public slots:
  void start();  // advertise and subscribe (in the link's thread)
  void publishVelocity(double linear, double angular);
  void publishPadVelocity(double linear, double angular);
  void publishPadJoints(const QVector<double>& rad_s);
  void publishPadGripper(int direction);
  /// true on the bridge's e_stop: engages it.
  void publishEStop();
  /// false on e_stop if the bridge wants a heartbeat (else nothing).
  void publishHeartbeat();
  /// Calls the bridge's ~release without waiting; the answer: releaseFinished, with
  /// this generation.
  void requestRelease(quint64 generation);
  /// rad/s by teleop::Joint (joint_velocity_cmd names them).
  void publishJoints(const QVector<double>& rad_s);
  void publishGripper(int direction);
  void publishHeadlight(bool on);
  /// The topic of a camera view ("" unsubscribes).
  void subscribeImage(int view, const QString& topic);
  /// The camera_info of a view's camera ("" unsubscribes); a new topic forgets the
  /// calibration the view had ("no camera_info yet" until one comes).
  void subscribeCameraInfo(int view, const QString& topic);
  /// The widgets showed the view's last frame: the next may come.
  void frameShown(int view) { views_[view].pending = false; }

signals:
  void frameReady(int view, const servosila_engineer::gui::ViewFrame& frame);
  void telemetryReady(const QVector<servosila_engineer::gui::MotorRow>& rows);
  void linkReady(bool up, const QString& message);
  void eStopStateReady(bool engaged);
  void activeSourceReady(const QString& source);
  /// The ~release's answer to requestRelease(generation): success, and the service's
  /// message (or why it failed).
  void releaseFinished(quint64 generation, bool ok, const QString& message);
  /// The heartbeat's period (s; 0 = none): a quarter of the bridge's timeout.
  void heartbeatPeriodReady(double seconds);
  void headlightStateReady(bool on);
  /// The five joints' positions (rad by teleop::Joint; NaN if not in joint_states).
  void jointsReady(const QVector<double>& rad);

private:
  /// generation: the subscription's (a callback of an older one is dropped).
  void onImage(int view, std::uint64_t generation, const sensor_msgs::ImageConstPtr& msg);
  void onCameraInfo(int view, std::uint64_t generation, const sensor_msgs::CameraInfoConstPtr& msg);
  void onTelemetry(const servosila_engineer::Telemetry::ConstPtr& msg);
  void onJointStates(const sensor_msgs::JointState::ConstPtr& msg);
  void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& msg);
  void checkHeartbeat();
  void publishJointsOn(const ros::Publisher& pub, const QVector<double>& rad_s);

  LinkTopics topics_;
  struct View
  {
    ros::Subscriber sub;
    std::atomic<bool> pending{false};
    std::atomic<int> frames{0};
    std::atomic<std::int64_t> bytes{0};    // since the last frame sent
    std::uint64_t generation = 0;          // of the subscription, under mutex_
    QString topic;                         // under mutex_
    ros::Subscriber info_sub;              // camera_info, while rectified
    std::uint64_t info_generation = 0;     // under mutex_
    QString info_topic;                    // under mutex_
    std::shared_ptr<Rectifier> rectifier;  // set before start (setRectifiers)
    FrameConverter converter;              // checks and counts every frame (ROS thread)
  };
  std::mutex mutex_;  // the image and camera_info subscribers, their generations and topics
  ros::NodeHandle nh_;
  ros::Publisher cmd_pub_, e_stop_pub_, joints_pub_, gripper_pub_, headlight_pub_;
  ros::Publisher pad_cmd_pub_, pad_joints_pub_, pad_gripper_pub_;
  ros::Subscriber telemetry_sub_, diag_sub_, e_stop_state_sub_, joint_states_sub_, headlight_state_sub_;
  ros::Subscriber active_source_sub_;
  QTimer* heartbeat_check_ = nullptr;  // in the link's thread
  double heartbeat_timeout_ = 0.0;     // the bridge's, s (0: no heartbeat)
  /// What a release's thread reports to: the link, or nobody once it is gone.
  struct ReleaseShared
  {
    std::mutex mutex;
    RosLink* link = nullptr;
    bool running = false;
  };
  std::shared_ptr<ReleaseShared> release_;
  std::atomic<std::uint64_t> release_calls_{0};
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
