// The grasp executor's path against the collision model (issue 30), ROS-free: every
// move as JointMotion stages it (neck first, the three joints together, the neck
// alone), sampled so finely that no point of the arm moves more than max_step between
// samples, each sample at least the clearance from the world and from the robot
// itself (the fingers from a support surface: its own clearance, in the approach and
// the lift). A pair already nearer than that where the path starts may not come nearer,
// so that an arm that starts close can still leave.
#pragma once

#include <array>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "servosila_engineer/kinematics/collision_model.h"
#include "servosila_engineer/kinematics/joint_motion.h"

namespace servosila_engineer
{
namespace kinematics
{
/// A straight line in the arm's joint space.
struct PathSegment
{
  Joints from = Joints::Zero(), to = Joints::Zero();
  std::string name;           ///< "the approach (waist, shoulder and elbow)"
  bool near_support = false;  ///< the fingers may come within the support's clearance
};

/// A move from q_from to q_to as JointMotion stages it, one segment a stage, each named
/// "<name> (<stage>)". Empty, with *error set, when JointMotion refuses the move.
std::vector<PathSegment> stagedMove(const MotionConfig& config, const std::vector<JointLimits>& limits,
                                    const Joints& q_from, const Joints& q_to, const std::string& name,
                                    bool near_support, std::string* error, bool neck_first = false);

struct PathCheckConfig
{
  double clearance = 0.02;  ///< m from the world and the robot's own bodies
  double max_step = 0.01;   ///< m: the most any point of the arm moves between samples
  /// m: the farthest any point of the arm is from any of its joints' axes (bounds
  /// how far a joint's turn moves it).
  double reach = 1.2;
};

struct PathVerdict
{
  bool ok = true;
  std::string reason;  ///< "the approach (neck) brings gripper within 0.00 m of table at (...)"
  double least = std::numeric_limits<double>::infinity();  ///< m, the nearest pair over the path
  std::string least_pair;                                  ///< describe() of it
  int samples = 0;
  /// The tool frame's origin at every sample, for the markers (when asked).
  std::vector<Eigen::Vector3d> tool_path;
};

/// arm_index: the model's joint index of waist, shoulder, elbow, neck; others: the
/// model's joint vector for every other joint (the flippers where they are now).
/// tool: the arm chain, to record the tool's path (nullptr: none).
PathVerdict checkPath(const CollisionModel& model, const std::array<int, 4>& arm_index, const Eigen::VectorXd& others,
                      const std::vector<PathSegment>& path, const PathCheckConfig& config,
                      const ArmChain* tool = nullptr);

/// One move a job asks for, and the legs it is run as (planMoves).
struct MoveRequest
{
  Joints goal = Joints::Zero();
  std::string name;   ///< for a refusal: "the move to the pre-grasp"
  std::string phase;  ///< the executor's, for its legs: "pre-grasp", "approach", "lift", "home"
  bool near_support = false;
  bool via_allowed = false;  ///< may go through a raised posture
  bool neck_first = false;   ///< set by planMoves: the staging that is clear
};

struct MovePlanConfig
{
  MotionConfig motion;
  std::vector<JointLimits> limits;  ///< JointMotion's (the executor's, less its margin)
  PathCheckConfig path;
  /// m: where both stagings of a via_allowed move collide, it may go through the lower
  /// end's tool pose raised by this much (up first, or down last, nearly straight).
  double via_height = 0.15;
};

/// Each move checked as JointMotion will run it: the usual staging; where that
/// collides, the neck first; where both do and via_allowed, through the raised pose
/// (each leg staged either way). moves becomes the legs to run, in order, each with
/// its staging; "" or the first move's refusal that no way clears ("refused: the
/// approach (neck) brings gripper within ..."). tool_path: the tool's samples along
/// the legs (for the markers; up to the refusal). others: as checkPath's.
std::string planMoves(const CollisionModel& model, const std::array<int, 4>& arm_index, const Eigen::VectorXd& others,
                      const ArmIk& ik, const MovePlanConfig& config, const Joints& q_now,
                      std::vector<MoveRequest>* moves, std::vector<Eigen::Vector3d>* tool_path);

}  // namespace kinematics
}  // namespace servosila_engineer
