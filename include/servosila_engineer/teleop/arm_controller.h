// The rest of the robot without ROS: the arm's joints, the flippers, the gripper and
// the headlight in ROS units, each command with its own watchdog, the joint limits
// from telemetry, the e-stop, and the one rule that puts drive and arm commands into
// one control packet. Times are plain seconds on a monotonic clock chosen by the
// caller. Not thread-safe; the ROS adapter holds a mutex around it.
//
// What the packet can say (../shared/spec/servosila.md, the lab's client code):
//  - AXIS[0] / AXIS[1] drive the tracks (turn / forward), or, with BUTTON[9] = 1, the
//    waist / shoulder;
//  - AXIS[4] moves the elbow (and the neck with it), or the neck alone with BUTTON[10];
//  - AXIS[5] = 1 raises the flippers, BUTTON[5] lowers them (no speed: on or off);
//  - BUTTON[0] opens and BUTTON[3] closes the gripper;
//  - BUTTON[1] is the headlight's switch, sent as a one-packet pulse: each pulse
//    toggles the light, whose state the telemetry does not report.
//
// The arbitration rule: the tracks come first. While the drive command is not a stop,
// a packet is a drive-mode packet (BUTTON[9] = BUTTON[10] = 0) and waist, shoulder and
// the neck alone are held (their commands wait, with their watchdogs running); once
// the drive command is a stop, they move. The elbow, the flippers, the gripper and the
// headlight use axes and buttons of their own and move in either mode. The elbow takes
// AXIS[4] before the neck alone (the neck then follows the elbow, as on the robot).
// Between a packet that drove the tracks and one with BUTTON[9] or BUTTON[10] there is
// always one with the drive axes at zero and neither button.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "servosila_engineer/protocol/packets.h"

namespace servosila_engineer
{
namespace teleop
{
/// The joints joint_velocity_cmd and joint_states name, in this order.
enum class Joint
{
  kWaist = 0,
  kShoulder,
  kElbow,
  kNeck,
  kFlippers,
};
constexpr std::size_t kNumJoints = 5;
const char* jointName(Joint j);
/// False for any other name.
bool jointFromName(const std::string& name, Joint* j);

/// A joint's encoder: the lab's range of counts and the angles at its two ends
/// (linear in between, about 182 counts per degree).
struct JointRange
{
  std::uint8_t device_id = 0;
  double count_min = 0.0, count_max = 1.0;    ///< counts, count_min < count_max
  double deg_at_min = 0.0, deg_at_max = 1.0;  ///< degrees at count_min and count_max, different
};

/// Radians at an encoder reading.
double radOf(const JointRange& r, double counts);
/// The joint's range in radians, ordered (lo < hi).
double radLo(const JointRange& r);
double radHi(const JointRange& r);

struct JointConfig
{
  JointRange range;
  /// Axis units per rad/s (waist, shoulder, elbow, neck; the axis saturates at
  /// +-32767). For the flippers: the smallest |rad/s| that switches them on.
  double units_per_rad_s = 57000.0;
  /// The sign between a positive velocity (the joint's angle growing, as
  /// joint_states reports it) and the axis value; the flippers: true = a positive
  /// velocity is BUTTON[5], false = AXIS[5] = 1.
  bool invert = true;
  double margin_deg = 3.0;  ///< no motion toward an end once within this of it
};

struct ArmConfig
{
  std::array<JointConfig, kNumJoints> joints;  ///< by Joint
  double cmd_timeout = 0.5;                    ///< s: each joint's and the gripper's watchdog, > 0
  /// s: a joint whose last position reading is older than this (or that has none)
  /// does not move; > 0. The bridge's default is its ~link_timeout.
  double position_timeout = 2.5;
  /// rad/s: how fast the flippers really move when switched on (they have no speed
  /// in the packet). Their limit look-ahead uses it, not the commanded rad/s. > 0.
  /// mock_robot: 6000 counts/s over the lab's 195.8 counts per degree = 0.535 rad/s.
  double flipper_speed = 0.535;
};

/// The lab's ranges and device ids, with the defaults that match mock_robot (whose
/// joints move at 6000 counts/s at full stick, counts growing with a negative axis).
ArmConfig defaultArmConfig();
/// Empty if valid, else the first bad field and why.
std::string validate(const ArmConfig& config);

/// Why a command did not move anything (for the caller's log and diagnostics).
enum class Refusal
{
  kNone = 0,
  kUnknownJoint,
  kNonFinite,
  kEStop,
};

/// Why a joint does not move although it is commanded (Status::stopped).
enum class JointStop
{
  kNone = 0,
  kAtLimit,        ///< motion toward an end within the margin refused
  kNoPosition,     ///< no position reading yet (or its device id never appears)
  kStalePosition,  ///< the last reading is older than position_timeout
};
const char* jointStopText(JointStop s);

/// One joint of the motion a packet will command, for a MotionGuard: its reading, the
/// speed the robot will move it at (the neck's as the elbow drags it; the flippers'
/// real speed), the reading's age and the interval until the next (as the limit
/// look-ahead takes them).
struct GuardSample
{
  double position = 0.0;  ///< rad
  double velocity = 0.0;  ///< rad/s
  double age = 0.0;       ///< s
  double interval = 1.0;  ///< s
};
/// What a guard says of a motion: the share of every joint's speed it allows, and why
/// less than all ("" at 1).
struct GuardResult
{
  double scale = 1.0;
  std::string reason;
};
/// The bridge's collision check (kinematics::CollisionGuard), by Joint.
using MotionGuard = std::function<GuardResult(const std::array<GuardSample, kNumJoints>&)>;

class ArmController
{
public:
  explicit ArmController(const ArmConfig& config);

