// The operator's window: driving (joystick, keys, speed limits, e-stop), one camera
// view, the motor table and the bridge's link state. ROS-free: commands leave through
// a signal, and ROS data arrive through slots (RosLink connects both, queued, from its
// own thread), so nothing here waits on the network.
#pragma once

#include <QElapsedTimer>
#include <QImage>
#include <QMainWindow>
#include <QMetaType>
#include <QString>
#include <QTimer>
#include <QVector>

#include <memory>

#include "servosila_engineer/gui/drive_input.h"

class QComboBox;
class QLabel;
class QPushButton;
class QSlider;
class QTableWidget;

namespace servosila_engineer
{
namespace gui
{
class JoystickWidget;

/// One row of the motor table (a MotorState of the telemetry message).
struct MotorRow
{
  int device_id = 0;
  QString name;
  int state = 0, mode = 0;
  quint32 position = 0;
  int speed = 0, amps = 0;
  int fault = 0, faults = 0;
};

/// A camera frame converted for display ("" error), or why it could not be.
QImage imageFromFrame(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                      const std::string& encoding, QString* error);

class MainWindow : public QMainWindow
{
  Q_OBJECT
public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  DriveInput& drive() { return *drive_; }
  QString imageTopic() const;
  JoystickWidget* joystick() const { return joystick_; }
  QLabel* videoLabel() const { return video_; }
  QPushButton* estopButton() const { return estop_; }
  QSlider* linearSlider() const { return linear_; }
  QTableWidget* motorTable() const { return motors_; }
  QLabel* linkLabel() const { return link_; }

signals:
  /// A cmd_vel to publish (m/s, rad/s).
  void velocityCommanded(double linear, double angular);
  void imageTopicChanged(const QString& topic);

public slots:
  /// A frame of the selected topic: stamp in seconds (ROS time), its age is shown.
  void showFrame(const QImage& image, double stamp, double now, const QString& encoding, const QString& error);
  void showTelemetry(const QVector<servosila_engineer::gui::MotorRow>& rows);
  /// The bridge's link from /diagnostics.
  void showLink(bool up, const QString& message);

protected:
  bool eventFilter(QObject* watched, QEvent* event) override;
  void closeEvent(QCloseEvent* event) override;

private:
  double now() const;
  void publish(const Velocity& v);
  void updateEstop();
  void updateVideoState();
  bool handleKey(QKeyEvent* e, bool down);

  std::unique_ptr<DriveInput> drive_;
  QElapsedTimer clock_;
  QTimer tick_, video_timer_;
  JoystickWidget* joystick_ = nullptr;
  QSlider *linear_ = nullptr, *angular_ = nullptr;
  QLabel *linear_value_ = nullptr, *angular_value_ = nullptr, *commanded_ = nullptr;
  QPushButton* estop_ = nullptr;
  QComboBox* topic_ = nullptr;
  QLabel *video_ = nullptr, *video_info_ = nullptr, *link_ = nullptr;
  QTableWidget* motors_ = nullptr;
  double last_frame_wall_ = -1.0, last_frame_age_ = 0.0, fps_ = 0.0;
  QString last_encoding_;
  double last_link_wall_ = -1.0;
  bool link_up_ = false;
};

}  // namespace gui
}  // namespace servosila_engineer

Q_DECLARE_METATYPE(servosila_engineer::gui::MotorRow)
Q_DECLARE_METATYPE(QVector<servosila_engineer::gui::MotorRow>)
