// The operator's window: driving (joystick, keys, speed limits, e-stop), the four
// cameras in a 2x2 grid (a click or the keys 1-4 enlarge a view, and again restore
// the grid), the motor table and the bridge's link state. ROS-free: commands and
// topic choices leave through signals, and ROS data arrive through slots (RosLink
// connects both, queued, from its own thread); a view fed over RTSP has its
// receiver in GStreamer's threads (RtspFeed). Nothing here waits on the network.
// Each view's "rectified" toggle (in QSettings, like its source) enables the view's
// Rectifier, used where its frames are converted (RosLink's thread, GStreamer's), and
// asks for its camera's camera_info (cameraInfoTopicChanged; RosLink subscribes and
// gives the Rectifier the calibration).
// No motion from stale input:
//  - The window deactivated (another window or a dialog took the keyboard), minimised
//    or hidden, or the application inactive: every held key and button is let go,
//    the joystick re-centres, and one zero Twist, one zero of the five joints and one
//    gripper 0 go out, even if nothing was moving (once per loss; again only if a
//    control was taken since). Releases still waiting to count are forgotten.
//  - The keyboard moving into a text editor lets go of the held keys, and a held
//    key's release counts wherever it is delivered (an editor, a popup).
// The E-STOP (EStopStation): the button (on its press) and Escape only ever engage, in
// every state, also while a release is on its way; re-sent until the bridge's
// e_stop_state confirms ("E-STOP NOT CONFIRMED" in red after 0.5 s without). The
// re-arm is a separate control beside it, "Re-arm (release e-stop)", enabled only
// while latched and no release is on its way (refused within 1 s of this station's
// own engage): it asks for the bridge's ~release (releaseRequested, answered by
// showReleaseResult with the same generation). A refusal, or no answer within 3 s,
// stays latched, with the reason under the button; a late answer is dropped. The
// bridge engaged by any source latches the controls too; a release lets them go
// (only a new press moves).
// The heartbeat: at the period RosLink asks for (setHeartbeatPeriod), the window's own
// clock emits heartbeat(), so that a frozen window goes silent and the bridge stops.
#pragma once

#include <QElapsedTimer>
#include <QImage>
#include <QMainWindow>
#include <QMetaType>
#include <QString>
#include <QTimer>
#include <QVector>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "servosila_engineer/gui/arm_input.h"
#include "servosila_engineer/gui/camera_view.h"
#include "servosila_engineer/gui/drive_input.h"
#include "servosila_engineer/gui/estop_station.h"
#include "servosila_engineer/gui/frame_image.h"
#include "servosila_engineer/gui/motor_row.h"
#include "servosila_engineer/gui/rectifier.h"
#include "servosila_engineer/stream/auth_file.h"
#include "servosila_engineer/teleop/gamepad.h"

class QComboBox;
class QGroupBox;
class QSettings;
class QVBoxLayout;
class QLabel;
class QProgressBar;
class QPushButton;
class QSlider;
class QTableWidget;

namespace servosila_engineer
{
namespace gui
{
class GamepadFeed;
class JoystickWidget;
class RtspFeed;

/// A camera frame converted for display ("" error), or why it could not be.
QImage imageFromFrame(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                      const std::string& encoding, bool big_endian, QString* error);
/// The same through a view's converter: the header checked first (image::checkImage)
/// and a refused frame counted in it; *error then says how many it has refused.
QImage imageFromFrame(const ImageFrame& frame, FrameConverter* converter, QString* error);

/// The camera views' default topics and RTSP mounts, in grid order.
constexpr int kCameraViews = 4;
QString defaultCameraTopic(int view);
QString defaultRtspUrl(int view, const QString& host);
/// The host of ROS_MASTER_URI ("localhost" without one).
QString rosMasterHost();
/// The camera_info beside a source's images: a topic's sibling (/front_zoom/image_raw
/// -> /front_zoom/camera_info); for an RTSP URL its mount's camera (the streamer's mount
/// is its camera's namespace: rtsp://host:8554/stereo/left -> /stereo/left/camera_info;
/// the underscore names front_zoom, stereo_left, stereo_right, rear too). "" if none.
QString cameraInfoTopic(const CameraSource& source);

class MainWindow : public QMainWindow
{
  Q_OBJECT
public:
  /// rtsp_host: the default RTSP URLs' host ("" = the ROS master's, from ROS_MASTER_URI).
  /// rtsp_credentials: for the RTSP views from their first connection (teleop_gui reads
  /// them from ~auth_file before the window exists, so no view first tries without).
  explicit MainWindow(QWidget* parent = nullptr, const QString& rtsp_host = QString(),
                      const stream::Credentials& rtsp_credentials = stream::Credentials());
  ~MainWindow() override;

