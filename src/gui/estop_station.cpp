#include "servosila_engineer/gui/estop_station.h"

#include <cstdio>
#include <utility>

namespace servosila_engineer
{
namespace gui
{
EStopStation::EStopStation(Action send_engage, ReleaseAction request_release, double resend_period,
                           double confirm_timeout, double release_guard, double release_timeout)
    : send_engage_(std::move(send_engage)),
      request_release_(std::move(request_release)),
      resend_period_(resend_period),
      confirm_timeout_(confirm_timeout),
      release_guard_(release_guard),
      release_timeout_(release_timeout)
{
}

void EStopStation::engage(double now)
{
  const bool was_releasing = releasing_;
  releasing_ = false;
  error_.clear();
  if (!engaged_here_ || confirmed_ || was_releasing)
  {
    // A new engage: the bridge's last word counts as its confirmation only if it
    // already says engaged (the robot is stopped either way), and no release is on
    // its way (which may release it after this true arrived).
    engaged_here_ = true;
    confirmed_ = bridge_engaged_ && !release_outstanding_;
    engaged_at_ = now;
    timed_out_ = false;
  }
  last_engage_ = now;
  send(now);
}

bool EStopStation::requestRelease(double now)
{
  const State s = state();
  if (s != State::kLatched || release_outstanding_ || (engaged_here_ && now - last_engage_ < release_guard_))
    return false;
  releasing_ = release_outstanding_ = true;
  release_asked_at_ = now;
  ++release_generation_;
  error_.clear();
  if (request_release_)
    request_release_(release_generation_);
  return true;
}

void EStopStation::releaseDone(std::uint64_t generation, bool ok, const std::string& message)
{
  // An answer after its timeout (or one nobody asked for) is dropped: the release
  // awaited now, if any, is another one.
  if (!release_outstanding_ || generation != release_generation_)
    return;
  release_outstanding_ = false;
  if (!releasing_)
  {
    // An engage came since: a refused release left the bridge engaged, which is the
    // confirmation; a granted one released it, and the re-sending engages it again.
    if (!ok && bridge_engaged_ && engaged_here_)
      confirmed_ = true;
    return;
  }
  releasing_ = false;
  if (!ok)
  {
    error_ = message.empty() ? std::string("the bridge refused the release") : message;
    return;
  }
  // The bridge released: its e_stop_state will say false in a moment, and a later
  // true (another source engaging) latches again.
  engaged_here_ = confirmed_ = bridge_engaged_ = timed_out_ = false;
  error_.clear();
}

void EStopStation::bridgeState(bool engaged)
{
  bridge_engaged_ = engaged;
  if (engaged)
  {
    if (engaged_here_)
      confirmed_ = true;
    timed_out_ = false;
    return;
  }
  // A false while waiting for the confirmation is the state from before the press;
  // after a confirmed true it is a release (by this station's ~release or another's).
  if (engaged_here_ && confirmed_ && !releasing_)
    engaged_here_ = confirmed_ = false;
  if (state() == State::kReady)
    error_.clear();  // released after all (a late answer's release, or another station)
}

void EStopStation::tick(double now)
{
  if (release_outstanding_ && now - release_asked_at_ >= release_timeout_ - 1e-9)
    releaseTimedOut();
  if (!engaged_here_ || confirmed_ || releasing_)
    return;
  if (now - last_sent_ >= resend_period_ - 1e-9)
    send(now);
  if (now - engaged_at_ >= confirm_timeout_ - 1e-9)
    timed_out_ = true;
}

EStopStation::State EStopStation::state() const
{
  if (releasing_)
    return State::kReleasing;
  if (engaged_here_ && !confirmed_)
    return timed_out_ ? State::kNotConfirmed : State::kEngaging;
  if (engaged_here_ || bridge_engaged_)
    return State::kLatched;
  return State::kReady;
}

void EStopStation::releaseTimedOut()
{
  // The bridge took the call and never answered (or the call hangs on its way):
  // refused as far as this station knows, and still latched. If the bridge does
  // release later, its e_stop_state says so, and that is followed.
  release_outstanding_ = false;
  if (!releasing_)
    return;  // an engage came since: it re-sends until the bridge confirms
  releasing_ = false;
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%g", release_timeout_);
  error_ = "no answer from " + release_name_ + " within " + seconds + " s";
}

void EStopStation::send(double now)
{
  last_sent_ = now;
  if (send_engage_)
    send_engage_();
}

}  // namespace gui
}  // namespace servosila_engineer
