#include "servosila_engineer/teleop/drive_controller.h"

#include <cmath>
#include <sstream>

namespace servosila_engineer
{
namespace teleop
{
void DeadReckoning::update(double t, double v, double w)
{
  if (started_ && t > t_)
  {
    const double dt = t - t_;
    const double dyaw = w_ * dt;
    if (std::fabs(dyaw) < 1e-9)
    {
      x_ += v_ * dt * std::cos(yaw_ + 0.5 * dyaw);
      y_ += v_ * dt * std::sin(yaw_ + 0.5 * dyaw);
    }
    else
    {
      // Exact integration along the arc of radius v/w.
      const double r = v_ / w_;
      x_ += r * (std::sin(yaw_ + dyaw) - std::sin(yaw_));
      y_ -= r * (std::cos(yaw_ + dyaw) - std::cos(yaw_));
    }
    yaw_ = std::remainder(yaw_ + dyaw, 2.0 * M_PI);
    distance_ += std::fabs(v_) * dt;
    turned_ += std::fabs(dyaw);
  }
  if (!started_ || t > t_)
  {
    t_ = t;
  }
  started_ = true;
  v_ = v;
  w_ = w;
}

std::string validate(const DriveConfig& c)
{
  if (!(std::isfinite(c.cmd_timeout) && c.cmd_timeout > 0.0 && c.cmd_timeout <= 3600.0))
  {
    std::ostringstream s;
    s << "cmd_timeout = " << c.cmd_timeout << ": must be in (0, 3600] s";
    return s.str();
  }
  const std::string scaling = protocol::validate(c.scaling);
  return scaling.empty() ? protocol::validate(c.mapping) : scaling;
}

CommandOutcome DriveController::setCommand(double v, double w, double now)
{
  CommandOutcome out;
  out.units = protocol::toDriveUnits(v, w, config_.scaling);
  out.rejected = out.units.non_finite;
  units_ = out.units;  // a non-finite command is a stop, not "keep the last one"
  last_command_time_ = now;
  timed_out_ = false;
  return out;
}

bool DriveController::checkTimeout(double now)
{
  if (timed_out_ || now - last_command_time_ < config_.cmd_timeout)
  {
    return false;
  }
  timed_out_ = true;
  units_ = protocol::DriveUnits{};
  return true;
}

protocol::ControlPacket DriveController::packet() const
{
  return protocol::makeDrivePacket(units_, config_.mapping);
}

}  // namespace teleop
}  // namespace servosila_engineer