  DriveInput& drive() { return *drive_; }
  ArmInput& arm() { return *arm_; }
  /// Reads a game pad (evdev; device "" = the first found, hot-pluggable) with the
  /// mapping and dead-man of teleop/gamepad.h; its drive limits follow the sliders.
  void startGamepad(const QString& device, const teleop::PadTeleopConfig& config);
  GamepadFeed* gamepad() const { return pad_; }
  /// The joints' ranges (rad, lo < hi, by teleop::Joint) for the bars.
  void setJointRanges(const std::array<std::pair<double, double>, teleop::kNumJoints>& ranges);
  /// A joint's -/+ button (direction -1 or +1).
  QPushButton* jointButton(teleop::Joint j, int direction) const;
  QProgressBar* jointBar(teleop::Joint j) const { return joint_bars_[static_cast<std::size_t>(j)]; }
  QLabel* jointAngle(teleop::Joint j) const { return joint_angles_[static_cast<std::size_t>(j)]; }
  QPushButton* gripperButton(int direction) const { return direction > 0 ? grip_open_ : grip_close_; }
  QPushButton* headlightButton() const { return headlight_; }
  QLabel* padLabel() const { return pad_label_; }
  /// The topic a view shows; "" if it is fed over RTSP.
  QString imageTopic(int view) const;
  CameraSource cameraSource(int view) const { return sources_[view]; }
  /// Feeds a view from this source (and keeps it in QSettings). A URL's userinfo
  /// (user:password@) is removed first, so it is never stored, logged or shown: the
  /// credentials come from setRtspAuthFile; the view says so.
  void setCameraSource(int view, const CameraSource& source);
  /// RTSP credentials for every RTSP view, from an auth file read by
  /// stream::clientCredentials (chmod 600, a user:password line); the RTSP views
  /// reconnect with them. "" if taken, else why not (the file named; never the password);
  /// the credentials in use are then kept.
  QString setRtspAuthFile(const QString& path);
  CameraView* cameraView(int view) const { return views_[view]; }
  /// The view's "rectified" toggle (and keeps it in QSettings).
  void setRectified(int view, bool on);
  bool rectified(int view) const { return rectifiers_[view]->enabled(); }
  /// The view's rectification: RosLink's (a topic) or the RTSP feed's converting thread
  /// applies it; RosLink gives it the camera's calibration.
  std::shared_ptr<Rectifier> rectifier(int view) const { return rectifiers_[view]; }
  /// The camera_info topic the view needs: "" while it is not rectified (or none known).
  QString cameraInfoTopic(int view) const;
  /// The view shown alone, or -1 for the grid.
  int enlargedView() const { return enlarged_; }
  /// Shows this view alone, or the grid again if it is the one enlarged.
  void toggleEnlarged(int view);
  JoystickWidget* joystick() const { return joystick_; }
  /// The joystick's deadzone per axis (DriveInput::setJoystickDeadzone).
  void setJoystickDeadzone(double fraction) { drive_->setJoystickDeadzone(fraction); }
  /// Engages, in every state; it never releases.
  QPushButton* estopButton() const { return estop_; }
  /// "Re-arm (release e-stop)": the bridge's ~release, only while latched.
  QPushButton* rearmButton() const { return rearm_; }
  /// The release's name in messages (RosLink's ~release service).
  void setReleaseName(const QString& name) { estop_station_->setReleaseName(name.toStdString()); }
  /// Under the E-STOP: why it is not confirmed, or why a release failed.
  QLabel* estopStatus() const { return estop_status_; }
  const EStopStation& estop() const { return *estop_station_; }
  /// The bridge's active_source, as shown.
  QLabel* sourceLabel() const { return source_; }
  QSlider* linearSlider() const { return linear_; }
  QTableWidget* motorTable() const { return motors_; }
  QLabel* linkLabel() const { return link_; }

signals:
  /// The window's cmd_vel to publish (m/s, rad/s): keys and joystick.
  void velocityCommanded(double linear, double angular);
  /// The GUI's game pad's commands: the bridge's `gamepad` source (gamepad_teleop's).
  void padVelocityCommanded(double linear, double angular);
  void padJointVelocitiesCommanded(const QVector<double>& rad_s);
  void padGripperCommanded(int direction);
  /// The topic to subscribe for a view; "" to unsubscribe (the view went to RTSP).
  void imageTopicChanged(int view, const QString& topic);
  /// The camera_info to subscribe for a view's rectification; "" to unsubscribe.
  void cameraInfoTopicChanged(int view, const QString& topic);
  /// true on the bridge's e_stop: the button stops every source, not only this GUI.
  /// Re-sent every 0.1 s until the bridge confirms.
  void eStopRequested();
  /// Call the bridge's ~release, without waiting (the answer: showReleaseResult, with
  /// this generation).
  void releaseRequested(quint64 generation);
  /// The e-stop heartbeat is due (false on e_stop), by this window's clock.
  void heartbeat();
  /// joint_velocity_cmd: rad/s by teleop::Joint (all five).
  void jointVelocitiesCommanded(const QVector<double>& rad_s);
  /// gripper_cmd: 1 open, -1 close, 0 stop.
  void gripperCommanded(int direction);
  /// headlight: on (true) or off.
  void headlightRequested(bool on);

public slots:
  /// A frame of a view's topic (converted by RosLink).
  void showTopicFrame(int view, const servosila_engineer::gui::ViewFrame& frame);
  void showTelemetry(const QVector<servosila_engineer::gui::MotorRow>& rows);
  /// The bridge's link from /diagnostics.
  void showLink(bool up, const QString& message);
  /// The bridge's e_stop_state: engaged by any source.
  void showBridgeEStop(bool engaged);
  /// The bridge's ~release answered (message: the service's, or why it failed); an
  /// answer to a release no longer awaited (timed out, or an older one) is dropped.
  void showReleaseResult(quint64 generation, bool ok, const QString& message);
  /// The bridge's active_source ("none" when no source owns the robot).
  void showActiveSource(const QString& source);
  /// heartbeat() every `seconds` (0: none).
  void setHeartbeatPeriod(double seconds) { heartbeat_period_ = seconds > 0.0 ? seconds : 0.0; }
  /// The bridge's joint_states positions (rad by teleop::Joint; NaN unknown).
  void showJoints(const QVector<double>& rad);
  /// The bridge's headlight_state (tracked from its pulses).
  void showHeadlight(bool on);

protected:
  bool event(QEvent* event) override;
  void changeEvent(QEvent* event) override;
  void hideEvent(QHideEvent* event) override;
  bool eventFilter(QObject* watched, QEvent* event) override;
  void closeEvent(QCloseEvent* event) override;
  void showEvent(QShowEvent* event) override;

private:
  double now() const;
  void publish(const Velocity& v);
  void updateEstop();
  void engageEStop();
  void onRearmClicked();
  /// The controls' latch follows the station's.
  void syncLatch();
  void tick();
  /// Focus lost: everything let go, one zero of everything.
  void keyboardLost();
  /// The keyboard went to a text editor: the held keys let go.
  void releaseHeldKeys();
  void forgetPendingReleases();
  void releaseButtons();
  bool handleKey(QKeyEvent* e, bool down);
  void holdKeyReleased(int key);
  void applySource(int view, const CameraSource& source, bool save);
  void fillSourceEditor(int view);
  void commitSourceEditor(int view);
  void takeKeyboard();
  void setLinkLabel(bool up, const QString& message);
  QGroupBox* buildDrivePanel(QWidget* parent);
  QWidget* buildArmPanel(QWidget* parent);
  QVBoxLayout* buildCamerasAndRobot(QWidget* parent);
  void setUpCameraViews(const QSettings& settings);
  void setUpRectification(int view, const QSettings& settings);
  /// cameraInfoTopicChanged if the view's camera_info topic changed.
  void updateCameraInfoTopic(int view);
  void connectControls();
  /// A key that moves something while it is held (drive and arm keys).
  static bool isHoldKey(int key);
  void applyHoldKey(int key, bool down);
  void publishJoints(const JointVelocities& v);

