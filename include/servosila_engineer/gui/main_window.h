// The operator's window: driving (joystick, keys, speed limits, e-stop), the four
// cameras in a 2x2 grid (a click or the keys 1-4 enlarge a view, and again restore
// the grid), the motor table and the bridge's link state. ROS-free: commands and
// topic choices leave through signals, and ROS data arrive through slots (RosLink
// connects both, queued, from its own thread); a view fed over RTSP has its
// receiver in GStreamer's threads (RtspFeed). Nothing here waits on the network.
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

#include "servosila_engineer/gui/arm_input.h"
#include "servosila_engineer/gui/camera_view.h"
#include "servosila_engineer/gui/drive_input.h"
#include "servosila_engineer/gui/motor_row.h"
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

/// The camera views' default topics and RTSP mounts, in grid order.
constexpr int kCameraViews = 4;
QString defaultCameraTopic(int view);
QString defaultRtspUrl(int view, const QString& host);
/// The host of ROS_MASTER_URI ("localhost" without one).
QString rosMasterHost();

class MainWindow : public QMainWindow
{
  Q_OBJECT
public:
  /// rtsp_host: the default RTSP URLs' host ("" = the ROS master's, from ROS_MASTER_URI).
  explicit MainWindow(QWidget* parent = nullptr, const QString& rtsp_host = QString());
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
  /// Feeds a view from this source (and keeps it in QSettings).
  void setCameraSource(int view, const CameraSource& source);
  CameraView* cameraView(int view) const { return views_[view]; }
  /// The view shown alone, or -1 for the grid.
  int enlargedView() const { return enlarged_; }
  /// Shows this view alone, or the grid again if it is the one enlarged.
  void toggleEnlarged(int view);
  JoystickWidget* joystick() const { return joystick_; }
  QPushButton* estopButton() const { return estop_; }
  QSlider* linearSlider() const { return linear_; }
  QTableWidget* motorTable() const { return motors_; }
  QLabel* linkLabel() const { return link_; }

signals:
  /// A cmd_vel to publish (m/s, rad/s).
  void velocityCommanded(double linear, double angular);
  /// The topic to subscribe for a view; "" to unsubscribe (the view went to RTSP).
  void imageTopicChanged(int view, const QString& topic);
  /// The operator engaged (true) or released (false) the e-stop: for the bridge's
  /// e_stop topic, so the button stops every source of commands, not only this GUI.
  void eStopRequested(bool engage);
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
  /// The bridge's joint_states positions (rad by teleop::Joint; NaN unknown).
  void showJoints(const QVector<double>& rad);
  /// The bridge's headlight_state (tracked from its pulses).
  void showHeadlight(bool on);

protected:
  bool eventFilter(QObject* watched, QEvent* event) override;
  void closeEvent(QCloseEvent* event) override;
  void showEvent(QShowEvent* event) override;

private:
  double now() const;
  void publish(const Velocity& v);
  void updateEstop();
  bool handleKey(QKeyEvent* e, bool down);
  void applySource(int view, const CameraSource& source, bool save);
  void fillSourceEditor(int view);
  void commitSourceEditor(int view);
  void takeKeyboard();
  void setLinkLabel(bool up, const QString& message);
  QGroupBox* buildDrivePanel(QWidget* parent);
  QWidget* buildArmPanel(QWidget* parent);
  QVBoxLayout* buildCamerasAndRobot(QWidget* parent);
  void setUpCameraViews(const QSettings& settings);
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
    bool pending = false;
    std::uint64_t generation = 0;
  };
  std::map<int, PendingRelease> pending_release_;  // by Qt key: releases waiting to count
  QElapsedTimer clock_;
  QTimer tick_, video_timer_;
  JoystickWidget* joystick_ = nullptr;
  QSlider *linear_ = nullptr, *angular_ = nullptr;
  QLabel *linear_value_ = nullptr, *angular_value_ = nullptr, *commanded_ = nullptr;
  QPushButton* estop_ = nullptr;
  bool bridge_estop_ = false;  // the bridge's e_stop_state
  QLabel* link_ = nullptr;
  QTableWidget* motors_ = nullptr;
  std::array<CameraView*, kCameraViews> views_{};
  std::array<CameraSource, kCameraViews> sources_;
  std::array<std::unique_ptr<RtspFeed>, kCameraViews> feeds_;
  QString rtsp_host_;
  int enlarged_ = -1;
  bool filling_ = false;          // the editors are being set, not edited
  double last_link_wall_ = -1.0;  // the bridge's last link report (up or down)
  bool link_up_ = false;
};

}  // namespace gui
}  // namespace servosila_engineer
