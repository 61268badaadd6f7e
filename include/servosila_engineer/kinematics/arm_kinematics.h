// The arm's kinematics (issue 22), ROS-free: the chain base_link -> gripper_tool_frame
// read from the URDF (kdl_parser, orocos-kdl), forward kinematics, and an analytic
// inverse for the Servosila Engineer's 4-joint arm (waist about z, then shoulder,
// elbow and neck about one horizontal axis): position plus approach pitch, never a
// full 6-D pose, within the joint limits.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/chain.hpp>

namespace servosila_engineer
{
namespace kinematics
{
struct JointLimits
{
  double lower = 0.0, upper = 0.0;  ///< rad
};

/// A serial chain base -> tip read from a URDF. Its movable joints are exactly the
/// given names, in that order, all revolute with limits.
class ArmChain
{
public:
  /// Parses urdf_xml (the robot_description text) and takes the chain from base to
  /// tip. "" on success, else the reason, naming what is missing or wrong: "no link
  /// 'gripper_tool_frame' in the URDF", "the chain base_link -> gripper_tool_frame
  /// has joints waist, shoulder, elbow; expected waist, shoulder, elbow, neck",
  /// "joint 'neck' is continuous: it needs limits".
  static std::string fromUrdf(const std::string& urdf_xml, const std::string& base, const std::string& tip,
                              const std::vector<std::string>& joints, ArmChain* out);

  std::size_t size() const { return names_.size(); }
  const std::vector<std::string>& jointNames() const { return names_; }
  const std::vector<JointLimits>& limits() const { return limits_; }
  const std::string& base() const { return base_; }
  const std::string& tip() const { return tip_; }
  const KDL::Chain& kdlChain() const { return chain_; }

  /// base -> tip at joint angles q (q.size() == size()).
  Eigen::Isometry3d forward(const Eigen::VectorXd& q) const;
  /// True if every q is finite and within the limits shrunk by margin (rad).
  bool withinLimits(const Eigen::VectorXd& q, double margin) const;

private:
  friend class ArmIk;
  /// forward() on raw joint angles (size() of them), without allocating; when axes and
  /// points are given (size() each), also every joint's axis (unit) and a point on it,
  /// in the base frame at q. Stateless: safe to call concurrently.
  Eigen::Isometry3d forwardImpl(const double* q, Eigen::Vector3d* axes, Eigen::Vector3d* points) const;

  KDL::Chain chain_;
  std::vector<std::string> names_;
  std::vector<JointLimits> limits_;
  std::string base_, tip_;
  // Forward kinematics as fixed_[0] * R(axes_[0], q0) * fixed_[1] * ... * fixed_[n]:
  // each movable segment's rotation about its joint's origin, the fixed segments and
  // joint origins folded into the constant frames between.
  std::vector<Eigen::Isometry3d> fixed_;
  std::vector<Eigen::Vector3d> axes_;
};

/// What a 4-joint arm can be asked: where the tool frame's origin goes, and the
/// pitch of its approach direction (the tool frame's x axis): 0 horizontal, -pi/2
/// straight down (a top grasp), +pi/2 straight up. Its azimuth follows from the
/// waist and is not asked; the arm has no roll.
struct ArmTarget
{
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< m, in the chain's base frame
  double pitch = 0.0;                                  ///< rad
  /// Only solutions whose approach points away from the waist axis (horizontally
  /// outwards, or straight down or up): a grasp never comes back towards the robot.
  bool outward = false;
};

/// The approach pitch of a tool pose: asin of its x axis' z component.
double approachPitch(const Eigen::Isometry3d& tool);
/// The tool orientation the arm has for an azimuth (rad, about base z) and pitch:
/// Rz(azimuth) * Ry(-pitch). What grasp poses carry, so that their x axis is the
/// approach.
Eigen::Quaterniond toolOrientation(double azimuth, double pitch);

enum class IkStatus
{
  kSolved,
  kOutOfReach,  ///< no joint angles put the tool there with that pitch
  kJointLimit,  ///< solutions exist, but every one is outside the limits (with margin)
  kBadTarget    ///< non-finite numbers, or a seed of the wrong size
};
const char* ikStatusName(IkStatus s);

struct IkResult
{
  IkStatus status = IkStatus::kBadTarget;
  /// Solved: the solution closest to the seed (weighted joint distance). Otherwise
  /// the nearest reachable joint angles within the limits (empty for kBadTarget).
  Eigen::VectorXd q;
  /// "" when solved; else why, with numbers: "out of reach by 4.2 cm", "shoulder
  /// would be at 2.31 rad, beyond its limit 1.90 rad (with a margin of 0.09 rad)".
  std::string reason;
  double position_error = 0.0;  ///< m, |fk(q) - target| (0 when solved, up to rounding)
  double pitch_error = 0.0;     ///< rad, |pitch(fk(q)) - target pitch|
};

/// The analytic solver. create() checks the chain's structure and refuses any other.
class ArmIk
{
public:
  /// Checks: 4 joints; the first about the base's z axis; the other three about one
  /// axis, perpendicular to it; every offset after the waist in the arm's plane, up
  /// to one constant lateral offset. limit_margin (rad, >= 0) shrinks every joint's
  /// range. "" or the reason.
  static std::string create(const ArmChain& chain, double limit_margin, ArmIk* out);

