// A grasp as joint goals (issue 22): the pre-grasp pose back along the approach, the
// grasp, and the lift, each solved by ArmIk; refused whole, with the reason, when any
// of them cannot be reached. ROS-free.
#pragma once

#include <string>

#include <Eigen/Geometry>

#include "servosila_engineer/kinematics/arm_kinematics.h"
#include "servosila_engineer/kinematics/joint_motion.h"

namespace servosila_engineer
{
namespace kinematics
{
struct GraspPlanConfig
{
  double pregrasp_distance = 0.05;  ///< m back along the approach
  double lift_distance = 0.05;      ///< m up after closing
  double min_x = 0.25;              ///< m: targets nearer (over the chassis, or behind it) are refused
  double min_z = -0.1;              ///< m: the ground in the base frame
  /// rad: the largest change of any joint between the pre-grasp, grasp and lift
  /// solutions (a branch flip would sweep the arm through the scene).
  double max_joint_step = 1.0;
};
std::string validate(const GraspPlanConfig& c);

struct GraspPlan
{
  bool ok = false;
  std::string reason;  ///< why not: "refused: ..." with numbers
  ArmTarget grasp, pregrasp, lift;
  Joints q_pregrasp = Joints::Zero(), q_grasp = Joints::Zero(), q_lift = Joints::Zero();
  /// The tool's x axis at the grasp (base frame): the approach the arm will have; the
  /// pre-grasp pose lies pregrasp_distance back along it.
  Eigen::Vector3d approach = Eigen::Vector3d::UnitX();
  /// Refused for reach or limits: the nearest reachable tool pose to the grasp.
  bool have_nearest = false;
  Eigen::Vector3d nearest = Eigen::Vector3d::Zero();
  double nearest_pitch = 0.0;
};

/// target: the tool's pose in the chain's base frame (its x axis the approach);
/// q_now: the joints now (the seed).
GraspPlan planGrasp(const ArmIk& ik, const GraspPlanConfig& config, const Eigen::Isometry3d& target,
                    const Joints& q_now);

/// The tool's position error (m) and approach pitch error (rad) of joint angles q
/// against a target.
void graspError(const ArmChain& chain, const Joints& q, const ArmTarget& target, double* position_error,
                double* pitch_error);

}  // namespace kinematics
}  // namespace servosila_engineer
