#include "servosila_engineer/teleop/command_mux.h"

#include <cmath>
#include <set>
#include <sstream>

namespace servosila_engineer
{
namespace teleop
{
const char* const kNoSource = "none";

namespace
{
// "topics[1] (gui)": how an error names an entry.
std::string entryName(const char* list, std::size_t i, const std::string& name)
{
  std::ostringstream s;
  s << list << "[" << i << "]";
  if (!name.empty())
    s << " (" << name << ")";
  return s.str();
}

// The fields both lists share; "" if they are fine.
std::string checkCommon(const std::string& entry, const std::string& name, const std::string& topic, double timeout,
                        int priority)
{
  std::ostringstream s;
  if (name.empty())
    s << entry << ": no name";
  else if (topic.empty())
    s << entry << ": no topic";
  else if (!(std::isfinite(timeout) && timeout >= 0.0))
    s << entry << ": timeout " << timeout << " must be >= 0 s";
  else if (priority < 0 || priority > 255)
    s << entry << ": priority " << priority << " must be in 0..255";
  return s.str();
}

}  // namespace

std::string validate(const MuxConfig& c)
{
  if (c.sources.empty())
    return "topics: no source";
  std::set<std::string> names, topics;
  for (std::size_t i = 0; i < c.sources.size(); ++i)
  {
    const MuxSource& s = c.sources[i];
    const std::string entry = entryName("topics", i, s.name);
    std::string e = checkCommon(entry, s.name, s.topic, s.timeout, s.priority);
    if (!e.empty())
      return e;
    if (s.name == kNoSource)
      return entry + ": the name '" + kNoSource + "' is reserved (active_source says it when no source owns the robot)";
    if (!names.insert(s.name).second)
      return entry + ": duplicate name '" + s.name + "'";
    for (const std::string* t : {&s.topic, &s.joint_topic, &s.gripper_topic})
      if (!t->empty() && !topics.insert(*t).second)
        return entry + ": topic '" + *t + "' is already another source's";
  }
  std::set<std::string> lock_names;
  for (std::size_t i = 0; i < c.locks.size(); ++i)
  {
    const MuxLock& l = c.locks[i];
    const std::string entry = entryName("locks", i, l.name);
    std::string e = checkCommon(entry, l.name, l.topic, l.timeout, l.priority);
    if (!e.empty())
      return e;
    if (!lock_names.insert(l.name).second)
      return entry + ": duplicate name '" + l.name + "'";
    if (topics.count(l.topic))
      return entry + ": topic '" + l.topic + "' is a source's";
  }
  return "";
}

CommandMux::CommandMux(const MuxConfig& config)
    : config_(config), sources_(config.sources.size()), locks_(config.locks.size())
{
}

bool CommandMux::active(std::size_t i, double now) const
{
  const SourceState& s = sources_[i];
  const double timeout = config_.sources[i].timeout;
  return s.heard && (timeout == 0.0 || now - s.last <= timeout);
}

bool CommandMux::lockEngaged(std::size_t i, double now) const
{
  const LockState& l = locks_[i];
  const double timeout = config_.locks[i].timeout;
  if (timeout > 0.0 && (!l.heard || now - l.last > timeout))
    return true;  // a silent lock locks, as in twist_mux
  return l.heard && l.value;
}

int CommandMux::lockPriority(double now) const
{
  int p = -1;
  for (std::size_t i = 0; i < locks_.size(); ++i)
    if (lockEngaged(i, now) && config_.locks[i].priority > p)
      p = config_.locks[i].priority;
  return p;
}

int CommandMux::owner(double now) const
{
  const int lock = lockPriority(now);
  int best = -1;
  for (std::size_t i = 0; i < sources_.size(); ++i)
  {
    const int p = config_.sources[i].priority;
    if (p >= lock && active(i, now) && (best < 0 || p > config_.sources[static_cast<std::size_t>(best)].priority))
      best = static_cast<int>(i);
  }
  return best;
}

std::string CommandMux::ownerName(double now) const
{
  const int o = owner(now);
  return o < 0 ? std::string(kNoSource) : config_.sources[static_cast<std::size_t>(o)].name;
}

CommandMux::Verdict CommandMux::offer(std::size_t i, Channel channel, double now, bool stop)
{
  SourceState& s = sources_[i];
  ChannelState& c = s.channels[static_cast<std::size_t>(channel)];
  const double timeout = config_.sources[i].timeout;
  // This topic held since a release: a stop on it, or its silence as long as the
  // source's timeout, lets it go; nothing on another topic does.
  if (c.held && (stop || !c.heard || (timeout > 0.0 && now - c.last > timeout)))
    c.held = false;
  c.heard = true;
  c.last = now;
  c.last_was_stop = stop;
  s.heard = true;
  s.last = now;
  if (owner(now) == static_cast<int>(i))
  {
    if (c.held)
    {
      ++s.held_back;
      return Verdict::kHeld;
    }
    ++s.accepted;
    return Verdict::kAccepted;
  }
  ++s.dropped;
  return config_.sources[i].priority < lockPriority(now) ? Verdict::kLocked : Verdict::kLowerPriority;
}

void CommandMux::setLock(std::size_t i, bool locked, double now)
{
  LockState& l = locks_[i];
  l.heard = true;
  l.value = locked;
  l.last = now;
}

void CommandMux::holdAll()
{
  // A topic whose last word was a stop has nothing to restart.
  for (SourceState& s : sources_)
    for (ChannelState& c : s.channels)
      c.held = c.heard && !c.last_was_stop;
}

bool CommandMux::held(std::size_t source) const
{
  for (const ChannelState& c : sources_[source].channels)
    if (c.held)
      return true;
  return false;
}

double CommandMux::nextChange(double now) const
{
  double t = HUGE_VAL;
  for (std::size_t i = 0; i < sources_.size(); ++i)
  {
    const double timeout = config_.sources[i].timeout;
    if (timeout > 0.0 && active(i, now))
      t = std::min(t, sources_[i].last + timeout);
  }
  for (std::size_t i = 0; i < locks_.size(); ++i)
  {
    const double timeout = config_.locks[i].timeout;
    if (timeout > 0.0 && locks_[i].heard && now - locks_[i].last <= timeout)
      t = std::min(t, locks_[i].last + timeout);
  }
  return t;
}

}  // namespace teleop
}  // namespace servosila_engineer
