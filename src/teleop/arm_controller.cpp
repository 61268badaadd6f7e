#include "servosila_engineer/teleop/arm_controller.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace servosila_engineer
{
namespace teleop
{
namespace
{
constexpr const char* kNames[kNumJoints] = {"waist", "shoulder", "elbow", "neck", "flippers"};
constexpr double kDegToRad = M_PI / 180.0;

std::size_t idx(Joint j)
{
  return static_cast<std::size_t>(j);
}

}  // namespace

const char* jointName(Joint j)
{
  return kNames[idx(j)];
}

const char* jointStopText(JointStop s)
{
  switch (s)
  {
    case JointStop::kAtLimit:
      return "at its limit";
    case JointStop::kNoPosition:
      return "no position reading";
    case JointStop::kStalePosition:
      return "stale position reading";
    case JointStop::kNone:
      break;
  }
  return "moving";
}

bool jointFromName(const std::string& name, Joint* j)
{
  for (std::size_t i = 0; i < kNumJoints; ++i)
  {
    if (name == kNames[i])
    {
      *j = static_cast<Joint>(i);
      return true;
    }
  }
  return false;
}

double radOf(const JointRange& r, double counts)
{
  const double f = (counts - r.count_min) / (r.count_max - r.count_min);
  return kDegToRad * (r.deg_at_min + f * (r.deg_at_max - r.deg_at_min));
}

double radLo(const JointRange& r)
{
  return kDegToRad * std::min(r.deg_at_min, r.deg_at_max);
}

double radHi(const JointRange& r)
{
  return kDegToRad * std::max(r.deg_at_min, r.deg_at_max);
}

ArmConfig defaultArmConfig()
{
  ArmConfig c;
  // device id, counts and degrees at both ends: the lab's calibration.
  const JointRange ranges[kNumJoints] = {{7, 1000, 65000, -214.2, 137.3},
                                         {6, 40500, 64400, -16.4, 114.2},
                                         {4, 23500, 63000, -216.9, 0.0},
                                         {5, 7900, 42000, 188.8, 0.0},
                                         {10, 1070, 64300, 230.0, -93.0}};
  for (std::size_t i = 0; i < kNumJoints; ++i)
  {
    JointConfig& j = c.joints[i];
    j.range = ranges[i];
    // mock_robot: counts grow with a negative axis. A positive velocity grows the
    // angle, so it is a negative axis where the angle grows with the counts.
    j.invert = ranges[i].deg_at_max > ranges[i].deg_at_min;
    // mock_robot: 6000 counts/s at full stick, about 10430 counts per rad.
    j.units_per_rad_s = 57000.0;
  }
  // The flippers: a threshold (they are on or off), and AXIS[5] = 1 grows the counts
  // in mock_robot, so a positive velocity is BUTTON[5] where the angle falls as the
  // counts grow (as it does in the lab's range).
  JointConfig& f = c.joints[idx(Joint::kFlippers)];
  f.units_per_rad_s = 0.01;
  f.invert = !(f.range.deg_at_max > f.range.deg_at_min);
  return c;
}

std::string validate(const ArmConfig& c)
{
  std::ostringstream s;
  if (!(std::isfinite(c.cmd_timeout) && c.cmd_timeout > 0.0))
  {
    s << "cmd_timeout = " << c.cmd_timeout << ": must be > 0";
    return s.str();
  }
  if (!(std::isfinite(c.position_timeout) && c.position_timeout > 0.0))
  {
    s << "position_timeout = " << c.position_timeout << ": must be > 0";
    return s.str();
  }
  if (!(std::isfinite(c.flipper_speed) && c.flipper_speed > 0.0))
  {
    s << "flipper_speed = " << c.flipper_speed << ": must be > 0";
    return s.str();
  }
  for (std::size_t i = 0; i < kNumJoints; ++i)
  {
    const JointConfig& j = c.joints[i];
    const JointRange& r = j.range;
    if (!(std::isfinite(r.count_min) && std::isfinite(r.count_max) && r.count_min < r.count_max))
      s << kNames[i] << ": count_min (" << r.count_min << ") must be below count_max (" << r.count_max << ")";
    else if (!(std::isfinite(r.deg_at_min) && std::isfinite(r.deg_at_max) && r.deg_at_min != r.deg_at_max))
      s << kNames[i] << ": deg_at_min and deg_at_max must be finite and differ";
    else if (!(std::isfinite(j.units_per_rad_s) && j.units_per_rad_s > 0.0))
      s << kNames[i] << ": units_per_rad_s = " << j.units_per_rad_s << ": must be > 0";
    else if (!(std::isfinite(j.margin_deg) && j.margin_deg >= 0.0 &&
               2.0 * j.margin_deg < std::fabs(r.deg_at_max - r.deg_at_min)))
      s << kNames[i] << ": margin_deg = " << j.margin_deg << ": must be >= 0 and below half the range";
    if (!s.str().empty())
      return s.str();
  }
  return std::string();
}

ArmController::ArmController(const ArmConfig& config) : config_(config) {}

Refusal ArmController::setJointVelocity(const std::string& name, double rad_s, double now)
{
  Joint j;
  if (!jointFromName(name, &j))
    return Refusal::kUnknownJoint;
  if (estop_)
    return Refusal::kEStop;
  Command& c = joints_[idx(j)];
  if (!std::isfinite(rad_s))
  {
    c = Command{};  // that joint stops
    return Refusal::kNonFinite;
  }
  c.value = rad_s;
  c.time = now;
  c.active = true;
  return Refusal::kNone;
}

Refusal ArmController::setGripper(int direction, double now)
{
  if (estop_)
    return Refusal::kEStop;
  gripper_.value = direction > 0 ? 1.0 : direction < 0 ? -1.0 : 0.0;
  gripper_.time = now;
  gripper_.active = true;
  return Refusal::kNone;
}

void ArmController::setHeadlight(bool on)
{
  light_wanted_ = on;
}

void ArmController::setPosition(Joint j, double counts, double now)
{
  const std::size_t i = idx(j);
  if (have_position_[i] && now > position_time_[i])
  {
    const double dt = std::min(2.0, now - position_time_[i]);
    interval_[i] = interval_[i] > 0.0 ? 0.7 * interval_[i] + 0.3 * dt : dt;
  }
  have_position_[i] = std::isfinite(counts);
  position_[i] = counts;
  position_time_[i] = now;
}

std::vector<std::string> ArmController::checkTimeouts(double now)
{
  std::vector<std::string> out;
  for (std::size_t i = 0; i < kNumJoints; ++i)
  {
    Command& c = joints_[i];
    if (c.active && now - c.time >= config_.cmd_timeout)
    {
      c = Command{};
      out.push_back(kNames[i]);
    }
  }
  if (gripper_.active && now - gripper_.time >= config_.cmd_timeout)
  {
    gripper_ = Command{};
    out.push_back("gripper");
  }
  return out;
}

double ArmController::nextDeadline() const
{
  double t = HUGE_VAL;
  for (const Command& c : joints_)
    if (c.active)
      t = std::min(t, c.time + config_.cmd_timeout);
  if (gripper_.active)
    t = std::min(t, gripper_.time + config_.cmd_timeout);
  return t;
}

double ArmController::freshnessDeadline(double now) const
{
  double t = HUGE_VAL;
  for (std::size_t i = 0; i < kNumJoints; ++i)
  {
    const double stale_at = position_time_[i] + config_.position_timeout;
    if (joints_[i].active && joints_[i].value != 0.0 && have_position_[i] && stale_at >= now)
      t = std::min(t, stale_at);
  }
  return t;
}

void ArmController::engage()
{
  estop_ = true;
  joints_ = {};
  gripper_ = Command{};
}

void ArmController::release()
{
  estop_ = false;
  clearCommands();
}

void ArmController::clearCommands()
{
  joints_ = {};
  gripper_ = Command{};
}

JointStop ArmController::freshness(Joint j, double now) const
{
  if (!have_position_[idx(j)])
    return JointStop::kNoPosition;
  if (now - position_time_[idx(j)] > config_.position_timeout)
    return JointStop::kStalePosition;
  return JointStop::kNone;
}

bool ArmController::wouldPassMargin(Joint j, double rad_s, double now) const
{
  if (!have_position_[idx(j)] || rad_s == 0.0)
    return false;
  const JointConfig& jc = config_.joints[idx(j)];
  // The flippers are on or off: they move at their own speed, whatever was asked.
  // The other joints move at most as fast as the saturated axis asks.
  if (j == Joint::kFlippers)
    rad_s = std::copysign(config_.flipper_speed, rad_s);
  else
    rad_s = std::copysign(std::min(std::fabs(rad_s), 32767.0 / jc.units_per_rad_s), rad_s);
  // Where it will be by the next reading, at that speed: it may have moved since the
  // last one was taken (age), and the next comes one interval after it.
  const double age = std::max(0.0, now - position_time_[idx(j)]);
  const double ahead = age + readingInterval(j);
  const double rad = radOf(jc.range, position_[idx(j)]) + rad_s * ahead;
  const double margin = jc.margin_deg * kDegToRad;
  return (rad_s > 0.0 && rad >= radHi(jc.range) - margin) || (rad_s < 0.0 && rad <= radLo(jc.range) + margin);
}

double ArmController::readingInterval(Joint j) const
{
  return interval_[idx(j)] > 0.0 ? std::min(2.0, interval_[idx(j)]) : 1.0;
}

double ArmController::neckPerElbow() const
{
  const JointRange& e = config_.joints[idx(Joint::kElbow)].range;
  const JointRange& n = config_.joints[idx(Joint::kNeck)].range;
  const double e_per_count = (e.deg_at_max - e.deg_at_min) / (e.count_max - e.count_min);
  const double n_per_count = (n.deg_at_max - n.deg_at_min) / (n.count_max - n.count_min);
  return n_per_count / e_per_count;
}

void ArmController::guardMotion(std::array<double, kNumJoints>* v, bool arm_mode_free, double now) const
{
  guard_result_ = GuardResult();
  if (!guard_)
    return;
  // What the robot will do with the packet: waist, shoulder and the neck alone only
  // in arm mode; the elbow drags the neck; the flippers run at their own speed.
  std::array<double, kNumJoints> moves{};
  const std::size_t w = idx(Joint::kWaist), s = idx(Joint::kShoulder), e = idx(Joint::kElbow), n = idx(Joint::kNeck),
                    f = idx(Joint::kFlippers);
  moves[w] = arm_mode_free ? (*v)[w] : 0.0;
  moves[s] = arm_mode_free ? (*v)[s] : 0.0;
  moves[e] = (*v)[e];
  moves[n] = (*v)[e] != 0.0 ? (*v)[e] * neckPerElbow() : arm_mode_free ? (*v)[n] : 0.0;
  const JointConfig& fc = config_.joints[f];
  moves[f] = std::fabs((*v)[f]) >= fc.units_per_rad_s ? std::copysign(config_.flipper_speed, (*v)[f]) : 0.0;
  if (std::all_of(moves.begin(), moves.end(), [](double x) { return x == 0.0; }))
    return;
  std::array<GuardSample, kNumJoints> samples{};
  for (std::size_t i = 0; i < kNumJoints; ++i)
  {
    const Joint j = static_cast<Joint>(i);
    if (freshness(j, now) != JointStop::kNone)
    {
      guard_result_.scale = 0.0;
      guard_result_.reason = std::string("stopped: no fresh ") + jointName(j) +
                             " reading, and the collision check needs the whole posture";
      v->fill(0.0);
      return;
    }
    samples[i].position = radOf(config_.joints[i].range, position_[i]);
    samples[i].velocity = moves[i];
    samples[i].age = std::max(0.0, now - position_time_[i]);
    samples[i].interval = readingInterval(j);
  }
  guard_result_ = guard_(samples);
  const double k = std::clamp(guard_result_.scale, 0.0, 1.0);
  for (std::size_t i = 0; i < kNumJoints; ++i)
    (*v)[i] = i == f ? (k > 0.0 ? (*v)[i] : 0.0) : (*v)[i] * k;
}

double ArmController::effective(Joint j, double now, JointStop* why) const
{
  *why = JointStop::kNone;
  const Command& c = joints_[idx(j)];
  if (!c.active || c.value == 0.0)
    return 0.0;
  // No limit can be enforced without a fresh reading: such a joint does not move.
  // The elbow carries the neck, so it needs the neck's reading too.
  JointStop fresh = freshness(j, now);
  if (fresh == JointStop::kNone && j == Joint::kElbow)
    fresh = freshness(Joint::kNeck, now);
  if (fresh != JointStop::kNone)
  {
    *why = fresh;
    return 0.0;
  }
  bool stop = wouldPassMargin(j, c.value, now);
  if (j == Joint::kElbow)
  {
    // AXIS[4] without BUTTON[10] moves the neck with the elbow, count for count (as
    // mock_robot does): the elbow also stops where that would take the neck past its
    // margin.
    stop = stop || wouldPassMargin(Joint::kNeck, c.value * neckPerElbow(), now);
  }
  if (stop)
  {
    *why = JointStop::kAtLimit;
    return 0.0;
  }
  return c.value;
}

bool drivesTracks(const protocol::ControlPacket& p)
{
  return p.buttons[9] == 0 && p.buttons[10] == 0 && (p.axes[0] != 0 || p.axes[1] != 0);
}

bool mixesModes(const protocol::ControlPacket& previous, const protocol::ControlPacket& p)
{
  const bool drive_axes_with_neck_flag = p.buttons[9] == 0 && p.buttons[10] != 0 && (p.axes[0] != 0 || p.axes[1] != 0);
  const bool switch_while_driving = (p.buttons[9] != 0 || p.buttons[10] != 0) && drivesTracks(previous);
  return drive_axes_with_neck_flag || switch_while_driving;
}

protocol::ControlPacket ArmController::compose(const protocol::ControlPacket& drive, double now) const
{
  protocol::ControlPacket p;
  p.frame_type = drive.frame_type;
  if (estop_)
    return p;
  p = drive;
  p.buttons[9] = p.buttons[10] = 0;
  auto axis = [&](Joint j, double v)
  {
    const JointConfig& jc = config_.joints[idx(j)];
    const double u = (jc.invert ? -1.0 : 1.0) * jc.units_per_rad_s * v;
    return static_cast<std::int16_t>(std::lround(std::max(-32767.0, std::min(32767.0, u))));
  };
  JointStop why = JointStop::kNone;
  std::array<double, kNumJoints> v{};
  for (std::size_t i = 0; i < kNumJoints; ++i)
    v[i] = effective(static_cast<Joint>(i), now, &why);
  // Arm mode only with the tracks stopped, and never right after a packet that
  // drove them.
  const bool arm_mode_free = !drivesTracks(p) && !drivesTracks(last_sent_);
  guardMotion(&v, arm_mode_free, now);
  const double waist = v[idx(Joint::kWaist)], shoulder = v[idx(Joint::kShoulder)];
  const double elbow = v[idx(Joint::kElbow)], neck = v[idx(Joint::kNeck)];
  const double flippers = v[idx(Joint::kFlippers)];
  if (elbow != 0.0)
  {
    p.axes[4] = axis(Joint::kElbow, elbow);
  }
  else if (neck != 0.0 && arm_mode_free)
  {
    p.axes[4] = axis(Joint::kNeck, neck);
    p.buttons[10] = 1;
  }
  if ((waist != 0.0 || shoulder != 0.0) && arm_mode_free)
  {
    p.buttons[9] = 1;
    p.axes[0] = axis(Joint::kWaist, waist);
    p.axes[1] = axis(Joint::kShoulder, shoulder);
  }
  const JointConfig& fc = config_.joints[idx(Joint::kFlippers)];
  if (std::fabs(flippers) >= fc.units_per_rad_s)
  {
    if ((flippers > 0.0) != fc.invert)
      p.axes[5] = 1;  // up
    else
      p.buttons[5] = 1;  // down
  }
  if (gripper_.active && gripper_.value > 0.0)
    p.buttons[0] = 1;
  else if (gripper_.active && gripper_.value < 0.0)
    p.buttons[3] = 1;
  if (light_wanted_ != light_on_ && !pulse_sent_last_)
    p.buttons[1] = 1;
  return p;
}

void ArmController::sent(const protocol::ControlPacket& packet)
{
  if (packet.buttons[1] != 0)
  {
    light_on_ = !light_on_;
    ++pulses_;
  }
  pulse_sent_last_ = packet.buttons[1] != 0;
  last_sent_ = packet;
}

ArmController::Status ArmController::status(const protocol::ControlPacket& drive, double now) const
{
  Status s;
  const protocol::ControlPacket p = compose(drive, now);
  for (std::size_t i = 0; i < kNumJoints; ++i)
  {
    const Joint j = static_cast<Joint>(i);
    JointStop why = JointStop::kNone;
    const double v = effective(j, now, &why);
    s.command[i] = joints_[i].active ? joints_[i].value : 0.0;
    s.at_limit[i] = why == JointStop::kAtLimit;
    s.stopped[i] = why;
    s.position_age[i] = have_position_[i] ? now - position_time_[i] : -1.0;
    s.have_position[i] = have_position_[i];
    s.position[i] = have_position_[i] ? radOf(config_.joints[i].range, position_[i]) : 0.0;
    const bool moving_in_packet = (j == Joint::kWaist || j == Joint::kShoulder) ? p.buttons[9] != 0
                                  : j == Joint::kNeck                           ? p.buttons[10] != 0
                                                                                : true;
    s.held[i] = v != 0.0 && !moving_in_packet &&
                !(j == Joint::kNeck && joints_[idx(Joint::kElbow)].active && joints_[idx(Joint::kElbow)].value != 0.0);
  }
  s.gripper = gripper_.active ? static_cast<int>(gripper_.value) : 0;
  s.guard = guard_result_;
  return s;
}

}  // namespace teleop
}  // namespace servosila_engineer
