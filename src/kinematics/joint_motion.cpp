#include "servosila_engineer/kinematics/joint_motion.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace servosila_engineer
{
namespace kinematics
{
namespace
{
constexpr const char* kJointNames[4] = {"waist", "shoulder", "elbow", "neck"};

bool positiveFinite(double v)
{
  return std::isfinite(v) && v > 0.0;
}
}  // namespace

std::string validate(const MotionConfig& c)
{
  std::ostringstream s;
  if (!positiveFinite(c.max_speed))
    s << "max_speed = " << c.max_speed << ": must be > 0";
  else if (!positiveFinite(c.gain))
    s << "gain = " << c.gain << ": must be > 0";
  else if (!(std::isfinite(c.min_speed) && c.min_speed >= 0.0 && c.min_speed <= c.max_speed))
    s << "min_speed = " << c.min_speed << ": must be in [0, max_speed]";
  else if (!positiveFinite(c.settle_tolerance))
    s << "settle_tolerance = " << c.settle_tolerance << ": must be > 0";
  else if (!(positiveFinite(c.goal_tolerance) && c.goal_tolerance >= c.settle_tolerance))
    s << "goal_tolerance = " << c.goal_tolerance << ": must be >= settle_tolerance (" << c.settle_tolerance << ")";
  else if (!std::isfinite(c.coupling))
    s << "coupling = " << c.coupling << ": must be finite";
  else if (!(std::isfinite(c.settle_delay) && c.settle_delay >= 0.0))
    s << "settle_delay = " << c.settle_delay << ": must be >= 0";
  else if (c.max_replans < 0)
    s << "max_replans = " << c.max_replans << ": must be >= 0";
  else if (!positiveFinite(c.stall_time))
    s << "stall_time = " << c.stall_time << ": must be > 0";
  return s.str();
}

Joints JointPredictor::effective(const Joints& v) const
{
  Joints e = v;
  if (v[kElbow] != 0.0)
    e[kNeck] = coupling_ * v[kElbow];
  return e;
}

void JointPredictor::reading(const Joints& q, double t)
{
  have_ = true;
  reading_ = q;
  reading_time_ = t;
  // Keep the command in force at the reading and everything after it.
  auto first_after =
      std::upper_bound(commands_.begin(), commands_.end(), t, [](double x, const Segment& s) { return x < s.t; });
  if (first_after != commands_.begin())
    commands_.erase(commands_.begin(), first_after - 1);
}

void JointPredictor::commanded(const Joints& v, double t)
{
  if (!commands_.empty() && t < commands_.back().t)
    t = commands_.back().t;
  if (!commands_.empty() && commands_.back().v == v)
    return;
  commands_.push_back({t, v});
  if (commands_.size() > 4096)  // no reading for a long time: forget the oldest
    commands_.erase(commands_.begin(), commands_.begin() + 2048);
}

Joints JointPredictor::predict(double now) const
{
  Joints q = reading_;
  for (std::size_t i = 0; i < commands_.size(); ++i)
  {
    const double from = std::max(commands_[i].t, reading_time_);
    const double to = i + 1 < commands_.size() ? std::min(commands_[i + 1].t, now) : now;
    if (to > from)
      q += effective(commands_[i].v) * (to - from);
  }
  return q;
}

const char* moveStageName(MoveStage s)
{
  switch (s)
  {
    case MoveStage::kIdle:
      return "idle";
    case MoveStage::kNeckFirst:
      return "neck first";
    case MoveStage::kArm:
      return "waist, shoulder and elbow";
    case MoveStage::kNeck:
      return "neck";
    case MoveStage::kDone:
      return "done";
    case MoveStage::kFailed:
      return "failed";
  }
  return "?";
}

JointMotion::JointMotion(const MotionConfig& config, const std::vector<JointLimits>& limits)
    : config_(config), limits_(limits)
{
}

std::vector<JointMotion::Waypoint> JointMotion::waypoints(const Joints& q_now) const
{
  std::vector<Waypoint> w{{q_now, MoveStage::kIdle}};
  if (stage_ != MoveStage::kNeckFirst && stage_ != MoveStage::kArm)
    return w;
  Joints q = q_now;
  if (stage_ == MoveStage::kNeckFirst)
  {
    q[kNeck] = neck_first_;
    w.push_back({q, MoveStage::kNeckFirst});
  }
  q[kNeck] += config_.coupling * (goal_[kElbow] - q[kElbow]);
  q[kWaist] = goal_[kWaist];
  q[kShoulder] = goal_[kShoulder];
  q[kElbow] = goal_[kElbow];
  w.push_back({q, MoveStage::kArm});
  w.push_back({goal_, MoveStage::kNeck});
  return w;
}

std::string JointMotion::start(const Joints& q_now, const Joints& goal, bool neck_first)
{
  error_.clear();
  replans_ = 0;
  goal_ = goal;
  stopped_at_ = -1.0;
  if (!q_now.allFinite() || !goal.allFinite() || limits_.size() != 4)
  {
    error_ = "non-finite joint angles";
    stage_ = MoveStage::kFailed;
    return error_;
  }
  for (int j = 0; j < 4; ++j)
  {
    const JointLimits& l = limits_[static_cast<std::size_t>(j)];
    if (goal[j] < l.lower || goal[j] > l.upper)
    {
      std::ostringstream s;
      s << kJointNames[j] << " goal " << goal[j] << " rad is outside " << l.lower << " .. " << l.upper << " rad";
      error_ = s.str();
      stage_ = MoveStage::kFailed;
      return error_;
    }
  }
  // While the elbow moves, the neck moves with it: it must stay within its limits.
  const JointLimits& n = limits_[kNeck];
  const double drag = config_.coupling * (goal[kElbow] - q_now[kElbow]);
  const double neck_after = q_now[kNeck] + drag;
  neck_first_ = goal[kNeck] - drag;
  const bool neck_first_fits = neck_first_ >= n.lower && neck_first_ <= n.upper;
  if (neck_after >= n.lower && neck_after <= n.upper && !(neck_first && neck_first_fits))
  {
    enter(MoveStage::kArm);
    return std::string();
  }
  if (neck_first_fits)
  {
    enter(MoveStage::kNeckFirst);
    return std::string();
  }
  std::ostringstream s;
  s << "the elbow's move of " << goal[kElbow] - q_now[kElbow] << " rad drags the neck by " << drag
    << " rad: from neither " << q_now[kNeck] << " nor " << neck_first_ << " rad does it stay within " << n.lower
    << " .. " << n.upper << " rad";
  error_ = s.str();
  stage_ = MoveStage::kFailed;
  return error_;
}

void JointMotion::enter(MoveStage s)
{
  stage_ = s;
  stopped_at_ = -1.0;
  improved_at_ = -1.0;
}

bool JointMotion::activeJoint(int j) const
{
  switch (stage_)
  {
    case MoveStage::kArm:
      return j != kNeck;
    case MoveStage::kNeckFirst:
    case MoveStage::kNeck:
      return j == kNeck;
    default:
      return false;
  }
}

double JointMotion::stageTarget(int j) const
{
  return stage_ == MoveStage::kNeckFirst && j == kNeck ? neck_first_ : goal_[j];
}

double JointMotion::largestStageError(const Joints& q, int* joint) const
{
  double off = 0.0;
  for (int j = 0; j < 4; ++j)
    if (activeJoint(j) && std::fabs(stageTarget(j) - q[j]) > off)
    {
      off = std::fabs(stageTarget(j) - q[j]);
      *joint = j;
    }
  return off;
}

Joints JointMotion::straightLineVelocity(const Joints& estimate, double gain) const
{
  // One straight line in joint space: every active joint's speed scaled alike.
  double top = 0.0;
  Joints v = Joints::Zero();
  for (int j = 0; j < 4; ++j)
    if (activeJoint(j))
    {
      v[j] = gain * (stageTarget(j) - estimate[j]);
      top = std::max(top, std::fabs(v[j]));
    }
  const double scale = top > config_.max_speed ? config_.max_speed / top : 1.0;
  for (int j = 0; j < 4; ++j)
  {
    v[j] *= scale;
    if (activeJoint(j) && std::fabs(stageTarget(j) - estimate[j]) > config_.settle_tolerance &&
        std::fabs(v[j]) < config_.min_speed)
      v[j] = std::copysign(config_.min_speed, v[j]);
  }
  return v;
}

JointMotion::Tick JointMotion::fail(const std::string& why)
{
  error_ = why;
  stage_ = MoveStage::kFailed;
  Tick t;
  t.failed = true;
  return t;
}

JointMotion::Tick JointMotion::drive(const Joints& estimate, const Joints& reading, double now, double gain)
{
  stopped_at_ = -1.0;
  // Stalled: the readings come no closer while speeds are commanded.
  int off_joint = 0;
  const double off = largestStageError(reading, &off_joint);
  if (improved_at_ < 0.0 || off < best_error_ - config_.settle_tolerance)
  {
    best_error_ = off;
    improved_at_ = now;
  }
  else if (now - improved_at_ > config_.stall_time)
  {
    std::ostringstream s;
    s << moveStageName(stage_) << ": the " << kJointNames[off_joint] << " does not follow (its readings stay " << off
      << " rad off for " << now - improved_at_ << " s)";
    return fail(s.str());
  }
  Tick t;
  t.velocity = straightLineVelocity(estimate, gain);
  return t;
}

JointMotion::Tick JointMotion::settle(const Joints& reading, double reading_time, double now)
{
  Tick t;
  // Within the tolerance by the prediction: stopped; a reading taken after the stop
  // confirms it, or the stage resumes from that reading.
  if (stopped_at_ < 0.0)
    stopped_at_ = now;
  if (reading_time < stopped_at_ + config_.settle_delay)
    return t;
  int off_joint = 0;
  const double off = largestStageError(reading, &off_joint);
  if (off > 2.0 * config_.settle_tolerance)
  {
    if (++replans_ > config_.max_replans)
    {
      std::ostringstream s;
      s << moveStageName(stage_) << ": the readings stay " << off << " rad off after " << config_.max_replans
        << " corrections";
      return fail(s.str());
    }
    stopped_at_ = -1.0;
    return t;
  }
  switch (stage_)
  {
    case MoveStage::kNeckFirst:
      enter(MoveStage::kArm);
      break;
    case MoveStage::kArm:
      enter(MoveStage::kNeck);
      break;
    case MoveStage::kNeck:
      return finishNeck(reading);
    default:
      break;
  }
  return t;
}

JointMotion::Tick JointMotion::finishNeck(const Joints& reading)
{
  Tick t;
  // Every joint on the reading, not only the neck's.
  double all = 0.0;
  int worst_joint = 0;
  for (int j = 0; j < 4; ++j)
    if (std::fabs(goal_[j] - reading[j]) > all)
    {
      all = std::fabs(goal_[j] - reading[j]);
      worst_joint = j;
    }
  if (all <= config_.goal_tolerance && all <= 2.0 * config_.settle_tolerance)
  {
    stage_ = MoveStage::kDone;
    t.done = true;
  }
  else if (++replans_ > config_.max_replans)
  {
    if (all <= config_.goal_tolerance)
    {
      stage_ = MoveStage::kDone;  // not as close as settle_tolerance asks, within the goal's
      t.done = true;
      return t;
    }
    std::ostringstream s;
    s << kJointNames[worst_joint] << " stays " << all << " rad off its goal after " << config_.max_replans
      << " corrections";
    return fail(s.str());
  }
  else
  {
    enter(MoveStage::kArm);  // something moved the others: again
  }
  return t;
}

JointMotion::Tick JointMotion::step(const Joints& estimate, const Joints& reading, double reading_time, double now,
                                    double gain)
{
  Tick t;
  if (stage_ == MoveStage::kDone)
  {
    t.done = true;
    return t;
  }
  if (stage_ == MoveStage::kFailed || stage_ == MoveStage::kIdle)
  {
    t.failed = stage_ == MoveStage::kFailed;
    return t;
  }
  int worst_joint = 0;
  if (largestStageError(estimate, &worst_joint) > config_.settle_tolerance)
    return drive(estimate, reading, now, gain);
  return settle(reading, reading_time, now);
}

}  // namespace kinematics
}  // namespace servosila_engineer
