// Moving the arm's four joints (waist, shoulder, elbow, neck) to goal angles with
// speed commands only, closed on joint readings that may come once a second: a
// predictor between readings (from the commanded speeds, as the odometry does) and a
// staged move that respects the protocol's coupling of the neck to the elbow. ROS-free.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "servosila_engineer/kinematics/arm_kinematics.h"

namespace servosila_engineer
{
namespace kinematics
{
using Joints = Eigen::Vector4d;  ///< waist, shoulder, elbow, neck (rad or rad/s)

constexpr int kWaist = 0, kShoulder = 1, kElbow = 2, kNeck = 3;

struct MotionConfig
{
  double max_speed = 0.4;           ///< rad/s, the fastest joint of a move
  double gain = 2.0;                ///< 1/s: speed = gain * error, before the limit
  double min_speed = 0.02;          ///< rad/s: no joint crawls slower while it is off
  double settle_tolerance = 0.002;  ///< rad: a stage stops within it, and a reading confirms
  double goal_tolerance = 0.02;     ///< rad: a move succeeds only with every joint within it
  /// rad of neck per rad of elbow while the elbow moves: the protocol's AXIS[4] moves
  /// both, count for count (docs/grasp.md); the lab's ranges give -1.0083.
  double coupling = -1.0083;
  double settle_delay = 0.05;  ///< s: a reading taken this long after the stop confirms it
  int max_replans = 4;         ///< stages restarted after a reading disagreed
  /// s: a stage whose readings come no closer to its target for this long, while it
  /// commands speeds, fails (a joint held at a limit, by the bridge, or broken).
  double stall_time = 3.0;
};
/// "" or what is wrong (names the field).
std::string validate(const MotionConfig& c);

/// The joints between readings: the last reading plus what the commanded speeds have
/// done since, as the bridge composes them (while the elbow moves, the neck follows it
/// and its own command is not sent).
class JointPredictor
{
public:
  explicit JointPredictor(double coupling) : coupling_(coupling) {}
  void reading(const Joints& q, double t);
  void commanded(const Joints& v, double t);
  bool haveReading() const { return have_; }
  double readingTime() const { return reading_time_; }
  const Joints& lastReading() const { return reading_; }
  Joints predict(double now) const;
  /// What the robot does with a command: the neck coupled to the elbow.
  Joints effective(const Joints& v) const;

private:
  double coupling_;
  bool have_ = false;
  Joints reading_ = Joints::Zero();
  double reading_time_ = 0.0;
  struct Segment
  {
    double t;
    Joints v;
  };
  std::vector<Segment> commands_;  ///< from before the reading on, in time order
};

enum class MoveStage
{
  kIdle,
  kNeckFirst,  ///< the neck to where the elbow's move will take it to its goal
  kArm,        ///< waist, shoulder and elbow together (the neck follows the elbow)
  kNeck,       ///< the neck alone
  kDone,
  kFailed
};
const char* moveStageName(MoveStage s);

/// One move to goal angles.
class JointMotion
{
public:
  JointMotion(const MotionConfig& config, const std::vector<JointLimits>& limits);

  /// Plans the stages from q_now. "" or why it cannot be done without leaving the
  /// limits (then nothing moves). neck_first: the neck moves first even where the
  /// elbow's drag would keep it within its limits (a path the collision check found
  /// clear when the usual one is not); ignored where that would leave the limits.
  std::string start(const Joints& q_now, const Joints& goal, bool neck_first = false);

  struct Tick
  {
    Joints velocity = Joints::Zero();  ///< rad/s to command now
    bool done = false;                 ///< reached: every joint within goal_tolerance on a reading
    bool failed = false;               ///< see error()
  };
  /// One control step. estimate: the predictor's joints now; reading, reading_time:
  /// the latest reading and when it came; gain: the gain to use now (the caller lowers
  /// it when readings are rare).
  Tick step(const Joints& estimate, const Joints& reading, double reading_time, double now, double gain);

  /// After start(): the corners of the path the stages take from q_now (straight
  /// lines in joint space between them: the arm stage moves waist, shoulder and elbow
  /// in proportion, the neck following the elbow), q_now first and the goal last; each
  /// with the stage that ends there (kIdle for q_now). Only q_now when start() failed.
  struct Waypoint
  {
    Joints q;
    MoveStage stage;
  };
  std::vector<Waypoint> waypoints(const Joints& q_now) const;

  MoveStage stage() const { return stage_; }
  const Joints& goal() const { return goal_; }
  const std::string& error() const { return error_; }
  /// The error of the latest reading against the goal (rad).
  Joints readingError(const Joints& reading) const { return goal_ - reading; }

private:
  bool activeJoint(int j) const;
  double stageTarget(int j) const;
  void enter(MoveStage s);
  /// The largest |stageTarget(j) - q[j]| over the active joints (rad); *joint: which
  /// (left as it is while none is off).
  double largestStageError(const Joints& q, int* joint) const;
  /// The active joints' speeds (rad/s) towards their stage targets from estimate.
  Joints straightLineVelocity(const Joints& estimate, double gain) const;
  // step()'s parts: the stage fails with why; the prediction is off its target, so it
  // moves (unless stalled); it is within, so a reading confirms it and the next stage
  // begins, or it resumes; the neck stage confirmed, the move is done (or again).
  Tick fail(const std::string& why);
  Tick drive(const Joints& estimate, const Joints& reading, double now, double gain);
  Tick settle(const Joints& reading, double reading_time, double now);
  Tick finishNeck(const Joints& reading);

  MotionConfig config_;
  std::vector<JointLimits> limits_;
  MoveStage stage_ = MoveStage::kIdle;
  Joints goal_ = Joints::Zero();
  double neck_first_ = 0.0;
  double stopped_at_ = -1.0;   ///< when the stage's speeds went to zero; < 0 while moving
  double best_error_ = 0.0;    ///< the stage's smallest reading error so far (rad)
  double improved_at_ = -1.0;  ///< when it last shrank by settle_tolerance; < 0: not yet commanding
  int replans_ = 0;
  std::string error_;
};

}  // namespace kinematics
}  // namespace servosila_engineer
