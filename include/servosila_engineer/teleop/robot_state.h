// What the bridge makes of the robot's telemetry and of its own sends, without ROS:
// the joint states (the arm in radians, the tracks' sprocket angles), the send
// schedule, and which packets move the tracks for dead reckoning. Times are plain
// seconds on a monotonic clock chosen by the caller. Not thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "servosila_engineer/protocol/packets.h"
#include "servosila_engineer/teleop/arm_controller.h"

namespace servosila_engineer
{
namespace teleop
{
/// The tracks as telemetry reports them.
struct TrackConfig
{
  std::uint8_t right_id = 8;          ///< device id of the right track (the lab's)
  std::uint8_t left_id = 9;           ///< device id of the left track
  double sprocket_radius = 0.1;       ///< m: the wheel angle = travel / radius, > 0
  double travel_per_count = 0.001;    ///< m of track per position count (mock_robot: mm), > 0
  double linear_scale = 72021.73913;  ///< API units per m/s: a track's reported speed, > 0
};

/// Empty if valid, else the first bad field and why.
std::string validate(const TrackConfig& config);

/// One joint_states sample: names, positions (rad) and velocities (rad/s).
struct JointSample
{
  std::vector<std::string> name;
  std::vector<double> position, velocity;
};

/// A joint's encoder reading in a telemetry packet (for ArmController::setPosition).
struct JointReading
{
  Joint joint;
  double counts;
};

/// Telemetry -> joint states:
///  - each joint whose device id (ArmConfig) is in the packet, in radians (the lab's
///    linear ranges), its velocity from successive readings over the packets' tick
///    (ms; 0 until two readings came or when the tick does not advance);
///  - each track: its sprocket angle from its travel (position counts wrap at 2^32:
///    the signed difference of successive readings counts), its velocity from the
///    reported speed. Joints and tracks missing from a packet are left out of it.
class JointStateTracker
{
public:
  JointStateTracker(const ArmConfig& arm, const TrackConfig& tracks) : arm_(arm), tracks_(tracks) {}

  /// One packet; *readings (if given) receives the joints' raw readings.
  JointSample update(const protocol::TelemetryPacket& tel, std::vector<JointReading>* readings);

  static constexpr const char* kRightTrack = "right_track_wheel";
  static constexpr const char* kLeftTrack = "left_track_wheel";

private:
  struct Track
  {
    bool have = false;
    std::uint32_t last = 0;
    double travel = 0.0;  // m since the first telemetry
  };
  void addTracks(const protocol::TelemetryPacket& tel, JointSample* out);

  ArmConfig arm_;
  TrackConfig tracks_;
  Track right_, left_;
  bool have_last_ = false;
  std::uint64_t last_tick_ = 0;
  std::array<double, kNumJoints> last_rad_{};
};

/// When the next packet goes out (besides the ones a change sends at once):
///  - a fixed schedule at the rate, so that wake-up latency does not accumulate;
///  - after a stall (more than a period behind) it restarts from now, no burst;
///  - a packet sent at once (a changed command, a stop) moves the next slot to one
///    period after it.
class SendSchedule
{
public:
  explicit SendSchedule(double period) : period_(period) {}
  void start(double now) { next_ = now; }
  bool due(double now) const { return now >= next_; }
  /// A packet went out because it was due.
  void sentOnSchedule(double now);
  /// A packet went out at once.
  void sentNow(double now) { next_ = now + period_; }
  double next() const { return next_; }
  double period() const { return period_; }

private:
  double period_;
  double next_ = 0.0;
};

/// Telemetry in the robot's order, not the link's (issue 30): a datagram whose tick
/// (ms since the robot started) is not newer than the last one taken was reordered or
/// duplicated on the way, and taking it would make older joint positions fresh again:
/// it is refused and counted. A tick more than `restart_step` ms back is the robot (or
/// mock_robot) restarted, its tick from 0 again: taken, and counted as a restart.
class TelemetryOrder
{
public:
  enum class Verdict
  {
    kTaken,    ///< newer than the last, or the first
    kRestart,  ///< far back: a restarted robot, taken
    kRefused,  ///< not newer, and not far back: reordered or repeated, dropped
  };
  explicit TelemetryOrder(std::uint64_t restart_step_ms = 3000) : restart_step_(restart_step_ms) {}
  Verdict offer(std::uint64_t tick);
  std::uint64_t refused() const { return refused_; }
  std::uint64_t restarts() const { return restarts_; }
  /// The tick of the last packet taken (valid once one was).
  std::uint64_t last() const { return last_; }

private:
  std::uint64_t restart_step_;
  bool have_ = false;
  std::uint64_t last_ = 0, refused_ = 0, restarts_ = 0;
};

/// Whether a packet that went out moves the tracks (a drive-mode packet: dead reckoning
/// integrates the commanded speeds only then; in arm mode and in an e-stop's all-zero
/// packets the tracks stand).
inline bool tracksFollow(const protocol::ControlPacket& sent)
{
  return sent.buttons[9] == 0 && sent.buttons[10] == 0;
}

}  // namespace teleop
}  // namespace servosila_engineer
