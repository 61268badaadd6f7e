#include "servosila_engineer/gui/gamepad_feed.h"

#include <chrono>

#include "servosila_engineer/common/clock.h"
#include "servosila_engineer/teleop/evdev_gamepad.h"

namespace servosila_engineer
{
namespace gui
{
namespace
{
double monotonicNow()
{
  return monotonicSeconds();
}
}  // namespace

GamepadFeed::GamepadFeed(const QString& device, const teleop::PadTeleopConfig& config, QObject* parent)
    : QObject(parent), pad_(new teleop::EvdevGamepad(device.toStdString())), teleop_(config)
{
  connect(&timer_, &QTimer::timeout, this, &GamepadFeed::pollOnce);
}

GamepadFeed::~GamepadFeed() = default;

void GamepadFeed::start()
{
  timer_.start(20);
  pollOnce();
}

void GamepadFeed::pollOnce()
{
  const double now = monotonicNow();
  pad_->poll(0, now);
  const teleop::PadOutput out = teleop_.update(pad_->state(), now);
  if (out.twist)
    emit velocityCommanded(out.linear, out.angular);
  if (out.joints)
    emit jointsCommanded(QVector<double>(out.joint_velocity.begin(), out.joint_velocity.end()));
  if (out.gripper)
    emit gripperCommanded(out.gripper_direction);
  if (out.toggle_headlight)
    emit headlightToggled();
  QString s;
  if (pad_->connected())
    s = tr("pad: %1 - %2, %3 mode")
            .arg(QString::fromStdString(pad_->name()))
            .arg(teleop_.active() ? tr("DEAD-MAN HELD") : tr("hold LB to move"))
            .arg(teleop_.armMode() ? tr("arm") : tr("drive"));
  else
    s = tr("pad: none (plug in an Xbox 360 or compatible pad)");
  if (s != status_)
  {
    status_ = s;
    emit statusChanged(s);
  }
}

}  // namespace gui
}  // namespace servosila_engineer
