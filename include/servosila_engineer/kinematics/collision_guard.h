// The live collision check of every joint command (issue 30), ROS-free, as MoveIt
// Servo does for jogging: a motion that brings two bodies closer than the slowdown
// distance is scaled down with the distance, and stopped below the stop distance; a
// motion that moves every near pair apart is always allowed, so that the operator can
// back out. The joints' positions are predicted over the look-ahead as the bridge's
// limit check does: from each reading, by the commanded speed over its age, then over
// one telemetry interval.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "servosila_engineer/kinematics/collision_model.h"

namespace servosila_engineer
{
namespace kinematics
{
struct GuardConfig
{
  double slowdown_distance = 0.10;  ///< m: closer than this, an approach is slowed
  double stop_distance = 0.03;      ///< m: an approach that would come closer stops
};
/// "" or what is wrong (names the field).
std::string validate(const GuardConfig& c);

/// One joint of a motion: its reading, how old it is, the speed commanded, and how
/// long until the next reading is due (s).
struct GuardJoint
{
  double position = 0.0;  ///< rad, the last reading
  double velocity = 0.0;  ///< rad/s the robot will move it at
  double age = 0.0;       ///< s since the reading
  double interval = 1.0;  ///< s between readings
};

struct GuardVerdict
{
  double scale = 1.0;                                         ///< [0, 1]: of every joint's speed
  double distance = std::numeric_limits<double>::infinity();  ///< m, the limiting pair's, now
  std::string reason;                                         ///< "" at 1; else "slowed to 40 %: ..." or "stopped: ..."
};

class CollisionGuard
{
public:
  CollisionGuard() = default;
  /// joints: the model's joint names of each entry check() takes (e.g. waist,
  /// shoulder, elbow, neck, flippers); names the model lacks are ignored there.
  CollisionGuard(const CollisionModel& model, const GuardConfig& config, const std::vector<std::string>& joints);

  /// The scale for one motion (joints in the constructor's order).
  GuardVerdict check(const std::vector<GuardJoint>& joints) const;

  const CollisionModel& model() const { return model_; }
  const GuardConfig& config() const { return config_; }

private:
  /// The model's joint vector at scale s of the look-ahead (s < 0: now).
  Eigen::VectorXd at(const std::vector<GuardJoint>& joints, double s) const;
  void distancesAt(const Eigen::VectorXd& q, std::vector<Distance>* d) const;
  /// A pair's slowdown and stop distances: the config's, or for a finger link against
  /// a support surface the workspace's (never larger).
  void thresholds(std::size_t pair, double* slowdown, double* stop) const;

  CollisionModel model_;
  GuardConfig config_;
  std::vector<int> index_;  ///< model joint index per entry, -1 when absent
};

}  // namespace kinematics
}  // namespace servosila_engineer