  /// The solution within the limits closest to the seed, among every geometric one (up
  /// to 8: waist facing the target or reaching over backwards; the tool pointing away
  /// from the waist axis or back towards it, both at the pitch asked; elbow up or down).
  IkResult solve(const ArmTarget& target, const Eigen::VectorXd& seed) const;

  const ArmChain& chain() const { return chain_; }
  double limitMargin() const { return margin_; }

private:
  ArmChain chain_;
  double margin_ = 0.0;
  // The planar model derived from the chain at q = 0 (the implementation's own).
  struct Planar
  {
    Eigen::Vector2d waist_xy = Eigen::Vector2d::Zero();  ///< waist axis in the base frame
    double waist_z = 0.0;
    double lateral = 0.0;  ///< constant offset of the arm's plane from the waist axis
    // In the arm's plane (u forward, v up) at q = 0: the shoulder, elbow and neck
    // axes and the tool point; the tool's approach pitch at q = 0; the sign of each
    // pitch joint (+1 if a positive angle raises the tool).
    Eigen::Vector2d shoulder, elbow, neck, tool;
    double pitch0 = 0.0;
    double sign[4] = {1, 1, 1, 1};
    // Derived: the azimuth of the plane's forward axis at waist = 0; the two links'
    // lengths and directions at q = 0 (shoulder -> elbow, elbow -> neck); the tool
    // point from the neck axis at q = 0.
    double azimuth0 = 0.0;
    double len1 = 0.0, len2 = 0.0, dir1 = 0.0, dir2 = 0.0;
    Eigen::Vector2d neck_to_tool = Eigen::Vector2d::Zero();
  } planar_;
  double lower_[4] = {0, 0, 0, 0}, upper_[4] = {0, 0, 0, 0};  ///< the limits shrunk by the margin

  /// The nearest joint angles within the shrunk limits to the target (position, and
  /// pitch weighted): a projected Levenberg-Marquardt from q, bounded in iterations.
  /// Returns its cost; q is updated.
  double refine(const ArmTarget& target, Eigen::Vector4d* q, int max_iterations) const;
  /// Cost and residual (position; pitch scaled by the weight) at q.
  double residual(const ArmTarget& target, const Eigen::Vector4d& q, Eigen::Vector4d* e,
                  Eigen::Matrix4d* jacobian) const;

  // solve()'s steps (arm_kinematics.cpp). Candidates: the geometric solutions, and by
  // how much the target was missed; Choice: the one within the limits nearest the seed,
  // or what stood in the way, and the starts for the nearest reachable angles.
  struct Candidates;
  struct Choice;
  /// Every geometric solution for the target, before the limits.
  void geometricCandidates(const ArmTarget& t, const Eigen::VectorXd& seed, Candidates* out) const;
  /// For one waist angle and tool direction phi (rad, in the arm's plane; tool: the tool
  /// point in the plane, m): the shoulder/elbow pair's solutions, elbow up and down.
  void addElbowSolutions(double waist, const Eigen::Vector2d& tool, double phi, double lateral_miss,
                         Candidates* out) const;
  /// Each candidate wrapped into the limits and checked; the nearest to the seed.
  void chooseNearest(const ArmTarget& t, const Eigen::Vector4d& seed4, const Candidates& candidates,
                     Choice* choice) const;
  /// Whether q meets the target by forward kinematics, after polishing q if need be.
  bool meetsTarget(const ArmTarget& t, Eigen::Vector4d* q) const;
  /// res's status and reason when no candidate is a solution.
  void explainFailure(const Candidates& candidates, const Choice& choice, IkResult* res) const;
  /// choice->best: the nearest reachable angles within the limits.
  void refineNearestReachable(const ArmTarget& t, const Eigen::Vector4d& seed4, Choice* choice) const;
  /// res's position and pitch errors at q.
  void measureErrors(const ArmTarget& t, const Eigen::Vector4d& q, IkResult* res) const;
};

}  // namespace kinematics
}  // namespace servosila_engineer
