#include "servosila_engineer/teleop/safety.h"

#include <cmath>
#include <sstream>

namespace servosila_engineer
{
namespace teleop
{
EStopLatch::EStopLatch(double heartbeat_timeout, double now)
    : heartbeat_timeout_(heartbeat_timeout > 0.0 && std::isfinite(heartbeat_timeout) ? heartbeat_timeout : 0.0),
      last_heartbeat_(now)
{
}

bool EStopLatch::engage(const std::string& why)
{
  const bool was_released = !engaged_;
  if (was_released)
    reason_ = why;  // the first reason stays: it is what stopped the robot
  engaged_ = true;
  return was_released;
}

std::string EStopLatch::release(double now)
{
  if (heartbeatEnabled() && now - last_heartbeat_ > heartbeat_timeout_)
  {
    std::ostringstream s;
    s << "the e-stop heartbeat is missing (none for " << now - last_heartbeat_ << " s, timeout " << heartbeat_timeout_
      << " s): a release needs a live station";
    return s.str();
  }
  engaged_ = false;
  reason_.clear();
  return "";
}

EStopLatch::FalseMessage EStopLatch::onFalse(double now)
{
  if (heartbeatEnabled())
  {
    last_heartbeat_ = now;
    return FalseMessage::kHeartbeat;
  }
  if (engaged_)
  {
    ++refused_releases_;
    return FalseMessage::kRefusedRelease;
  }
  return FalseMessage::kNoEffect;
}

bool EStopLatch::checkHeartbeat(double now, std::string* why)
{
  if (!heartbeatEnabled() || engaged_ || now - last_heartbeat_ <= heartbeat_timeout_)
    return false;
  std::ostringstream s;
  s << "no heartbeat (false on e_stop) for " << now - last_heartbeat_ << " s, timeout " << heartbeat_timeout_ << " s";
  *why = s.str();
  ++heartbeat_stops_;
  return true;
}

double EStopLatch::heartbeatDeadline() const
{
  return heartbeatEnabled() && !engaged_ ? last_heartbeat_ + heartbeat_timeout_ : HUGE_VAL;
}

bool LinkMonitor::checkDown(double now)
{
  const bool up_now = up(now);
  const bool went_down = was_up_ && !up_now;
  was_up_ = up_now;
  return went_down;
}

const char* linkStateText(LinkMonitor::State s)
{
  switch (s)
  {
    case LinkMonitor::State::kWaiting:
      return "waiting for telemetry";
    case LinkMonitor::State::kUp:
      return "up";
    case LinkMonitor::State::kDown:
      break;
  }
  return "down";
}

}  // namespace teleop
}  // namespace servosila_engineer