  /// A joint's velocity (rad/s, positive = its angle growing) at time now. A
  /// non-finite value stops that joint; an unknown name changes nothing; during an
  /// e-stop the command is ignored. Each is a Refusal.
  Refusal setJointVelocity(const std::string& name, double rad_s, double now);
  /// The gripper: 1 opens, -1 closes, 0 stops (watchdog as the joints').
  Refusal setGripper(int direction, double now);
  /// The headlight wanted on or off; pulses follow until the tracked state agrees.
  void setHeadlight(bool on);

  /// Telemetry: a joint's encoder reading at time now, for the limits. A joint
  /// moves only while its reading is fresh (younger than position_timeout; the
  /// elbow also needs the neck's, which it carries). A joint moving toward an end
  /// stops when, at its speed (commanded; the flippers' real flipper_speed), it would
  /// be within the margin by the next reading: the time since the last reading plus
  /// one telemetry interval (as measured; 1 s until two readings came, at most 2 s).
  /// The elbow also stops where the neck, which moves with it count for count, would
  /// pass its margin.
  void setPosition(Joint j, double counts, double now);

  /// Watchdogs at time now: the commands older than cmd_timeout become stops.
  /// Returns the names of those that timed out just now.
  std::vector<std::string> checkTimeouts(double now);

  /// The earliest time a watchdog will fire (+inf when no command is active).
  double nextDeadline() const;
  /// The earliest time a commanded joint's position reading goes stale (+inf when none
  /// will): the caller sends the stop then.
  double freshnessDeadline(double now) const;

  /// E-stop: while engaged every packet is all zero and commands are refused. Both
  /// drop every pending command; release() does not restore any.
  void engage();
  void release();
  bool engaged() const { return estop_; }
  /// Drops every pending joint and gripper command (a change of the commanding
  /// source, a lost link): only a new command moves anything again.
  void clearCommands();

