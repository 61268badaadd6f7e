// The robot's view and the arm (issue 22), ROS-free: the camera's pose at the
// observation posture by the URDF's forward kinematics, and whether the ground-truth
// grasps are reachable within the joint limits (kinematics::ArmChain and ArmIk).
#pragma once

#include <string>
#include <vector>

#include "servosila_engineer/grasp/robot_view.h"

namespace servosila_engineer
{
namespace grasp
{
/// The whole text of a file; "" on success.
std::string readTextFile(const std::string& path, std::string* text);

/// view->frame <- view->camera_frame at view->posture, from the URDF (robot_description
/// text), into view->camera_pose. "" on success, else ArmChain's reason.
std::string cameraPoseFromUrdf(const std::string& urdf_xml, RobotView* view);

/// Reachability of grasps in base_link (x y z in m, pitch in degrees: the tool frame's
/// origin and approach pitch) by the analytic inverse kinematics, base_link ->
/// gripper_tool_frame, with every joint at least margin (rad) inside its limits.
struct ReachReport
{
  std::size_t checked = 0, reachable = 0;
  /// Over the reachable grasps: the smallest distance of a joint of the solution from
  /// its limit (rad), and which grasp and joint it is.
  double min_limit_distance = 0.0;
  std::size_t min_index = 0;
  std::string min_joint;
  /// The first grasps that are not reachable, with ArmIk's reasons.
  std::vector<std::string> failures;
};
std::string checkReachable(const std::string& urdf_xml, const std::vector<GripperPose>& grasps, double margin,
                           ReachReport* report);

}  // namespace grasp
}  // namespace servosila_engineer
