// The GUI's E-STOP as a station of the bridge's e-stop (ISO 13850 style). ROS- and
// Qt-free: the window feeds it the button, the bridge's latched e_stop_state, the
// release's answer and its clock, and publishes what it asks for. The bridge's state
// is the truth about the robot; this only makes sure it is told, and shows it.
//  - engage(): "true on e_stop" at once, then again every resend period until the
//    bridge's e_stop_state says true. Without that confirmation within the confirm
//    timeout, state() is kNotConfirmed (it keeps re-sending until confirmed).
//  - A false from the bridge while this station waits for its confirmation is ignored
//    (the bridge's latched state from before the press may arrive after it).
//  - The bridge engaged by any source (e_stop_state true) latches this station too.
//  - requestRelease() (a click on the latched button) asks for the bridge's ~release
//    once; the answer comes through releaseDone(). Refused within the release guard
//    time after this station's last engage, so that a double click on E-STOP does not
//    undo itself, and while waiting for a confirmation (a click then engages again).
//  - A failed release leaves it latched, with the failure's message in error().
//  - The bridge released (its e_stop_state false after a confirmed true), by this
//    station or another one: unlatched. latched() false never moves anything: the
//    window's controls stay let go until a new press.
#pragma once

#include <functional>
#include <string>

namespace servosila_engineer
{
namespace gui
{
class EStopStation
{
public:
  enum class State
  {
    kReady,         ///< engaged neither here nor at the bridge
    kEngaging,      ///< engaged here, the bridge's confirmation not yet due
    kNotConfirmed,  ///< engaged here, no confirmation within the confirm timeout
    kLatched,       ///< the bridge says engaged (by this station or another source)
    kReleasing,     ///< a release asked of the bridge, its answer not yet in
  };
  using Action = std::function<void()>;
  /// send_engage: publish true on e_stop; request_release: call the bridge's ~release
  /// without waiting (the answer goes to releaseDone). Times in s.
  EStopStation(Action send_engage, Action request_release, double resend_period = 0.1, double confirm_timeout = 0.5,
               double release_guard = 1.0);

  /// The button or Escape: engage (again: re-sent, the confirm timeout not restarted).
  /// During a release: the bridge's "engaged" no longer counts as the confirmation
  /// (the release may have gone through); if the release is granted, the re-sending
  /// engages the bridge again, and if it is refused, the bridge stayed engaged.
  void engage(double now);
  /// A click on the latched button: true if a release was asked for.
  bool requestRelease(double now);
  /// The bridge's ~release answered (ignored unless a release was asked for).
  void releaseDone(bool ok, const std::string& message);
  /// The bridge's e_stop_state.
  void bridgeState(bool engaged);
  /// The clock (10 Hz or faster): re-sends and the confirm timeout.
  void tick(double now);

  State state() const;
  /// The window's controls are held: any state but kReady.
  bool latched() const { return state() != State::kReady; }
  /// This station engaged it (false: another source did, as far as it knows).
  bool engagedHere() const { return engaged_here_; }
  bool bridgeEngaged() const { return bridge_engaged_; }
  /// Why the last release failed ("" after a success or a new engage).
  const std::string& error() const { return error_; }

private:
  void send(double now);

  Action send_engage_, request_release_;
  double resend_period_, confirm_timeout_, release_guard_;
  bool engaged_here_ = false;         // this station's engage, until released
  bool confirmed_ = false;            // the bridge said true since that engage
  bool bridge_engaged_ = false;       // the bridge's last e_stop_state
  bool releasing_ = false;            // asked, and no engage since
  bool release_outstanding_ = false;  // asked, and not answered yet
  bool timed_out_ = false;            // no confirmation within confirm_timeout_
  double engaged_at_ = -1e9, last_engage_ = -1e9, last_sent_ = -1e9;
  std::string error_;
};

}  // namespace gui
}  // namespace servosila_engineer
