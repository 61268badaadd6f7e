#include "servosila_engineer/gui/drive_input.h"

#include <algorithm>
#include <cmath>

namespace servosila_engineer
{
namespace gui
{
namespace
{
double clampUnit(double v)
{
  return std::isfinite(v) ? std::max(-1.0, std::min(1.0, v)) : 0.0;
}

// An axis through the deadzone: exactly 0 inside, the rest rescaled to (0, 1].
double deadzoned(double v, double deadzone)
{
  const double a = std::fabs(v);
  if (a <= deadzone)
    return 0.0;
  return std::copysign((a - deadzone) / (1.0 - deadzone), v);
}

}  // namespace

DriveInput::DriveInput(Sink sink, double period) : sink_(std::move(sink)), period_(period) {}

void DriveInput::setLimits(double max_linear, double max_angular)
{
  if (std::isfinite(max_linear) && max_linear >= 0.0)
    max_linear_ = max_linear;
  if (std::isfinite(max_angular) && max_angular >= 0.0)
    max_angular_ = max_angular;
}

void DriveInput::setJoystickDeadzone(double fraction)
{
  if (std::isfinite(fraction) && fraction >= 0.0 && fraction < 1.0)
    deadzone_ = fraction;
}

void DriveInput::setJoystick(double x, double y, bool held, double now)
{
  joystick_held_ = held;
  jx_ = held ? clampUnit(x) : 0.0;
  jy_ = held ? clampUnit(y) : 0.0;
  update(now, true);
}

void DriveInput::setKey(DriveKey key, bool down, double now)
{
  bool& k = keys_[static_cast<int>(key)];
  if (k == down)
    return;  // auto-repeat of a held key changes nothing
  k = down;
  update(now, true);
}

void DriveInput::stop(double now)
{
  std::fill(std::begin(keys_), std::end(keys_), false);
  joystick_held_ = false;
  jx_ = jy_ = 0.0;
  was_active_ = false;
  if (!estop_)
    send(Velocity(), now);  // one zero, whether or not this GUI was driving
}

void DriveInput::emergencyStop(double now)
{
  if (estop_)
    return;
  estop_ = true;
  was_active_ = false;
  send(Velocity(), now);
}

void DriveInput::rearm()
{
  // Re-arming publishes nothing: the robot moves again only when a control does.
  estop_ = false;
  std::fill(std::begin(keys_), std::end(keys_), false);
  joystick_held_ = false;
  jx_ = jy_ = 0.0;
  was_active_ = false;
}

bool DriveInput::active() const
{
  return !estop_ && (joystick_held_ || keys_[0] || keys_[1] || keys_[2] || keys_[3]);
}

Velocity DriveInput::command() const
{
  Velocity v;
  if (!active())
    return v;
  if (keys_[0] || keys_[1] || keys_[2] || keys_[3])
  {
    // Keys win over the joystick: full speed in the pressed directions.
    v.linear = max_linear_ * ((keys_[0] ? 1.0 : 0.0) - (keys_[1] ? 1.0 : 0.0));
    v.angular = max_angular_ * ((keys_[2] ? 1.0 : 0.0) - (keys_[3] ? 1.0 : 0.0));
  }
  else
  {
    v.linear = max_linear_ * deadzoned(jy_, deadzone_);
    v.angular = -max_angular_ * deadzoned(jx_, deadzone_);  // right on the stick turns clockwise
  }
  return v;
}

void DriveInput::tick(double now)
{
  update(now, false);
}

void DriveInput::update(double now, bool changed)
{
  if (estop_)
    return;
  const bool is_active = active();
  if (is_active && (changed || now - last_sent_ >= period_ - 1e-9))
    send(command(), now);
  else if (!is_active && was_active_)
    send(Velocity(), now);  // the one zero after the last control let go
  was_active_ = is_active;
}

void DriveInput::send(const Velocity& v, double now)
{
  last_sent_ = now;
  if (sink_)
    sink_(v);
}

}  // namespace gui
}  // namespace servosila_engineer