  /// The packet to send: the drive packet's axes (BUTTON[9] and BUTTON[10] must be 0
  /// in it) merged with the arm's commands by the rule above. All zero while
  /// engaged. now: for the freshness of the position readings.
  protocol::ControlPacket compose(const protocol::ControlPacket& drive, double now) const;
  /// The packet composed from drive went out: a headlight pulse in it counts.
  void sent(const protocol::ControlPacket& packet);

  bool headlightOn() const { return light_on_; }  ///< tracked from the pulses sent
  bool headlightWanted() const { return light_wanted_; }
  std::uint64_t headlightPulses() const { return pulses_; }

  /// Every joint motion compose() puts in a packet is first put to the guard, which
  /// may slow it (waist, shoulder, elbow, neck by one scale) or stop it (the flippers,
  /// which have no speed, stop only at 0). While any joint moves, every joint's reading
  /// must be fresh: the guard needs the whole posture, or nothing moves.
  void setMotionGuard(MotionGuard guard) { guard_ = std::move(guard); }

  /// Joints stopped at a limit in the last compose(), and those held by the drive.
  struct Status
  {
    std::array<double, kNumJoints> command{};       ///< rad/s in force (0 after a timeout)
    std::array<bool, kNumJoints> at_limit{};        ///< motion toward an end refused
    std::array<JointStop, kNumJoints> stopped{};    ///< why a commanded joint does not move
    std::array<double, kNumJoints> position_age{};  ///< s since the last reading (-1: none)
    std::array<bool, kNumJoints> held{};            ///< waiting for the drive to stop
    std::array<bool, kNumJoints> have_position{};
    std::array<double, kNumJoints> position{};  ///< rad, from telemetry
    int gripper = 0;
    GuardResult guard;  ///< the guard's word on the motion (scale 1 and "" when none)
  };
  Status status(const protocol::ControlPacket& drive, double now) const;

  const ArmConfig& config() const { return config_; }

private:
  struct Command
  {
    double value = 0.0;
    double time = 0.0;
    bool active = false;  // false: stopped (no command yet, timed out, e-stop)
  };
  double effective(Joint j, double now, JointStop* why) const;
  JointStop freshness(Joint j, double now) const;
  bool wouldPassMargin(Joint j, double rad_s, double now) const;
  /// s from a reading to the next: the measured interval (at most 2 s), 1 s before two.
  double readingInterval(Joint j) const;
  /// rad of neck per rad of elbow while AXIS[4] moves both (count for count).
  double neckPerElbow() const;
  /// The speeds by Joint that the packet will move at (arm_mode_free: waist,
  /// shoulder and the neck alone may move) put to the guard; scaled in place.
  void guardMotion(std::array<double, kNumJoints>* v, bool arm_mode_free, double now) const;

  ArmConfig config_;
  std::array<Command, kNumJoints> joints_{};
  Command gripper_;
  std::array<bool, kNumJoints> have_position_{};
  std::array<double, kNumJoints> position_{};  // counts
  std::array<double, kNumJoints> position_time_{};
  std::array<double, kNumJoints> interval_{};  // s between readings, 0: not measured
  bool estop_ = false;
  bool light_on_ = false, light_wanted_ = false;
  bool pulse_sent_last_ = false;  // a pulse is one packet, then at least one without
  std::uint64_t pulses_ = 0;
  protocol::ControlPacket last_sent_;
  MotionGuard guard_;
  mutable GuardResult guard_result_;  ///< of the last compose()
};

/// A drive-mode packet that moves the tracks: AXIS[0] or AXIS[1] non-zero with
/// BUTTON[9] = BUTTON[10] = 0.
bool drivesTracks(const protocol::ControlPacket& p);
/// The mixing the rule forbids, judged from two consecutive packets: the drive axes
/// with BUTTON[10] set (a Twist that would move the neck), or BUTTON[9] or
/// BUTTON[10] right after a packet that drove the tracks (a mode switch without a
/// stop between).
bool mixesModes(const protocol::ControlPacket& previous, const protocol::ControlPacket& packet);

}  // namespace teleop
}  // namespace servosila_engineer
