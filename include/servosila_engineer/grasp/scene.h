// The thesis's grasp scene as data (../shared/spec/grasp-thesis.md, Appendix A):
// the object and the ground-truth gripper pose by the thesis's rule. Pure; ROS-free.
#pragma once

#include <string>

namespace servosila_engineer
{
namespace grasp
{
constexpr double kTableTop = 0.435;  ///< y of the table's surface (m)

enum class ObjectType
{
  kBox,
  kCylinder,
  kGlass
};
const char* objectName(ObjectType t);
/// "box", "cylinder", "glass" -> the type; false for anything else.
bool parseObjectType(const std::string& name, ObjectType* t);

struct SceneObject
{
  ObjectType type = ObjectType::kBox;
  double height = 0.05;                       ///< box: y extent (m); cylinder 0.10 and glass 0.08 are fixed
  double length = 0.05;                       ///< box: z extent (m)
  double x = 0.25, z = 0.3;                   ///< centre on the table (m)
  double yaw = 0.0;                           ///< degrees about y (boxes)
  static constexpr double kBoxWidth = 0.025;  ///< x extent of every box (m)
};

/// A gripper pose: position (m), roll, yaw and pitch (degrees), as the thesis's files.
struct GripperPose
{
  double x = 0, y = 0, z = 0, roll = 0, yaw = 0, pitch = 0;
};

/// "" if the object fits the scene, else what is wrong: box sizes in (0, 0.3] m,
/// x and z in [0.2, 1.0] m (on the table, whose top spans 0.15..1.05), finite yaw.
std::string checkSceneObject(const SceneObject& o);

/// The y of the object's centre: the table top plus half its height.
double objectCentreY(const SceneObject& o);
/// The thesis's grasp rule: a top grasp for boxes with length >= height or height
/// < 0.09, else a side grasp (roll -90); cylinders and glasses: a side grasp.
GripperPose groundTruthGrasp(const SceneObject& o);

}  // namespace grasp
}  // namespace servosila_engineer
