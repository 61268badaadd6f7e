#include "servosila_engineer/grasp/robot_kinematics.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <Eigen/Geometry>

#include "servosila_engineer/kinematics/arm_kinematics.h"

namespace servosila_engineer
{
namespace grasp
{
std::string readTextFile(const std::string& path, std::string* text)
{
  std::ifstream f(path);
  if (!f)
    return path + ": cannot read";
  std::ostringstream s;
  s << f.rdbuf();
  *text = s.str();
  return std::string();
}

std::string cameraPoseFromUrdf(const std::string& urdf_xml, RobotView* view)
{
  kinematics::ArmChain chain;
  std::string e =
      kinematics::ArmChain::fromUrdf(urdf_xml, view->frame, view->camera_frame, view->posture.joints, &chain);
  if (!e.empty())
    return e;
  Eigen::VectorXd q(static_cast<Eigen::Index>(view->posture.positions.size()));
  for (std::size_t i = 0; i < view->posture.positions.size(); ++i)
    q(static_cast<Eigen::Index>(i)) = view->posture.positions[i];
  if (!chain.withinLimits(q, 0.0))
    return "the observation posture is outside the joint limits";
  const Eigen::Isometry3d pose = chain.forward(q);
  const Eigen::Quaterniond r(pose.rotation());
  view->camera_pose.t = {pose.translation().x(), pose.translation().y(), pose.translation().z()};
  view->camera_pose.q = {r.x(), r.y(), r.z(), r.w()};
  return std::string();
}

std::string checkReachable(const std::string& urdf_xml, const std::vector<GripperPose>& grasps, double margin,
                           ReachReport* report)
{
  kinematics::ArmChain chain;
  std::string e = kinematics::ArmChain::fromUrdf(urdf_xml, "base_link", "gripper_tool_frame",
                                                 {"waist", "shoulder", "elbow", "neck"}, &chain);
  kinematics::ArmIk ik;
  if (e.empty())
    e = kinematics::ArmIk::create(chain, margin, &ik);
  if (!e.empty())
    return e;
  *report = ReachReport();
  report->min_limit_distance = std::numeric_limits<double>::infinity();
  Eigen::VectorXd seed = Eigen::VectorXd::Zero(4);
  seed << 0.0, 1.0, -1.5, 0.5;
  for (std::size_t i = 0; i < grasps.size(); ++i)
  {
    const GripperPose& g = grasps[i];
    kinematics::ArmTarget t;
    t.position = Eigen::Vector3d(g.x, g.y, g.z);
    t.pitch = g.pitch * M_PI / 180.0;
    const kinematics::IkResult r = ik.solve(t, seed);
    ++report->checked;
    if (r.status != kinematics::IkStatus::kSolved)
    {
      if (report->failures.size() < 10)
      {
        char buf[96];
        std::snprintf(buf, sizeof buf, "grasp %zu (x %.3f y %.3f z %.3f pitch %.0f): ", i, g.x, g.y, g.z, g.pitch);
        report->failures.push_back(buf + std::string(kinematics::ikStatusName(r.status)) + ": " + r.reason);
      }
      continue;
    }
    ++report->reachable;
    for (std::size_t j = 0; j < chain.size(); ++j)
    {
      const auto& lim = chain.limits()[j];
      const double q = r.q(static_cast<Eigen::Index>(j));
      const double d = std::min(q - lim.lower, lim.upper - q);
      if (d < report->min_limit_distance)
      {
        report->min_limit_distance = d;
        report->min_index = i;
        report->min_joint = chain.jointNames()[j];
      }
    }
  }
  return std::string();
}

}  // namespace grasp
}  // namespace servosila_engineer
