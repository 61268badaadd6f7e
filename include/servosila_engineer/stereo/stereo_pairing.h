// Pairing of two free-running streams (a stereo pair's left and right frames, or an image
// and its camera_info) by their capture stamps, with a hard limit on the skew. ROS-free.
//
// Contract (all stamps and durations in seconds, as doubles):
//  - Each frame is given with its capture stamp. Within one side, stamps are expected
//    to increase; a frame arriving out of order is still used while nothing newer on its
//    side has been settled (paired or dropped), else it is dropped as late.
//  - A left frame l and a right frame r are paired only if |t_r - t_l| <= max_skew, and
//    only as mutual nearest neighbours: r is the nearest right frame to l and l the
//    nearest left frame to r (a tie goes to the earlier frame; stamps within 1 us are
//    equal, as a double of today's epoch resolves about 0.24 us). Every frame is used at
//    most once. A frame that cannot be paired is dropped and counted with its reason.
//  - Memory is bounded: a frame waits at most until the other side's stream has passed
//    it by more than max_skew (then no frame of the other side can still pair with it),
//    and at most max_queue frames wait per side (the oldest is dropped beyond that, e.g.
//    while the other side is stalled).
//  - Latency: a pair is emitted as soon as no frame still to come can change it: when
//    the stamps are equal, when the next frame of the earlier side has arrived, when the
//    other side has passed the earlier frame by more than max_skew, or (with
//    use_frame_period) when the earlier side's shortest stamp interval seen so far says
//    its next frame cannot be nearer. For a 30 fps pair skewed by up to half a frame, a
//    pair is so emitted when its second frame arrives.
//  - A stamp more than kClockStep older than what its side has settled means the clock
//    stepped back (NTP, a manual set): the pairing starts again (the frames waiting are
//    dropped as late, and counted as a clock step), so it does not refuse every frame
//    until the clock has caught up.
//  - Not thread-safe: the caller serialises the calls.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <utility>
#include <vector>

namespace servosila_engineer
{
namespace stereo
{
enum class Side : std::uint8_t
{
  kLeft = 0,
  kRight = 1
};

/// Why a frame was dropped.
enum class DropReason : std::uint8_t
{
  kNoPartner = 0,    ///< no frame of the other side within max_skew
  kNearerFrame = 1,  ///< its only candidate was nearer to another frame of its own side
  kLate = 2,         ///< arrived after a newer frame of its side had been settled, or a non-finite stamp
  kQueueFull = 3,    ///< more than max_queue frames waited on its side
};
constexpr std::size_t kDropReasons = 4;
constexpr double kClockStep = 1.0;  ///< s: a stamp this much older than its side's settled ones restarts the pairing

struct PairingOptions
{
  double max_skew = 0.02;        ///< s, >= 0: the largest |t_right - t_left| of a pair; 0: equal stamps (within 1 us)
  std::size_t max_queue = 5;     ///< frames, >= 1: the most that wait on one side
  bool use_frame_period = true;  ///< emit early by the shortest stamp interval seen (see above)
};

/// Cumulative statistics of the pairs used and the frames dropped.
struct PairingStats
{
  std::uint64_t pairs = 0;
  double sum_abs_skew = 0.0;                                         ///< s, over the pairs used
  double max_abs_skew = 0.0;                                         ///< s
  double last_skew = 0.0;                                            ///< s, t_right - t_left of the last pair
  std::array<std::array<std::uint64_t, kDropReasons>, 2> dropped{};  ///< [side][reason]
  std::uint64_t clock_steps = 0;                                     ///< restarts after the clock stepped back

  double meanAbsSkew() const { return pairs > 0 ? sum_abs_skew / static_cast<double>(pairs) : 0.0; }
  std::uint64_t droppedBy(DropReason reason) const;  ///< both sides
  std::uint64_t droppedOn(Side side) const;          ///< all reasons
  std::uint64_t droppedTotal() const;
};

/// The pairing on stamps and caller-chosen ids; StampPairer below carries the payloads.
class StampPairing
{
public:
  struct Match
  {
    std::uint64_t left_id, right_id;
    double left_stamp, right_stamp;  ///< s
  };
  struct Drop
  {
    Side side;
    std::uint64_t id;
    DropReason reason;
  };
  struct Events
  {
    std::vector<Match> matches;  ///< in stamp order
    std::vector<Drop> drops;
  };

