// Distances between convex primitives (issue 30), ROS-free: spheres, capsules and
// boxes, each a core (a point, a segment or a box) grown by a radius, and the ground
// as a half-space. Exact for separated bodies; for overlapping ones a negative
// distance whose size grows with the overlap (a separating-axis estimate of the
// penetration), so that "deeper" can be told from "shallower". Microseconds a pair.
#pragma once

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace servosila_engineer
{
namespace kinematics
{
/// A URDF cylinder becomes the box that encloses it (exact on its flat ends and along
/// its length; its edges are at most (sqrt(2) - 1) r too far out): a margin on the safe
/// side, and boxes are the only shape with flat faces here.
struct Primitive
{
  enum class Type
  {
    kSphere,   ///< radius about the origin
    kCapsule,  ///< radius about the segment from -half_length to +half_length on z
    kBox       ///< half_extents along x, y, z
  };
  Type type = Type::kSphere;
  double radius = 0.0;                                     ///< m, sphere and capsule
  double half_length = 0.0;                                ///< m, capsule
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  ///< m, box

  static Primitive sphere(double r);
  static Primitive capsule(double r, double length);
  static Primitive box(const Eigen::Vector3d& size);
  /// The radius of the smallest sphere about the origin that holds it.
  double boundingRadius() const;
  /// "box 0.10 x 0.10 x 0.03", "sphere r 0.05", "capsule r 0.02 length 0.30".
  std::string describe() const;
};

struct Distance
{
  /// m between the surfaces; < 0: they overlap (by about that much).
  double distance = 0.0;
  /// The nearest points on a and on b (the frame of the poses). For overlapping
  /// bodies, a point of the overlap on each.
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero(), point_b = Eigen::Vector3d::Zero();
};

/// m with two decimals, as the collision messages print them ("0.03"; never "-0.00").
std::string metres(double m);

/// a at pose pa, b at pose pb (both in one frame).
Distance distance(const Primitive& a, const Eigen::Isometry3d& pa, const Primitive& b, const Eigen::Isometry3d& pb);
/// a at pose pa against the half-space z <= height (the ground below the plane z =
/// height): point_b is on the plane.
Distance distanceToGround(const Primitive& a, const Eigen::Isometry3d& pa, double height);

}  // namespace kinematics
}  // namespace servosila_engineer
