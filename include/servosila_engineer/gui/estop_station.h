// The GUI's E-STOP as a station of the bridge's e-stop (ISO 13850 style). ROS- and
// Qt-free: the window feeds it the button, the bridge's latched e_stop_state, the
// release's answer and its clock, and publishes what it asks for. The bridge's state
// is the truth about the robot; this only makes sure it is told, and shows it.
//  - engage() (the E-STOP button or Escape, in every state, also while a release is
//    on its way): "true on e_stop" at once, then again every resend period until the
//    bridge's e_stop_state says true. Without that confirmation within the confirm
//    timeout, state() is kNotConfirmed (it keeps re-sending until confirmed). The
//    E-STOP never releases anything.
//  - A false from the bridge while this station waits for its confirmation is ignored
//    (the bridge's latched state from before the press may arrive after it).
//  - The bridge engaged by any source (e_stop_state true) latches this station too.
//  - requestRelease() (the separate Re-arm control) asks for the bridge's ~release
//    once, under a new generation; the answer comes through releaseDone() with that
//    generation. Refused unless kLatched (not while one is on its way, nor while
//    waiting for a confirmation), and within the release guard time after this
//    station's last engage, so that a reflex E-STOP then Re-arm does not undo itself.
//  - No answer within the release timeout (a bridge that accepted the call and never
//    answers): refused ("no answer from <release name> within 3 s"), still latched;
//    the late answer is dropped (its generation is no longer the one awaited).
//  - A failed release leaves it latched, with the failure's message in error().
//  - The bridge released (its e_stop_state false after a confirmed true), by this
//    station or another one: unlatched. latched() false never moves anything: the
//    window's controls stay let go until a new press.
#pragma once

#include <cstdint>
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
  /// Asks for the bridge's ~release; its answer goes to releaseDone(generation, ...).
  using ReleaseAction = std::function<void(std::uint64_t generation)>;
  /// send_engage: publish true on e_stop; request_release: call the bridge's ~release
  /// without waiting (the answer goes to releaseDone). Times in s.
  EStopStation(Action send_engage, ReleaseAction request_release, double resend_period = 0.1,
               double confirm_timeout = 0.5, double release_guard = 1.0, double release_timeout = 3.0);

  /// What the release calls, for the timeout's message (e.g. the service's name).
  void setReleaseName(const std::string& name) { release_name_ = name; }
  /// The button or Escape: engage (again: re-sent, the confirm timeout not restarted).
  /// During a release: the bridge's "engaged" no longer counts as the confirmation
  /// (the release may have gone through); if the release is granted, the re-sending
  /// engages the bridge again, and if it is refused, the bridge stayed engaged.
  void engage(double now);
  /// The Re-arm control: true if a release was asked for.
  bool requestRelease(double now);
  /// The re-arm is on offer (kLatched; within the guard it is still refused).
  bool canRequestRelease() const { return state() == State::kLatched; }
  /// The bridge's ~release answered (ignored unless it is the one awaited).
  void releaseDone(std::uint64_t generation, bool ok, const std::string& message);
  /// The bridge's e_stop_state.
  void bridgeState(bool engaged);
  /// The clock (10 Hz or faster): re-sends, the confirm and the release timeouts.
  void tick(double now);

  State state() const;
  /// The window's controls are held: any state but kReady.
  bool latched() const { return state() != State::kReady; }
  /// This station engaged it (false: another source did, as far as it knows).
  bool engagedHere() const { return engaged_here_; }
  bool bridgeEngaged() const { return bridge_engaged_; }
  /// Why the last release failed ("" after a success or a new engage).
  const std::string& error() const { return error_; }
  /// The generation of the last release asked for (0: none yet).
  std::uint64_t releaseGeneration() const { return release_generation_; }

private:
  void send(double now);
  void releaseTimedOut();

  Action send_engage_;
  ReleaseAction request_release_;
  double resend_period_, confirm_timeout_, release_guard_, release_timeout_;
  std::string release_name_ = "the bridge's ~release";
  bool engaged_here_ = false;             // this station's engage, until released
  bool confirmed_ = false;                // the bridge said true since that engage
  bool bridge_engaged_ = false;           // the bridge's last e_stop_state
  bool releasing_ = false;                // asked, and no engage since
  bool release_outstanding_ = false;      // asked, and neither answered nor timed out yet
  bool timed_out_ = false;                // no confirmation within confirm_timeout_
  std::uint64_t release_generation_ = 0;  // of the release awaited (or the last one)
  double engaged_at_ = -1e9, last_engage_ = -1e9, last_sent_ = -1e9, release_asked_at_ = -1e9;
  std::string error_;
};

}  // namespace gui
}  // namespace servosila_engineer