  std::unique_ptr<DriveInput> drive_;
  std::unique_ptr<ArmInput> arm_;
  GamepadFeed* pad_ = nullptr;
  QLabel* pad_label_ = nullptr;
  QSlider* arm_speed_ = nullptr;
  QLabel* arm_speed_value_ = nullptr;
  std::array<QProgressBar*, teleop::kNumJoints> joint_bars_{};
  std::array<QLabel*, teleop::kNumJoints> joint_angles_{};
  std::array<std::array<QPushButton*, 2>, teleop::kNumJoints> joint_buttons_{};  // [-, +]
  std::array<std::pair<double, double>, teleop::kNumJoints> joint_ranges_{};
  QPushButton *grip_open_ = nullptr, *grip_close_ = nullptr, *headlight_ = nullptr;
  bool headlight_on_ = false;
  struct PendingRelease
  {
    bool held = false;  // its press was applied, its release not yet
    bool pending = false;
    std::uint64_t generation = 0;
  };
  std::map<int, PendingRelease> pending_release_;  // by Qt key: held keys, releases waiting to count
  QElapsedTimer clock_;
  QTimer tick_, video_timer_;
  JoystickWidget* joystick_ = nullptr;
  QSlider *linear_ = nullptr, *angular_ = nullptr;
  QLabel *linear_value_ = nullptr, *angular_value_ = nullptr, *commanded_ = nullptr;
  QPushButton *estop_ = nullptr, *rearm_ = nullptr;
  QLabel *estop_status_ = nullptr, *source_ = nullptr;
  std::unique_ptr<EStopStation> estop_station_;
  QString estop_shown_;         // the button's text and style, as last set
  QString estop_hint_;          // why the last click did nothing
  bool keyboard_lost_ = false;  // since the last activation, and nothing held since
  double heartbeat_period_ = 0.0, last_heartbeat_ = -1e9;
  QLabel* link_ = nullptr;
  QTableWidget* motors_ = nullptr;
  std::array<CameraView*, kCameraViews> views_{};
  std::array<CameraSource, kCameraViews> sources_;
  std::array<std::unique_ptr<RtspFeed>, kCameraViews> feeds_;
  std::array<std::shared_ptr<Rectifier>, kCameraViews> rectifiers_;
  std::array<QString, kCameraViews> info_topics_;  // as last emitted
  QString rtsp_host_;
  std::string rtsp_user_, rtsp_password_;  // from setRtspAuthFile; never stored
  int enlarged_ = -1;
  bool filling_ = false;          // the editors are being set, not edited
  double last_link_wall_ = -1.0;  // the bridge's last link report (up or down)
  bool link_up_ = false;
};

}  // namespace gui
}  // namespace servosila_engineer
