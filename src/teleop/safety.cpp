#include "servosila_engineer/teleop/safety.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <sstream>

namespace servosila_engineer
{
namespace teleop
{
EStopLatch::EStopLatch(double heartbeat_timeout, double now)
    : heartbeat_timeout_(heartbeat_timeout > 0.0 && std::isfinite(heartbeat_timeout) ? heartbeat_timeout : 0.0),
      start_(now)
{
}

double EStopLatch::oldestHeartbeat() const
{
  if (stations_.empty())
    return start_;
  double t = HUGE_VAL;
  for (const auto& s : stations_)
    t = std::min(t, s.second);
  return t;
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
  if (heartbeatEnabled())
  {
    // The stations gone silent are acknowledged by this deliberate act and forgotten;
    // at least one must still be alive.
    for (auto it = stations_.begin(); it != stations_.end();)
      it = now - it->second > heartbeat_timeout_ ? stations_.erase(it) : std::next(it);
    if (stations_.empty())
    {
      std::ostringstream s;
      s << "the e-stop heartbeat is missing (no station's false on e_stop within the " << heartbeat_timeout_
        << " s timeout): a release needs a live station";
      return s.str();
    }
  }
  engaged_ = false;
  reason_.clear();
  return "";
}

EStopLatch::FalseMessage EStopLatch::onFalse(double now, const std::string& station)
{
  if (heartbeatEnabled())
  {
    stations_[station] = now;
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
  if (!heartbeatEnabled() || engaged_ || now - oldestHeartbeat() <= heartbeat_timeout_)
    return false;
  std::ostringstream s;
  s << "no heartbeat (false on e_stop) ";
  if (stations_.empty())
    s << "from any station for " << now - start_ << " s";
  const char* sep = "";
  for (const auto& st : stations_)
  {
    if (now - st.second <= heartbeat_timeout_)
      continue;
    s << sep << "from " << (st.first.empty() ? std::string("a station") : st.first) << " for " << now - st.second
      << " s";
    sep = ", ";
  }
  s << ", timeout " << heartbeat_timeout_ << " s";
  *why = s.str();
  ++heartbeat_stops_;
  return true;
}

double EStopLatch::heartbeatDeadline() const
{
  return heartbeatEnabled() && !engaged_ ? oldestHeartbeat() + heartbeat_timeout_ : HUGE_VAL;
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
