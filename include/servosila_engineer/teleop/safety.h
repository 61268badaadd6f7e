// The bridge's stop rules without ROS: the latched e-stop (ISO 13850 practice) and
// the link to the robot. Times are plain seconds on a monotonic clock chosen by the
// caller. Not thread-safe; the bridge holds a mutex around them. docs/safety.md lists
// every hazard and the test that shows each rule.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <string>

namespace servosila_engineer
{
namespace teleop
{
/// The e-stop latch.
///  - engage() latches it, from any source; it stays engaged until release().
///  - release() is the one way out (the bridge's ~release service: a deliberate act,
///    logged with its caller). A false on the e_stop topic never releases.
///  - Optional heartbeat (heartbeat_timeout > 0): a station publishes false on e_stop
///    at least every half timeout. Each publisher of a heartbeat is a station, and the
///    silence of any one of them for longer than the timeout engages: another node's
///    false (a leftover `rostopic pub`) cannot keep a frozen station's robot moving.
///    With no station yet, the silence counts from construction. A release needs at
///    least one live station; it forgets the stations that have gone silent (the
///    operator's deliberate act acknowledges them).
///  - Neither engaging nor releasing restores a command: the caller drops every
///    pending command on both.
class EStopLatch
{
public:
  /// heartbeat_timeout: s, 0 = no heartbeat. now: the start of the silence count.
  EStopLatch(double heartbeat_timeout, double now);

  bool engaged() const { return engaged_; }
  /// Why it is engaged ("" when released).
  const std::string& reason() const { return reason_; }

  /// Latches with this reason; returns true if it was released before.
  bool engage(const std::string& why);

  /// Releases at now; "" on success, else why not (it stays engaged).
  std::string release(double now);

  /// What a false on the e_stop topic was.
  enum class FalseMessage
  {
    kHeartbeat,       ///< the heartbeat is on: the station is alive
    kRefusedRelease,  ///< no heartbeat, and engaged: a release attempt, refused
    kNoEffect,        ///< no heartbeat, and already released
  };
  /// station: the publisher's name (its heartbeat is tracked on its own).
  FalseMessage onFalse(double now, const std::string& station = std::string());

  /// The heartbeat's watchdog at now: true when the station has been silent for
  /// longer than the timeout while released; *why says so. The caller engages then
  /// (with everything an engagement does), which ends the report.
  bool checkHeartbeat(double now, std::string* why);
  /// When the heartbeat watchdog fires if no heartbeat comes (+inf when it is off or
  /// the latch is already engaged).
  double heartbeatDeadline() const;
  bool heartbeatEnabled() const { return heartbeat_timeout_ > 0.0; }
  double heartbeatTimeout() const { return heartbeat_timeout_; }
  /// s since the oldest station's last heartbeat (or since construction, with none).
  double heartbeatAge(double now) const { return now - oldestHeartbeat(); }
  /// The stations heard, with the time of their last heartbeat.
  const std::map<std::string, double>& stations() const { return stations_; }

  std::uint64_t refusedReleases() const { return refused_releases_; }
  std::uint64_t heartbeatStops() const { return heartbeat_stops_; }

private:
  double oldestHeartbeat() const;

  double heartbeat_timeout_;
  double start_;
  std::map<std::string, double> stations_;
  bool engaged_ = false;
  std::string reason_;
  std::uint64_t refused_releases_ = 0, heartbeat_stops_ = 0;
};

/// The link to the robot, judged from its telemetry.
///  - Waiting: no telemetry yet. Down: none for longer than link_timeout. Up otherwise.
///  - With stop_on_link_down, commands are refused unless the link is up, and the
///    caller stops the tracks and drops the joints' commands when it goes down; it
///    keeps sending zero packets, so the robot's own watchdog stays fed. Motion
///    resumes only on a new command once the link is back.
class LinkMonitor
{
public:
  enum class State
  {
    kWaiting,  ///< no telemetry yet
    kUp,
    kDown,
  };

  explicit LinkMonitor(double link_timeout) : timeout_(link_timeout) {}

  void telemetry(double now)
  {
    heard_ = true;
    last_ = now;
  }
  State state(double now) const
  {
    return !heard_ ? State::kWaiting : now - last_ <= timeout_ ? State::kUp : State::kDown;
  }
  bool up(double now) const { return state(now) == State::kUp; }
  /// Applies the rule at now: returns true exactly once when the link went from up
  /// to down (the caller stops everything then).
  bool checkDown(double now);
  /// When the link goes down if no telemetry comes (+inf when not up).
  double deadline(double now) const { return up(now) ? last_ + timeout_ : HUGE_VAL; }
  /// s since the last telemetry, or -1 if none yet.
  double age(double now) const { return heard_ ? now - last_ : -1.0; }
  double timeout() const { return timeout_; }

private:
  double timeout_;
  bool heard_ = false;
  double last_ = 0.0;
  bool was_up_ = false;
};

/// "waiting for telemetry", "up", "down".
const char* linkStateText(LinkMonitor::State s);

}  // namespace teleop
}  // namespace servosila_engineer
