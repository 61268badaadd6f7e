#include "servosila_engineer/stereo/stereo_pairing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace servosila_engineer
{
namespace stereo
{
namespace
{
// Stamps closer than this are equal (ties): a ROS stamp of today's epoch as a double
// resolves about 0.24 us, so rounding, not the cameras, would decide closer ones.
constexpr double kTie = 1e-6;
// How many stamp intervals per side the frame period estimate looks back on.
constexpr std::size_t kIntervals = 16;
constexpr double kNever = -std::numeric_limits<double>::infinity();
}  // namespace

std::uint64_t PairingStats::droppedBy(DropReason reason) const
{
  const auto r = static_cast<std::size_t>(reason);
  return dropped[0][r] + dropped[1][r];
}

std::uint64_t PairingStats::droppedOn(Side side) const
{
  std::uint64_t n = 0;
  for (auto d : dropped[static_cast<std::size_t>(side)])
    n += d;
  return n;
}

std::uint64_t PairingStats::droppedTotal() const
{
  return droppedOn(Side::kLeft) + droppedOn(Side::kRight);
}

StampPairing::StampPairing(const PairingOptions& options) : options_(options)
{
  if (!std::isfinite(options.max_skew) || options.max_skew < 0.0)
    throw std::invalid_argument("stereo pairing: max_skew must be a finite number of seconds >= 0");
  if (options.max_queue < 1)
    throw std::invalid_argument("stereo pairing: max_queue must be >= 1");
  clear();
}

void StampPairing::clear()
{
  for (std::size_t s = 0; s < 2; ++s)
  {
    queue_[s].clear();
    intervals_[s].clear();
    newest_[s] = kNever;
    settled_[s] = kNever;
  }
}

void StampPairing::add(Side side, double stamp, std::uint64_t id, Events* events)
{
  const std::size_t s = index(side);
  if (std::isfinite(stamp) && settled_[s] > kNever && stamp < settled_[s] - kClockStep)
    restart(events);
  if (!std::isfinite(stamp) || stamp <= settled_[s])
  {
    // Too late to be decided fairly: what it could have paired with is settled already.
    ++stats_.dropped[s][static_cast<std::size_t>(DropReason::kLate)];
    events->drops.push_back(Drop{side, id, DropReason::kLate});
    return;
  }
  if (stamp > newest_[s])
  {
    if (newest_[s] > kNever)
    {
      intervals_[s].push_back(stamp - newest_[s]);
      if (intervals_[s].size() > kIntervals)
        intervals_[s].pop_front();
    }
    newest_[s] = stamp;
  }
  auto& q = queue_[s];
  // Sorted by stamp, equal stamps in arrival order: tolerates a mild reordering.
  const auto at = std::upper_bound(q.begin(), q.end(), stamp, [](double t, const Frame& f) { return t < f.stamp; });
  q.insert(at, Frame{stamp, id});
  if (q.size() > options_.max_queue)
    drop(s, DropReason::kQueueFull, events);
  settle(events);
}

void StampPairing::settle(Events* events)
{
  while (!queue_[0].empty() && !queue_[1].empty())
    if (!settleFronts(events))
      return;
  expireAlone(events);
}

// Decides the oldest frame of both sides if nothing still to come can change the
// decision; returns whether it settled something.
bool StampPairing::settleFronts(Events* events)
{
  const std::size_t a = queue_[1].front().stamp < queue_[0].front().stamp ? 1 : 0;  // the earlier
  const std::size_t b = 1 - a;
  const double ta = queue_[a].front().stamp;
  const double tb = queue_[b].front().stamp;
  const double d = tb - ta;  // >= 0
  if (d > options_.max_skew)
  {
    // Every later frame of b is later still: nothing can pair with a.
    drop(a, DropReason::kNoPartner, events);
    return true;
  }
  // b is a's nearest frame on the other side (the older ones are settled); a is b's
  // nearest unless a's next frame is nearer to b.
  if (d <= kTie)
  {
    match(events);
    return true;
  }
  if (queue_[a].size() >= 2)
  {
    const double next = std::fabs(queue_[a][1].stamp - tb);
    if (next < d - kTie)
      drop(a, DropReason::kNearerFrame, events);
    else
      match(events);
    return true;
  }
  const double period = minInterval(a);
  const bool next_cannot_be_nearer = options_.use_frame_period && period > 0.0 && ta + period - tb >= d - kTie;
  const bool waited_enough = newest_[b] - ta > options_.max_skew;
  if (next_cannot_be_nearer || waited_enough)
  {
    match(events);
    return true;
  }
  return false;
}

// One side has nothing waiting: the other side's frames that its stream has passed by
// more than max_skew can never pair.
void StampPairing::expireAlone(Events* events)
{
  for (std::size_t s = 0; s < 2; ++s)
  {
    const std::size_t o = 1 - s;
    while (queue_[o].empty() && !queue_[s].empty() && newest_[o] - queue_[s].front().stamp > options_.max_skew)
      drop(s, DropReason::kNoPartner, events);
  }
}

void StampPairing::match(Events* events)
{
  const Frame l = queue_[0].front();
  const Frame r = queue_[1].front();
  queue_[0].pop_front();
  queue_[1].pop_front();
  settled_[0] = std::max(settled_[0], l.stamp);
  settled_[1] = std::max(settled_[1], r.stamp);
  const double skew = r.stamp - l.stamp;
  ++stats_.pairs;
  stats_.sum_abs_skew += std::fabs(skew);
  stats_.max_abs_skew = std::max(stats_.max_abs_skew, std::fabs(skew));
  stats_.last_skew = skew;
  events->matches.push_back(Match{l.id, r.id, l.stamp, r.stamp});
}

void StampPairing::drop(std::size_t side, DropReason reason, Events* events)
{
  const Frame f = queue_[side].front();
  queue_[side].pop_front();
  settled_[side] = std::max(settled_[side], f.stamp);
  ++stats_.dropped[side][static_cast<std::size_t>(reason)];
  events->drops.push_back(Drop{static_cast<Side>(side), f.id, reason});
}

void StampPairing::restart(Events* events)
{
  for (std::size_t s = 0; s < 2; ++s)
    while (!queue_[s].empty())
      drop(s, DropReason::kLate, events);
  clear();
  ++stats_.clock_steps;
}

double StampPairing::minInterval(std::size_t side) const
{
  // The shortest interval, not the mean: a frame lost upstream lengthens one interval,
  // and a period overestimated would pair too early.
  double m = 0.0;
  for (double i : intervals_[side])
    if (i > 0.0 && (m == 0.0 || i < m))
      m = i;
  return m;
}

}  // namespace stereo
}  // namespace servosila_engineer
