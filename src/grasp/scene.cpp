#include "servosila_engineer/grasp/scene.h"

#include <cmath>

namespace servosila_engineer
{
namespace grasp
{
namespace
{
constexpr double kCylinderRadius = 0.015, kCylinderHeight = 0.10;
constexpr double kGlassScale = 0.025, kGlassHeight = 0.08;
constexpr double kDegToRad = M_PI / 180.0;  // the thesis wrote 3.14 / 180: < 0.1 mm here

}  // namespace

const char* objectName(ObjectType t)
{
  switch (t)
  {
    case ObjectType::kBox:
      return "box";
    case ObjectType::kCylinder:
      return "cylinder";
    case ObjectType::kGlass:
      return "glass";
  }
  return "?";
}

bool parseObjectType(const std::string& name, ObjectType* t)
{
  if (name == "box")
    *t = ObjectType::kBox;
  else if (name == "cylinder")
    *t = ObjectType::kCylinder;
  else if (name == "glass")
    *t = ObjectType::kGlass;
  else
    return false;
  return true;
}

std::string checkSceneObject(const SceneObject& o)
{
  const auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  const auto size = [](double v) { return std::isfinite(v) && v > 0.0 && v <= 0.3; };
  if (o.type == ObjectType::kBox && !size(o.height))
    return "box height " + std::to_string(o.height) + " m is not in (0, 0.3]";
  if (o.type == ObjectType::kBox && !size(o.length))
    return "box length " + std::to_string(o.length) + " m is not in (0, 0.3]";
  if (!in(o.x, 0.2, 1.0) || !in(o.z, 0.2, 1.0))
    return "position x " + std::to_string(o.x) + ", z " + std::to_string(o.z) + " m is not on the table ([0.2, 1.0])";
  if (!std::isfinite(o.yaw))
    return "yaw is not finite";
  return std::string();
}

double objectCentreY(const SceneObject& o)
{
  switch (o.type)
  {
    case ObjectType::kBox:
      return kTableTop + o.height / 2.0;
    case ObjectType::kCylinder:
      return kTableTop + kCylinderHeight / 2.0;
    case ObjectType::kGlass:
      return kTableTop + kGlassHeight / 2.0;
  }
  return kTableTop;
}

GripperPose groundTruthGrasp(const SceneObject& o)
{
  GripperPose g;
  const double yaw = o.type == ObjectType::kBox ? o.yaw : 0.0;
  g.yaw = yaw;
  const double s = std::sin(yaw * kDegToRad), c = std::cos(yaw * kDegToRad);
  if (o.type == ObjectType::kBox)
  {
    const double y = objectCentreY(o);
    if (o.length >= o.height || o.height < 0.09)
    {
      g.x = o.x;
      g.y = y + 0.4 * o.height + 0.04;
      g.z = o.z;
      g.roll = 0.0;
    }
    else
    {
      const double reach = 0.4 * o.length + 0.04;
      g.x = o.x - reach * s;
      g.y = y;
      g.z = o.z - reach * c;
      g.roll = -90.0;
    }
    return g;
  }
  // Appendix A places a cylinder's or glass's reference point at its top (yTr =
  // table + height) and grasps at yTr - height / 2: the middle of its height.
  const bool cylinder = o.type == ObjectType::kCylinder;
  const double height = cylinder ? kCylinderHeight : kGlassHeight;
  const double radius = cylinder ? kCylinderRadius : kGlassScale;
  g.x = o.x - (radius * 0.4 + 0.04) * s;
  g.y = kTableTop + height / 2.0;
  // The cylinder's "+ 0.0041 / 2.0" is the thesis's own, in Appendix A's cylinder
  // branch ("zgr=zTr- (xsc*0.4+0.04) *cos (yawobj*3.14/180)+0.0041/2.0;", the source
  // document in ../shared/seeds/); the thesis does not say why. The glass has none.
  g.z = o.z - (radius * 0.4 + 0.04) * c + (cylinder ? 0.0041 / 2.0 : 0.0);
  g.roll = -90.0;
  return g;
}

}  // namespace grasp
}  // namespace servosila_engineer
