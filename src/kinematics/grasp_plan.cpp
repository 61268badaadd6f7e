#include "servosila_engineer/kinematics/grasp_plan.h"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace servosila_engineer
{
namespace kinematics
{
namespace
{
constexpr const char* kJointNames[4] = {"waist", "shoulder", "elbow", "neck"};

std::string describe(const ArmTarget& t)
{
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << "(" << t.position.x() << ", " << t.position.y() << ", " << t.position.z()
    << ") m, pitch " << std::setprecision(1) << t.pitch * 180.0 / M_PI << " deg";
  return s.str();
}

/// "" or why the target pose is refused as given: a non-finite number, or an
/// orientation that is not a rotation.
std::string targetPoseRefusal(const Eigen::Isometry3d& target)
{
  if (!target.matrix().allFinite())
  {
    return "refused: the target has a non-finite number";
  }
  const Eigen::Matrix3d r = target.linear();
  if (!((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-3))
  {
    return "refused: the target's orientation is not a rotation (a quaternion of length 0?)";
  }
  return "";
}

/// The grasp at the target, and the pre-grasp and lift poses as copies of it, the lift
/// raised by lift_distance (the pre-grasp's position follows once the grasp is solved).
void setArmTargets(const Eigen::Isometry3d& target, const GraspPlanConfig& config, GraspPlan* p)
{
  p->grasp.position = target.translation();
  p->grasp.pitch = approachPitch(target);
  p->grasp.outward = true;  // never an approach back towards the robot
  p->pregrasp = p->grasp;
  p->lift = p->grasp;
  p->lift.position = p->grasp.position + Eigen::Vector3d(0, 0, config.lift_distance);
}

/// "" or why the grasp's place is refused before solving: behind the robot or over its
/// chassis, or below the ground.
std::string workspaceRefusal(const ArmTarget& grasp, const GraspPlanConfig& config)
{
  std::ostringstream s;
  s << std::fixed << std::setprecision(3);
  if (grasp.position.x() < config.min_x)
  {
    s << "refused: the target is at x = " << grasp.position.x() << " m, behind the robot or over its chassis (the arm "
      << "grasps in front of x = " << config.min_x << " m)";
    return s.str();
  }
  if (grasp.position.z() < config.min_z)
  {
    s << "refused: the target is at z = " << grasp.position.z() << " m, below the ground (z = " << config.min_z
      << " m)";
    return s.str();
  }
  return "";
}

/// The refusal of a grasp the solver did not solve, with the nearest reachable tool
/// pose when the solver gives its joint angles.
void refuseUnreachableGrasp(const ArmIk& ik, const IkResult& g, GraspPlan* p)
{
  p->reason = std::string("refused: the grasp ") + describe(p->grasp) + ": " + g.reason;
  if (g.q.size() == 4)
  {
    const Eigen::Isometry3d n = ik.chain().forward(g.q);
    p->have_nearest = true;
    p->nearest = n.translation();
    p->nearest_pitch = approachPitch(n);
    std::ostringstream s;
    s << std::fixed << std::setprecision(3);
    s << "; the nearest reachable: (" << p->nearest.x() << ", " << p->nearest.y() << ", " << p->nearest.z()
      << ") m, pitch " << std::setprecision(1) << p->nearest_pitch * 180.0 / M_PI << " deg";
    p->reason += s.str();
  }
}

/// A pose either side of the grasp, and where its joint angles go.
struct Step
{
  const char* name;
  const ArmTarget* target;
  Joints* q;
};

/// Solves a pose beside the grasp, seeded with the grasp's joints, into *st.q. "" or why
/// it is refused: no solution, or a joint that would turn more than max_joint_step.
std::string solveBesideGrasp(const ArmIk& ik, const GraspPlanConfig& config, const Step& st, const Joints& q_grasp)
{
  const IkResult r2 = ik.solve(*st.target, Eigen::VectorXd(q_grasp));
  if (r2.status != IkStatus::kSolved)
  {
    return std::string("refused: the ") + st.name + " pose " + describe(*st.target) + ": " + r2.reason;
  }
  *st.q = r2.q;
  const Joints d = (*st.q - q_grasp).cwiseAbs();
  int worst = 0;
  d.maxCoeff(&worst);
  if (d[worst] > config.max_joint_step)
  {
    std::ostringstream w;
    w << std::fixed << std::setprecision(2) << "refused: between the grasp and the " << st.name << " pose the "
      << kJointNames[worst] << " would turn " << d[worst] << " rad (more than " << config.max_joint_step
      << "): the arm would sweep through the scene";
    return w.str();
  }
  return "";
}
}  // namespace

std::string validate(const GraspPlanConfig& c)
{
  std::ostringstream s;
  if (!(std::isfinite(c.pregrasp_distance) && c.pregrasp_distance >= 0.0))
    s << "pregrasp_distance = " << c.pregrasp_distance << ": must be >= 0";
  else if (!(std::isfinite(c.lift_distance) && c.lift_distance >= 0.0))
    s << "lift_distance = " << c.lift_distance << ": must be >= 0";
  else if (!std::isfinite(c.min_x) || !std::isfinite(c.min_z))
    s << "min_x and min_z must be finite";
  else if (!(std::isfinite(c.max_joint_step) && c.max_joint_step > 0.0))
    s << "max_joint_step = " << c.max_joint_step << ": must be > 0";
  return s.str();
}

void graspError(const ArmChain& chain, const Joints& q, const ArmTarget& target, double* position_error,
                double* pitch_error)
{
  const Eigen::Isometry3d tool = chain.forward(Eigen::VectorXd(q));
  *position_error = (tool.translation() - target.position).norm();
  *pitch_error = std::fabs(approachPitch(tool) - target.pitch);
}

GraspPlan planGrasp(const ArmIk& ik, const GraspPlanConfig& config, const Eigen::Isometry3d& target,
                    const Joints& q_now)
{
  GraspPlan p;
  p.reason = targetPoseRefusal(target);
  if (!p.reason.empty())
  {
    return p;
  }
  setArmTargets(target, config, &p);
  p.reason = workspaceRefusal(p.grasp, config);
  if (!p.reason.empty())
  {
    return p;
  }
  // The grasp first (seeded with the joints now), then the poses either side of it
  // seeded with it, so that all three are on one branch.
  const IkResult g = ik.solve(p.grasp, Eigen::VectorXd(q_now));
  if (g.status != IkStatus::kSolved)
  {
    refuseUnreachableGrasp(ik, g, &p);
    return p;
  }
  p.q_grasp = g.q;
  // The pre-grasp pose lies back along the approach the arm will have (the target's
  // azimuth and roll are not the arm's to choose).
  p.approach = ik.chain().forward(Eigen::VectorXd(p.q_grasp)).linear().col(0);
  p.pregrasp.position = p.grasp.position - config.pregrasp_distance * p.approach;
  if (p.pregrasp.position.z() < config.min_z)
  {
    std::ostringstream s;
    s << std::fixed << std::setprecision(3);
    s << "refused: the pre-grasp pose is at z = " << p.pregrasp.position.z()
      << " m, below the ground (z = " << config.min_z << " m)";
    p.reason = s.str();
    return p;
  }
  for (const Step& st : {Step{"pre-grasp", &p.pregrasp, &p.q_pregrasp}, Step{"lift", &p.lift, &p.q_lift}})
  {
    p.reason = solveBesideGrasp(ik, config, st, p.q_grasp);
    if (!p.reason.empty())
    {
      return p;
    }
  }
  p.ok = true;
  return p;
}

}  // namespace kinematics
}  // namespace servosila_engineer
