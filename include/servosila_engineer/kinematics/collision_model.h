// The robot and its workspace as collision bodies (issue 30), ROS-free: every link's
// <collision> geometry from the URDF, posed by the joint angles (the whole tree below
// one frame, flippers included), and the world from config/workspace.yaml (the ground
// plane, boxes such as a table). One model serves the grasp planner and the bridge's
// live check of every joint command.
//
// Checked pairs: each arm body (a link below the first arm joint) against every world
// object, against the robot's other bodies, and against the arm's own bodies that a
// movable joint separates from it; less the workspace's disabled pairs (an SRDF's
// "adjacent" pairs: the links a joint holds in contact). Bodies fixed to each other
// (the head, its cameras and the gripper) are never a pair. The chassis, tracks and
// flippers against the world are not the arm's to check.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "servosila_engineer/kinematics/collision.h"

namespace servosila_engineer
{
namespace kinematics
{
struct WorldObject
{
  std::string name;
  Primitive shape;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< in the workspace's frame
};

struct Workspace
{
  std::string frame = "base_link";  ///< every pose below, and the model's, is in it
  bool ground = true;
  double ground_z = -0.1;  ///< m: the ground plane's height in frame
  std::vector<WorldObject> objects;
  /// Link (or world object) names never checked against each other.
  std::vector<std::pair<std::string, std::string>> disabled_pairs;
  /// The surfaces objects are grasped from (MoveIt's support surface, with a margin):
  /// the fingers' links may come nearer them than anything else comes to anything,
  /// never into them. The planner's approach and lift and the live check use these
  /// distances for those pairs.
  struct Support
  {
    std::vector<std::string> surfaces;  ///< world object names ("ground" for the plane)
    std::vector<std::string> links;     ///< the fingers' links
    double clearance = 0.005;           ///< m: the planner's, and the live stop distance
    double slowdown_distance = 0.02;    ///< m: the live check slows from here
  } support;
};

/// Reads a workspace YAML file (config/workspace.yaml documents the format). "" or
/// what is wrong and where: "config/workspace.yaml: objects[0] (table): size needs
/// three numbers > 0".
std::string loadWorkspace(const std::string& path, Workspace* out);
/// The same from YAML text; where names it in messages.
std::string parseWorkspace(const std::string& yaml, const std::string& where, Workspace* out);

class CollisionModel
{
public:
  struct Body
  {
    std::string name;  ///< the link's name less "_link" (base_link: "chassis"), or the world object's
    std::string link;  ///< the URDF link, or the world object's name
    Primitive shape;
    bool arm = false;     ///< moved by the arm's joints
    bool world = false;   ///< a world object (pose fixed in the frame)
    bool ground = false;  ///< the ground plane (shape unused)
    int link_index = -1;  ///< into the model's links; -1 for the world
    /// A URDF cylinder (its enclosing box) on its link's own revolute axis (the waist's
    /// turntable): posed without that joint's turn, which moves the cylinder not at all
    /// (the box would sweep its corners).
    bool axisymmetric = false;
    Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();  ///< link -> shape, or frame -> object
  };
  struct Pair
  {
    int a = 0, b = 0;      ///< bodies; a is on the arm
    bool support = false;  ///< a finger link against a support surface (Workspace::Support)
  };

  /// Reads the URDF's collision geometry below workspace.frame. arm_joints: the arm's
  /// first joint (and any other) whose links are the arm's. "" or the reason: "link
  /// 'gripper_link': its collision geometry is a mesh; give a box, cylinder or sphere".
  static std::string create(const std::string& urdf_xml, const Workspace& workspace,
                            const std::vector<std::string>& arm_joints, CollisionModel* out);

  /// The movable joints below the frame, in the order poses() takes their angles.
  const std::vector<std::string>& jointNames() const { return joint_names_; }
  /// Index into jointNames(), or -1.
  int jointIndex(const std::string& name) const;
  const std::vector<Body>& bodies() const { return bodies_; }
  const std::vector<Pair>& pairs() const { return pairs_; }
  const Workspace& workspace() const { return workspace_; }

  /// Every body's pose in the frame at joint angles q (jointNames() order, rad).
  void poses(const Eigen::VectorXd& q, std::vector<Eigen::Isometry3d>* body_poses) const;

  /// Each pair's distance at the poses. A pair whose bounding spheres are more than
  /// cutoff apart gets that lower bound (> cutoff) and no nearest points, untested.
  void distances(const std::vector<Eigen::Isometry3d>& body_poses, double cutoff, std::vector<Distance>* out) const;

  struct Contact
  {
    int pair = -1;  ///< -1: no pair within the cutoff
    Distance d;
  };
  /// The nearest pair at q, if any is within cutoff.
  Contact nearest(const Eigen::VectorXd& q, double cutoff) const;
  /// "gripper within 0.00 m of table at (0.44, 0.00, 0.00)": the point is on the second
  /// body; a negative distance (an overlap) reads as 0.00.
  std::string describe(const Contact& c) const;

private:
  struct Builder;  // create()'s steps (collision_model.cpp)
  struct Link
  {
    std::string name;
    int parent = -1;                                           ///< into links_; -1 for the frame's own link
    Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  ///< parent -> joint
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    enum class Motion
    {
      kFixed,
      kRevolute,
      kPrismatic
    } motion = Motion::kFixed;
    int joint = -1;  ///< into joint_names_ when it moves
  };
  std::vector<Link> links_;  ///< parents before children
  std::vector<std::string> joint_names_;
  std::vector<Body> bodies_;
  std::vector<Pair> pairs_;
  std::vector<double> bounding_;  ///< per body
  Workspace workspace_;
};

}  // namespace kinematics
}  // namespace servosila_engineer
