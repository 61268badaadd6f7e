// Which command source owns the robot, with twist_mux's semantics and its config
// format (ros-teleop/twist_mux: `topics` and `locks`), without ROS. Times are plain
// seconds on a monotonic clock chosen by the caller. Not thread-safe; the bridge holds
// a mutex around it.
//
// The rule:
//  - a source is active while its last message (on any of its topics: the Twist, its
//    joint commands, its gripper) is at most `timeout` old; timeout 0 never expires,
//    as in twist_mux;
//  - a lock is engaged while its last Bool was true, or, with timeout > 0, while it
//    has not been heard for longer than timeout (never heard counts: a lock with a
//    timeout starts engaged, as in twist_mux);
//  - an engaged lock silences every source of a lower priority (twist_mux: "all the
//    topics with priority lower than it will be stopped");
//  - the owner is the active, unsilenced source of the highest priority (on a tie the
//    one listed first). Only the owner's messages pass; the others are dropped and
//    counted, never mixed in;
//  - after holdAll() (the e-stop's release) each topic of each source (its Twist, its
//    joint commands, its gripper: a Channel) whose last message was not a stop passes
//    again only once that topic has stopped since: a stop (an all-zero message) on it,
//    or that topic silent for the source's timeout. A stop on one topic never releases
//    another (the pad's zero gripper command every cycle does not release its stick;
//    grasp_executor's zero gripper on ~cancel does not release move_base's cmd_vel), so
//    a release never restarts a command that kept streaming through the e-stop (ISO
//    13850: a reset does not restart motion). Activity counts while held, so the
//    owner after a release is the right one.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace teleop
{
struct MuxSource
{
  std::string name;
  std::string topic;          ///< geometry_msgs/Twist
  double timeout = 0.5;       ///< s, >= 0 (0: never expires)
  int priority = 0;           ///< 0..255
  std::string joint_topic;    ///< sensor_msgs/JointState joint velocities ("" none)
  std::string gripper_topic;  ///< std_msgs/Int8 ("" none)
};

struct MuxLock
{
  std::string name;
  std::string topic;     ///< std_msgs/Bool: true locks
  double timeout = 0.0;  ///< s, >= 0 (0: only the last value counts)
  int priority = 0;      ///< 0..255
};

struct MuxConfig
{
  std::vector<MuxSource> sources;
  std::vector<MuxLock> locks;
};

/// The name active_source says when no source owns the robot (reserved).
extern const char* const kNoSource;

/// Empty if valid, else the first bad entry and why ("topics[1] (gui): timeout -1
/// must be >= 0"): a missing name or topic, a duplicate name or topic, a negative
/// or non-finite timeout, a priority outside 0..255, no source at all.
std::string validate(const MuxConfig& config);

/// A source's topics: the hold after a release is kept for each one apart.
enum class Channel : std::size_t
{
  kTwist = 0,    ///< MuxSource::topic
  kJoints = 1,   ///< MuxSource::joint_topic
  kGripper = 2,  ///< MuxSource::gripper_topic
};
constexpr std::size_t kChannels = 3;

class CommandMux
{
public:
  enum class Verdict
  {
    kAccepted,       ///< from the owner: apply it
    kLowerPriority,  ///< a higher source is active: dropped
    kLocked,         ///< an engaged lock silences this source: dropped
    kHeld,           ///< the owner, but held since holdAll(): dropped until it stops
  };

  explicit CommandMux(const MuxConfig& config);

  /// A message from source i (index into config().sources) on one of its topics at
  /// time now; stop: it asks for no motion (all zero). Records its activity whatever
  /// the verdict.
  Verdict offer(std::size_t source, Channel channel, double now, bool stop = false);
  /// The same on the source's Twist topic.
  Verdict offer(std::size_t source, double now, bool stop = false) { return offer(source, Channel::kTwist, now, stop); }
  /// A lock's Bool at time now.
  void setLock(std::size_t lock, bool locked, double now);

  /// The owning source's index at now, or -1.
  int owner(double now) const;
  /// Its name, or kNoSource.
  std::string ownerName(double now) const;
  /// The highest priority of the engaged locks at now, or -1.
  int lockPriority(double now) const;
  bool lockEngaged(std::size_t lock, double now) const;

  /// Holds every topic of every source whose last message on it was not a stop, until
  /// that topic sends a stop or is silent for the source's timeout (above).
  void holdAll();
  bool held(std::size_t source, Channel channel) const
  {
    return sources_[source].channels[static_cast<std::size_t>(channel)].held;
  }
  /// Any of the source's topics held.
  bool held(std::size_t source) const;

  /// The next time the owner can change by itself (a source or lock timing out), or
  /// +inf.
  double nextChange(double now) const;

  std::uint64_t accepted(std::size_t source) const { return sources_[source].accepted; }
  std::uint64_t dropped(std::size_t source) const { return sources_[source].dropped; }
  /// The owner's messages refused while it was held.
  std::uint64_t heldBack(std::size_t source) const { return sources_[source].held_back; }
  const MuxConfig& config() const { return config_; }

private:
  struct ChannelState
  {
    bool heard = false;
    bool held = false;
    bool last_was_stop = false;
    double last = 0.0;
  };
  struct SourceState
  {
    bool heard = false;  // on any topic: who owns the robot
    double last = 0.0;
    std::array<ChannelState, kChannels> channels;
    std::uint64_t accepted = 0, dropped = 0, held_back = 0;
  };
  struct LockState
  {
    bool heard = false;
    bool value = false;
    double last = 0.0;
  };
  bool active(std::size_t source, double now) const;

  MuxConfig config_;
  std::vector<SourceState> sources_;
  std::vector<LockState> locks_;
};

}  // namespace teleop
}  // namespace servosila_engineer
