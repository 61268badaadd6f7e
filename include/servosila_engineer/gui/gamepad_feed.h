// The GUI's game pad: an EvdevGamepad polled by a 20 ms timer on the widget thread
// (every read is non-blocking, and the rescan for a hot-plugged pad is one listing
// of /dev/input every 0.5 s), with PadTeleop's mapping and dead-man
// (teleop/gamepad.h). Its commands leave through signals, as the window's own do.
#pragma once

#include <QObject>
#include <QString>
#include <QTimer>
#include <QVector>

#include <memory>

#include "servosila_engineer/teleop/gamepad.h"

namespace servosila_engineer
{
namespace teleop
{
class EvdevGamepad;
}
namespace gui
{
class GamepadFeed : public QObject
{
  Q_OBJECT
public:
  /// device "": the first pad found.
  GamepadFeed(const QString& device, const teleop::PadTeleopConfig& config, QObject* parent = nullptr);
  ~GamepadFeed() override;
  void start();
  void setDriveLimits(double max_linear, double max_angular) { teleop_.setDriveLimits(max_linear, max_angular); }
  /// Polls once (the timer's work; tests call it directly).
  void pollOnce();
  bool active() const { return teleop_.active(); }
  /// The GUI's e-stop latched or re-armed: the pad moves nothing until its dead-man is
  /// let go and pressed again (PadTeleop::requireNewDeadmanPress).
  void requireNewDeadmanPress() { teleop_.requireNewDeadmanPress(); }
  QString status() const { return status_; }

signals:
  void velocityCommanded(double linear, double angular);
  void jointsCommanded(const QVector<double>& rad_s);  ///< by teleop::Joint
  void gripperCommanded(int direction);
  void headlightToggled();
  void statusChanged(const QString& status);

private:
  std::unique_ptr<teleop::EvdevGamepad> pad_;
  teleop::PadTeleop teleop_;
  QTimer timer_;
  QString status_;
};

}  // namespace gui
}  // namespace servosila_engineer