  /// Throws std::invalid_argument for a negative or non-finite max_skew or a zero max_queue.
  explicit StampPairing(const PairingOptions& options = PairingOptions());

  /// Adds a frame; appends to *events what it (and the frames it made decidable) settled.
  void add(Side side, double stamp, std::uint64_t id, Events* events);
  /// Forgets the waiting frames (not counted as drops) and the stream history; keeps the statistics.
  void clear();
  std::size_t queued(Side side) const { return queue_[index(side)].size(); }
  const PairingStats& stats() const { return stats_; }
  const PairingOptions& options() const { return options_; }

private:
  struct Frame
  {
    double stamp;
    std::uint64_t id;
  };
  static std::size_t index(Side side) { return static_cast<std::size_t>(side); }
  void settle(Events* events);
  bool settleFronts(Events* events);
  void expireAlone(Events* events);
  void match(Events* events);
  void drop(std::size_t side, DropReason reason, Events* events);
  void restart(Events* events);  ///< after a clock step: drops what waits, forgets what was settled
  double minInterval(std::size_t side) const;

  PairingOptions options_;
  std::array<std::deque<Frame>, 2> queue_;
  std::array<double, 2> newest_;                 ///< s, the newest stamp seen per side
  std::array<double, 2> settled_;                ///< s, the newest stamp settled per side
  std::array<std::deque<double>, 2> intervals_;  ///< s, the last stamp intervals per side
  PairingStats stats_;
};

/// StampPairing with payloads: addLeft/addRight return the pairs they completed, oldest first.
template <typename L, typename R>
class StampPairer
{
public:
  struct Pair
  {
    L left;
    R right;
    double left_stamp, right_stamp;  ///< s
    double skew() const { return right_stamp - left_stamp; }
  };

  explicit StampPairer(const PairingOptions& options = PairingOptions()) : core_(options) {}

  std::vector<Pair> addLeft(double stamp, L item) { return add(Side::kLeft, stamp, &left_, std::move(item)); }
  std::vector<Pair> addRight(double stamp, R item) { return add(Side::kRight, stamp, &right_, std::move(item)); }
  void clear()
  {
    core_.clear();
    left_.clear();
    right_.clear();
  }
  std::size_t queued(Side side) const { return core_.queued(side); }
  const PairingStats& stats() const { return core_.stats(); }
  const PairingOptions& options() const { return core_.options(); }

private:
  template <typename T>
  static T take(std::deque<std::pair<std::uint64_t, T>>* items, std::uint64_t id)
  {
    for (auto it = items->begin(); it != items->end(); ++it)
      if (it->first == id)
      {
        T item = std::move(it->second);
        items->erase(it);
        return item;
      }
    return T();  // not reached: every id the core names is held here
  }

  template <typename T>
  std::vector<Pair> add(Side side, double stamp, std::deque<std::pair<std::uint64_t, T>>* items, T item)
  {
    const std::uint64_t id = next_id_++;
    items->emplace_back(id, std::move(item));
    StampPairing::Events events;
    core_.add(side, stamp, id, &events);
    for (const auto& d : events.drops)
    {
      if (d.side == Side::kLeft)
        take(&left_, d.id);
      else
        take(&right_, d.id);
    }
    std::vector<Pair> pairs;
    pairs.reserve(events.matches.size());
    for (const auto& m : events.matches)
      pairs.push_back(Pair{take(&left_, m.left_id), take(&right_, m.right_id), m.left_stamp, m.right_stamp});
    return pairs;
  }

  StampPairing core_;
  std::deque<std::pair<std::uint64_t, L>> left_;
  std::deque<std::pair<std::uint64_t, R>> right_;
  std::uint64_t next_id_ = 0;
};

}  // namespace stereo
}  // namespace servosila_engineer
