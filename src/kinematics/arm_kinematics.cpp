// The arm's kinematics (issue 22): see arm_kinematics.h.
//
// Forward kinematics is our own product of constant frames and joint rotations, built
// once from the KDL chain: KDL's Joint::pose() caches its last angle in mutable members
// (orocos-kdl 1.5), so KDL's solvers must not be shared between threads, and ours can.
//
// The inverse: the waist turns the arm's plane about the base's z axis; in that plane
// (u forward from the waist axis, v = base z) the shoulder, elbow and neck form a
// planar 3R arm whose tool direction is pitch0 + the sum of the three (signed) angles.
// For a target the waist has two branches (the plane through the target facing it,
// u > 0, or turned half a turn and reaching over backwards, u < 0), the tool's
// direction in the plane two (pitch p: pointing away, or pi - p: pointing back; both
// give asin(x_z) = p), and the shoulder/elbow pair two (elbow up or down): up to 8
// geometric solutions, each checked against the limits and by forward kinematics.
#include "servosila_engineer/kinematics/arm_kinematics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string_view>

#include <urdf/model.h>
#include <kdl/frames.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>

namespace servosila_engineer
{
namespace kinematics
{
namespace
{
constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// create(): how parallel / perpendicular the axes must be (|sin| or |cos| of the angle
// between them) and how far the tool's x axis may leave the arm's plane.
constexpr double kAxisTolerance = 1e-6;
// solve(): what a candidate must meet by forward kinematics to be a solution.
constexpr double kPositionTolerance = 1e-6;  // m
constexpr double kPitchTolerance = 1e-6;     // rad
// How far outside a (shrunk) limit a candidate may fall by rounding and be clamped.
constexpr double kLimitRounding = 1e-9;  // rad
// The nearest reachable angles: 1 rad of pitch error weighs as 0.1 m of position.
constexpr double kPitchWeight = 0.1;  // m/rad
constexpr int kRefineIterations = 60;
constexpr int kPolishIterations = 8;

Eigen::Isometry3d toEigen(const KDL::Frame& f)
{
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      t.linear()(r, c) = f.M(r, c);
    }
    t.translation()(r) = f.p(r);
  }
  return t;
}

Eigen::Vector3d toEigen(const KDL::Vector& v)
{
  return {v.x(), v.y(), v.z()};
}

std::string joinNames(const std::vector<std::string>& names)
{
  std::string s;
  for (const auto& n : names)
  {
    s += (s.empty() ? "" : ", ") + n;
  }
  return s.empty() ? "(none)" : s;
}

/// The parts, concatenated (one allocation; clang-tidy's performance checks want no
/// chains of operator+ in loops).
std::string cat(std::initializer_list<std::string_view> parts)
{
  std::string s;
  std::size_t n = 0;
  for (const auto& p : parts)
  {
    n += p.size();
  }
  s.reserve(n);
  for (const auto& p : parts)
  {
    s.append(p);
  }
  return s;
}

std::string format(const char* fmt, double a)
{
  char buf[128];
  std::snprintf(buf, sizeof(buf), fmt, a);
  return buf;
}

std::string jointLimitReason(const std::string& joint, double value, double limit, double margin)
{
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s would be at %.2f rad, beyond its limit %.2f rad (with a margin of %.2f rad)",
                joint.c_str(), value, limit, margin);
  return buf;
}

const char* urdfJointType(int type)
{
  switch (type)
  {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "of unknown type";
  }
}

/// a - b wrapped into [-pi, pi).
double angleDiff(double a, double b)
{
  double d = std::fmod(a - b + kPi, kTwoPi);
  if (d < 0)
  {
    d += kTwoPi;
  }
  return d - kPi;
}

Eigen::Vector2d rot2(double angle, const Eigen::Vector2d& v)
{
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

/// One geometric solution before the limits: the joint angles (not yet wrapped).
struct Geometric
{
  Eigen::Vector4d q;
  bool exact;  ///< false: the 2-link problem was out of reach and its cosine clamped
};

// --- ArmChain::fromUrdf's steps ---------------------------------------------------------

/// Parses urdf_xml into model and checks that it has both links. "" or the reason.
std::string parseUrdf(const std::string& urdf_xml, const std::string& base, const std::string& tip, urdf::Model* model)
{
  if (urdf_xml.find_first_not_of(" \t\r\n") == std::string::npos)
  {
    return "the URDF is empty";
  }
  if (!model->initString(urdf_xml))
  {
    return "the URDF does not parse (urdf::Model::initString failed: not well-formed XML or not a valid robot "
           "description)";
  }
  for (const std::string* name : {&base, &tip})
  {
    if (!model->getLink(*name))
    {
      return "no link '" + *name + "' in the URDF";
    }
  }
  return "";
}

/// The URDF's joints from base down to tip (the chain must not go up the tree). "" or
/// the reason.
std::string jointsFromBaseToTip(const urdf::Model& model, const std::string& base, const std::string& tip,
                                std::vector<urdf::JointConstSharedPtr>* path)
{
  for (urdf::LinkConstSharedPtr link = model.getLink(tip); link->name != base;)
  {
    if (!link->parent_joint)
    {
      return cat({"link '", tip, "' is not below '", base, "' in the URDF"});
    }
    path->push_back(link->parent_joint);
    link = model.getLink(link->parent_joint->parent_link_name);
    if (!link)
    {
      return "joint '" + path->back()->name + "' has no parent link in the URDF";
    }
  }
  std::reverse(path->begin(), path->end());
  return "";
}

/// The names of the path's movable (not fixed) joints, in order.
std::vector<std::string> movableJointNames(const std::vector<urdf::JointConstSharedPtr>& path)
{
  std::vector<std::string> movable;
  for (const auto& j : path)
  {
    if (j->type != urdf::Joint::FIXED)
    {
      movable.push_back(j->name);
    }
  }
  return movable;
}

/// Why the chain's movable joints are not the expected ones: which are missing, which
/// not expected, or else their order.
std::string jointMismatch(const std::string& base, const std::string& tip, const std::vector<std::string>& movable,
                          const std::vector<std::string>& joints)
{
  std::string detail;
  std::vector<std::string> missing, extra;
  for (const auto& n : joints)
  {
    if (std::find(movable.begin(), movable.end(), n) == movable.end())
    {
      missing.push_back(n);
    }
  }
  for (const auto& n : movable)
  {
    if (std::find(joints.begin(), joints.end(), n) == joints.end())
    {
      extra.push_back(n);
    }
  }
  if (!missing.empty())
  {
    detail += "missing " + joinNames(missing);
  }
  if (!extra.empty())
  {
    detail += std::string(detail.empty() ? "" : "; ") + "not expected " + joinNames(extra);
  }
  if (detail.empty())
  {
    detail = "in another order";
  }
  return "the chain " + base + " -> " + tip + " has joints " + joinNames(movable) + "; expected " + joinNames(joints) +
         " (" + detail + ")";
}

/// Every movable joint's limits (rad), in order. "" or why a joint has none to use: it
/// is not revolute, or has no limits or an empty or invalid range.
std::string revoluteLimits(const std::vector<urdf::JointConstSharedPtr>& path, std::vector<JointLimits>* limits)
{
  for (const auto& j : path)
  {
    if (j->type == urdf::Joint::FIXED)
    {
      continue;
    }
    if (j->type == urdf::Joint::CONTINUOUS)
    {
      return "joint '" + j->name + "' is continuous: it needs limits";
    }
    if (j->type != urdf::Joint::REVOLUTE)
    {
      return "joint '" + j->name + "' is " + urdfJointType(j->type) + ": only revolute joints are supported";
    }
    if (!j->limits)
    {
      return "joint '" + j->name + "' has no limits";
    }
    JointLimits l;
    l.lower = j->limits->lower;
    l.upper = j->limits->upper;
    if (!std::isfinite(l.lower) || !std::isfinite(l.upper) || !(l.lower < l.upper))
    {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "%g .. %g", l.lower, l.upper);
      return "joint '" + j->name + "' has an empty or invalid range " + buf;
    }
    limits->push_back(l);
  }
  return "";
}

/// KDL's chain folded into our forward kinematics (ArmChain's fixed_ and axes_), its
/// movable joints checked against the URDF's. "" or the reason.
std::string foldChain(const KDL::Chain& chain, const std::string& base, const std::string& tip,
                      const std::vector<std::string>& joints, std::vector<Eigen::Isometry3d>* fixed,
                      std::vector<Eigen::Vector3d>* axes)
{
  // Our forward kinematics: for a segment whose joint turns about axis a through point
  // o (both in the segment's start frame), pose(q) = Trans(o) Rot(a, q) Trans(-o) *
  // FrameToTip, as KDL's Segment::pose.
  Eigen::Isometry3d acc = Eigen::Isometry3d::Identity();
  std::size_t index = 0;
  for (const KDL::Segment& seg : chain.segments)
  {
    const KDL::Joint& j = seg.getJoint();
    const Eigen::Isometry3d to_tip = toEigen(seg.getFrameToTip());
    if (j.getType() == KDL::Joint::Fixed)
    {
      acc = acc * to_tip;
      continue;
    }
    if (j.getType() != KDL::Joint::RotAxis && j.getType() != KDL::Joint::RotX && j.getType() != KDL::Joint::RotY &&
        j.getType() != KDL::Joint::RotZ)
    {
      return "joint '" + j.getName() + "' is " + j.getTypeName() + " in KDL: only revolute joints are supported";
    }
    if (index >= joints.size() || j.getName() != joints[index])
    {
      return cat({"KDL's chain ", base, " -> ", tip, " does not have the URDF's joints (at '", j.getName(), "')"});
    }
    const Eigen::Vector3d origin = toEigen(j.JointOrigin());
    const Eigen::Vector3d axis = toEigen(j.JointAxis());
    if (!(axis.norm() > 1e-9))
    {
      return "joint '" + j.getName() + "' has no axis";
    }
    acc = acc * Eigen::Translation3d(origin);
    fixed->push_back(acc);
    axes->push_back(axis.normalized());
    acc = Eigen::Translation3d(-origin) * to_tip;
    ++index;
  }
  fixed->push_back(acc);
  if (index != joints.size())
  {
    return "KDL's chain " + base + " -> " + tip + " has " + std::to_string(index) + " movable joints, the URDF " +
           std::to_string(joints.size());
  }
  return "";
}

// --- ArmIk::create's steps --------------------------------------------------------------

/// Why the chain and margin make no ArmIk, before its geometry: not 4 joints, a margin
/// that is not finite and >= 0, or a joint the margin leaves no range. "" if none.
std::string unusableChain(const ArmChain& chain, double limit_margin)
{
  if (chain.size() != 4)
  {
    return "the arm needs 4 joints (waist, then three about one horizontal axis); the chain " + chain.base() + " -> " +
           chain.tip() + " has " + std::to_string(chain.size());
  }
  if (!std::isfinite(limit_margin) || limit_margin < 0)
  {
    return format("the limit margin must be finite and >= 0 rad, not %g", limit_margin);
  }
  for (std::size_t i = 0; i < 4; ++i)
  {
    const JointLimits& l = chain.limits()[i];
    if (!(l.upper - l.lower > 2 * limit_margin))
    {
      char buf[160];
      std::snprintf(buf, sizeof(buf), " (%.4f .. %.4f rad) has no range left with a margin of %.4f rad", l.lower,
                    l.upper, limit_margin);
      return "joint '" + chain.jointNames()[i] + "'" + buf;
    }
  }
  return "";
}

/// The 4 joints' axes (unit) and points in the base frame at q = 0, and the tool's pose.
struct ZeroPose
{
  Eigen::Vector3d axes[4], points[4];
  Eigen::Isometry3d tool = Eigen::Isometry3d::Identity();
};

ZeroPose zeroPose(const ArmChain& chain)
{
  // The joints' axes and points in the base frame at q = 0, from KDL's own segment
  // frames (on a copy of the chain: KDL's Joint::pose() writes its cache).
  ZeroPose zp;
  // NOLINTNEXTLINE(performance-unnecessary-copy-initialization): a copy on purpose, see above.
  const KDL::Chain kdl = chain.kdlChain();
  KDL::Frame f = KDL::Frame::Identity();
  int j = 0;
  for (const KDL::Segment& seg : kdl.segments)
  {
    if (seg.getJoint().getType() != KDL::Joint::Fixed)
    {
      zp.axes[j] = toEigen(f.M * seg.getJoint().JointAxis()).normalized();
      zp.points[j] = toEigen(f * seg.getJoint().JointOrigin());
      ++j;
    }
    f = f * seg.pose(0.0);
  }
  zp.tool = toEigen(f);
  return zp;
}

/// Why the arm at q = 0 is not a waist about the base's z axis, then three joints about
/// one axis perpendicular to it, with the tool's approach (x) axis in their plane. ""
/// if it is.
std::string armStructureProblem(const ArmChain& chain, const ZeroPose& zp)
{
  const std::vector<std::string>& names = chain.jointNames();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  if (zp.axes[0].cross(z).norm() > kAxisTolerance)
  {
    return "the first joint '" + names[0] + "' does not turn about the base's z axis";
  }
  const Eigen::Vector3d n = zp.axes[1];
  if (std::abs(n.dot(z)) > kAxisTolerance)
  {
    return "joint '" + names[1] + "' does not turn about an axis perpendicular to '" + names[0] + "''s";
  }
  for (int i = 2; i < 4; ++i)
  {
    if (zp.axes[i].cross(n).norm() > kAxisTolerance)
    {
      return "joint '" + names[i] + "' does not turn about an axis parallel to '" + names[1] + "''s";
    }
  }
  const Eigen::Vector3d x_tool = zp.tool.linear().col(0);
  if (std::abs(x_tool.dot(n)) > kAxisTolerance)
  {
    return "the tool's approach (x) axis of '" + chain.tip() +
           "' leaves the arm's plane (it is not perpendicular to '" + names[1] + "''s axis)";
  }
  return "";
}

// --- ArmIk::solve's steps ---------------------------------------------------------------

/// Why solve() cannot take the request: no arm, a non-finite target or seed, a seed of
/// the wrong size, a pitch outside asin's range. "" if it can.
std::string invalidRequest(std::size_t arm_joints, const ArmTarget& target, const Eigen::VectorXd& seed)
{
  if (arm_joints != 4)
  {
    return "the solver has no arm (ArmIk::create was not called or failed)";
  }
  if (!target.position.allFinite() || !std::isfinite(target.pitch))
  {
    return "the target is not finite";
  }
  if (seed.size() != 4)
  {
    return "the seed has " + std::to_string(seed.size()) + " joint angles; the arm has 4";
  }
  if (!seed.allFinite())
  {
    return "the seed is not finite";
  }
  if (std::abs(target.pitch) > kPi / 2 + 1e-9)
  {
    return format("the pitch %.4f rad is outside -pi/2 .. pi/2 (asin's range)", target.pitch);
  }
  return "";
}

/// A geometric solution's joint angles wrapped by 2 pi into the (shrunk) limits.
struct LimitWraps
{
  // Every joint's in-range wraps by 2 pi (at most two when a range exceeds 2 pi).
  double options[4][2];
  int n_options[4];
  Eigen::Vector4d nearest;  // the wraps nearest the ranges, for the reason and a start
  double violation = 0.0;   // rad, how far outside its range, summed over the joints
  int worst = -1;           // the joint furthest outside; -1: every joint has a wrap within
  double worst_by = 0.0;    // rad

  int combinations() const { return n_options[0] * n_options[1] * n_options[2] * n_options[3]; }
  /// The c-th combination of the joints' in-range wraps.
  Eigen::Vector4d combination(int c) const
  {
    Eigen::Vector4d q;
    for (int i = 0, rest = c; i < 4; ++i)
    {
      q[i] = options[i][rest % n_options[i]];
      rest /= n_options[i];
    }
    return q;
  }
};

LimitWraps wrapIntoLimits(const Eigen::Vector4d& q, const double* lower, const double* upper)
{
  LimitWraps w;
  for (int i = 0; i < 4; ++i)
  {
    w.n_options[i] = 0;
    const double v = q[i];
    const double k_lo = std::ceil((lower[i] - kLimitRounding - v) / kTwoPi);
    const double k_hi = std::floor((upper[i] + kLimitRounding - v) / kTwoPi);
    for (double k = k_lo; k <= k_hi && w.n_options[i] < 2; k += 1.0)
    {
      w.options[i][w.n_options[i]++] = std::clamp(v + k * kTwoPi, lower[i], upper[i]);
    }
    if (w.n_options[i] > 0)
    {
      w.nearest[i] = w.options[i][0];
      continue;
    }
    // Outside: the wrap nearest the range (below it at k_hi, above at k_lo).
    const double below = v + k_hi * kTwoPi, above = v + k_lo * kTwoPi;
    const bool use_below = lower[i] - below <= above - upper[i];
    w.nearest[i] = use_below ? below : above;
    const double by = use_below ? lower[i] - below : above - upper[i];
    w.violation += by;
    if (by > w.worst_by)
    {
      w.worst_by = by;
      w.worst = i;
    }
  }
  return w;
}

/// Whether the tool's pose by forward kinematics misses the target by a tolerance.
bool missesTarget(const Eigen::Isometry3d& fk, const ArmTarget& t)
{
  return (fk.translation() - t.position).norm() >= kPositionTolerance ||
         std::abs(approachPitch(fk) - t.pitch) >= kPitchTolerance;
}
}  // namespace

// --- ArmChain ----------------------------------------------------------------------------

std::string ArmChain::fromUrdf(const std::string& urdf_xml, const std::string& base, const std::string& tip,
                               const std::vector<std::string>& joints, ArmChain* out)
{
  if (out == nullptr)
  {
    return "no ArmChain to fill";
  }
  urdf::Model model;
  std::string why = parseUrdf(urdf_xml, base, tip, &model);
  if (!why.empty())
  {
    return why;
  }
  std::vector<urdf::JointConstSharedPtr> path;
  why = jointsFromBaseToTip(model, base, tip, &path);
  if (!why.empty())
  {
    return why;
  }
  const std::vector<std::string> movable = movableJointNames(path);
  if (movable != joints)
  {
    return jointMismatch(base, tip, movable, joints);
  }
  std::vector<JointLimits> limits;
  why = revoluteLimits(path, &limits);
  if (!why.empty())
  {
    return why;
  }

  KDL::Tree tree;
  if (!kdl_parser::treeFromUrdfModel(model, tree))
  {
    return "kdl_parser could not make a KDL tree of the URDF";
  }
  ArmChain c;
  if (!tree.getChain(base, tip, c.chain_))
  {
    return "KDL has no chain " + base + " -> " + tip;
  }
  why = foldChain(c.chain_, base, tip, joints, &c.fixed_, &c.axes_);
  if (!why.empty())
  {
    return why;
  }
  c.names_ = joints;
  c.limits_ = std::move(limits);
  c.base_ = base;
  c.tip_ = tip;
  *out = std::move(c);
  return "";
}

Eigen::Isometry3d ArmChain::forwardImpl(const double* q, Eigen::Vector3d* axes, Eigen::Vector3d* points) const
{
  Eigen::Isometry3d t = fixed_.empty() ? Eigen::Isometry3d::Identity() : fixed_[0];
  for (std::size_t i = 0; i < axes_.size(); ++i)
  {
    if (axes != nullptr)
    {
      axes[i] = t.linear() * axes_[i];
      points[i] = t.translation();
    }
    t = t * Eigen::AngleAxisd(q[i], axes_[i]) * fixed_[i + 1];
  }
  return t;
}

Eigen::Isometry3d ArmChain::forward(const Eigen::VectorXd& q) const
{
  if (static_cast<std::size_t>(q.size()) != size())
  {
    throw std::invalid_argument("ArmChain::forward: " + std::to_string(q.size()) + " joint angles for a chain of " +
                                std::to_string(size()) + " joints");
  }
  return forwardImpl(q.data(), nullptr, nullptr);
}

bool ArmChain::withinLimits(const Eigen::VectorXd& q, double margin) const
{
  if (static_cast<std::size_t>(q.size()) != size() || !std::isfinite(margin))
  {
    return false;
  }
  for (std::size_t i = 0; i < size(); ++i)
  {
    if (!std::isfinite(q[i]) || q[i] < limits_[i].lower + margin || q[i] > limits_[i].upper - margin)
    {
      return false;
    }
  }
  return true;
}

// --- free functions --------------------------------------------------------------------

double approachPitch(const Eigen::Isometry3d& tool)
{
  return std::asin(std::clamp(tool.linear()(2, 0), -1.0, 1.0));
}

Eigen::Quaterniond toolOrientation(double azimuth, double pitch)
{
  return Eigen::Quaterniond(Eigen::AngleAxisd(azimuth, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitY()));
}

const char* ikStatusName(IkStatus s)
{
  switch (s)
  {
    case IkStatus::kSolved:
      return "solved";
    case IkStatus::kOutOfReach:
      return "out_of_reach";
    case IkStatus::kJointLimit:
      return "joint_limit";
    case IkStatus::kBadTarget:
      return "bad_target";
  }
  return "unknown";
}

// --- ArmIk ------------------------------------------------------------------------------

std::string ArmIk::create(const ArmChain& chain, double limit_margin, ArmIk* out)
{
  if (out == nullptr)
  {
    return "no ArmIk to fill";
  }
  std::string why = unusableChain(chain, limit_margin);
  if (!why.empty())
  {
    return why;
  }
  const ZeroPose zp = zeroPose(chain);
  why = armStructureProblem(chain, zp);
  if (!why.empty())
  {
    return why;
  }
  const auto& axes = zp.axes;
  const auto& points = zp.points;
  const Eigen::Isometry3d& tool = zp.tool;
  const std::vector<std::string>& names = chain.jointNames();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d n = axes[1];
  const Eigen::Vector3d x_tool = tool.linear().col(0);

  ArmIk ik;
  Planar& p = ik.planar_;
  const Eigen::Vector3d u0 = z.cross(n).normalized();  // forward in the plane; n x u0 = z
  p.waist_xy = points[0].head<2>();
  p.waist_z = points[0].z();
  p.azimuth0 = std::atan2(u0.y(), u0.x());
  p.sign[0] = axes[0].dot(z) > 0 ? 1.0 : -1.0;
  for (int i = 1; i < 4; ++i)
  {
    p.sign[i] = axes[i].dot(n) > 0 ? 1.0 : -1.0;
  }
  // Rotations about axes parallel to n keep every point's n component: the tool's is
  // the plane's one lateral offset from the waist axis.
  p.lateral = (tool.translation() - points[0]).dot(n);
  auto inPlane = [&](const Eigen::Vector3d& x) -> Eigen::Vector2d { return {(x - points[0]).dot(u0), x.z()}; };
  p.shoulder = inPlane(points[1]);
  p.elbow = inPlane(points[2]);
  p.neck = inPlane(points[3]);
  p.tool = inPlane(tool.translation());
  p.pitch0 = std::atan2(x_tool.z(), x_tool.dot(u0));
  const Eigen::Vector2d l1 = p.elbow - p.shoulder, l2 = p.neck - p.elbow;
  p.len1 = l1.norm();
  p.len2 = l2.norm();
  if (p.len1 < 1e-6 || p.len2 < 1e-6)
  {
    return "joints '" + names[1] + "', '" + names[2] + "' and '" + names[3] +
           "' need two links of nonzero length between their axes";
  }
  p.dir1 = std::atan2(l1.y(), l1.x());
  p.dir2 = std::atan2(l2.y(), l2.x());
  p.neck_to_tool = p.tool - p.neck;
  for (int i = 0; i < 4; ++i)
  {
    ik.lower_[i] = chain.limits()[i].lower + limit_margin;
    ik.upper_[i] = chain.limits()[i].upper - limit_margin;
  }
  ik.chain_ = chain;
  ik.margin_ = limit_margin;
  *out = std::move(ik);
  return "";
}

double ArmIk::residual(const ArmTarget& target, const Eigen::Vector4d& q, Eigen::Vector4d* e,
                       Eigen::Matrix4d* jacobian) const
{
  Eigen::Vector3d axes[4], points[4];
  const Eigen::Isometry3d t = chain_.forwardImpl(q.data(), axes, points);
  const Eigen::Vector3d p = t.translation();
  e->head<3>() = target.position - p;
  // The tool's direction in the arm's plane; its pitch is asin(sin(phi)), so the pitch
  // error is phi's distance to the nearer of p and pi - p.
  const double phi = planar_.pitch0 + planar_.sign[1] * q[1] + planar_.sign[2] * q[2] + planar_.sign[3] * q[3];
  const double d1 = angleDiff(target.pitch, phi), d2 = angleDiff(kPi - target.pitch, phi);
  (*e)[3] = kPitchWeight * (std::abs(d1) <= std::abs(d2) ? d1 : d2);
  if (jacobian != nullptr)
  {
    for (int i = 0; i < 4; ++i)
    {
      jacobian->block<3, 1>(0, i) = axes[i].cross(p - points[i]);
      (*jacobian)(3, i) = i == 0 ? 0.0 : kPitchWeight * planar_.sign[i];
    }
  }
  return e->squaredNorm();
}

double ArmIk::refine(const ArmTarget& target, Eigen::Vector4d* q, int max_iterations) const
{
  for (int i = 0; i < 4; ++i)
  {
    (*q)[i] = std::clamp((*q)[i], lower_[i], upper_[i]);
  }
  Eigen::Vector4d e, e_new;
  Eigen::Matrix4d j;
  double cost = residual(target, *q, &e, &j);
  double lambda = 1e-3;
  for (int it = 0; it < max_iterations && cost > 1e-26; ++it)
  {
    const Eigen::Vector4d g = j.transpose() * e;  // the descent direction of cost
    Eigen::Matrix4d a = j.transpose() * j;
    Eigen::Vector4d b = g;
    // Joints at a limit that the step would push beyond it stay there.
    for (int i = 0; i < 4; ++i)
    {
      const bool stuck = ((*q)[i] <= lower_[i] && g[i] < 0) || ((*q)[i] >= upper_[i] && g[i] > 0);
      if (stuck)
      {
        a.row(i).setZero();
        a.col(i).setZero();
        a(i, i) = 1.0;
        b[i] = 0.0;
      }
      else
      {
        a(i, i) += lambda * (a(i, i) + 1e-6);
      }
    }
    const Eigen::Vector4d dq = a.ldlt().solve(b);
    Eigen::Vector4d q_new = *q + dq;
    for (int i = 0; i < 4; ++i)
    {
      q_new[i] = std::clamp(q_new[i], lower_[i], upper_[i]);
    }
    Eigen::Matrix4d j_new;
    const double cost_new = residual(target, q_new, &e_new, &j_new);
    if (cost_new < cost)
    {
      const double gain = cost - cost_new;
      const double step = (q_new - *q).norm();
      *q = q_new;
      e = e_new;
      j = j_new;
      cost = cost_new;
      lambda = std::max(lambda / 4, 1e-12);
      if (gain <= 1e-12 * cost || step < 1e-13)
      {
        break;  // converged (or no longer improving)
      }
    }
    else
    {
      lambda *= 8;
      if (lambda > 1e10)
      {
        break;
      }
    }
  }
  return cost;
}

/// solve()'s geometric solutions before the limits (up to 8), and when one is out of
/// reach, by how much.
struct ArmIk::Candidates
{
  Geometric geo[8];
  int n_geo = 0;
  double reach_miss = std::numeric_limits<double>::infinity();  // m, > 0: out of reach
  bool reach_too_close = false;
  bool skipped_backward = false;  // with t.outward: candidates left out for pointing back

  /// A 2-link problem missed by `by` (m) in the plane, and by lateral_miss (m) sideways.
  void missed(double by, double lateral_miss, bool too_close)
  {
    const double total = std::hypot(by, lateral_miss);
    if (total < reach_miss)
    {
      reach_miss = total;
      reach_too_close = too_close;
    }
  }
};

/// solve()'s choice: the solution within the limits nearest the seed (best_distance
/// finite), else what stood in the way, and where to start the nearest reachable angles.
struct ArmIk::Choice
{
  Eigen::Vector4d best = Eigen::Vector4d::Zero();
  double best_distance = std::numeric_limits<double>::infinity();
  bool any_exact = false;
  double least_violation = std::numeric_limits<double>::infinity();
  int violated_joint = -1;
  double violated_value = 0.0, violated_limit = 0.0;
  Eigen::Vector4d starts[9];
  int n_starts = 0;
};

IkResult ArmIk::solve(const ArmTarget& target, const Eigen::VectorXd& seed) const
{
  IkResult res;
  res.reason = invalidRequest(chain_.size(), target, seed);
  if (!res.reason.empty())
  {
    return res;
  }
  ArmTarget t = target;
  t.pitch = std::clamp(t.pitch, -kPi / 2, kPi / 2);

  // --- the geometric solutions ---
  Candidates candidates;
  geometricCandidates(t, seed, &candidates);

  // --- into the limits, checked, the nearest to the seed ---
  const Eigen::Vector4d seed4 = seed;
  Choice choice;
  chooseNearest(t, seed4, candidates, &choice);
  if (std::isfinite(choice.best_distance))
  {
    res.status = IkStatus::kSolved;
    res.q = choice.best;
    measureErrors(t, choice.best, &res);
    return res;
  }

  explainFailure(candidates, choice, &res);
  refineNearestReachable(t, seed4, &choice);
  res.q = choice.best;
  measureErrors(t, choice.best, &res);
  return res;
}

void ArmIk::geometricCandidates(const ArmTarget& t, const Eigen::VectorXd& seed, Candidates* out) const
{
  const Planar& p = planar_;
  const Eigen::Vector2d rel = t.position.head<2>() - p.waist_xy;
  const double r2 = rel.squaredNorm(), d = p.lateral;
  const double u_abs = std::sqrt(std::max(0.0, r2 - d * d));
  // Inside the cylinder that the plane's lateral offset sweeps, no azimuth puts the
  // plane through the target: it misses by that much sideways at best (at u = 0).
  const double lateral_miss = r2 < d * d ? std::abs(d) - std::sqrt(r2) : 0.0;
  const double seed_azimuth = p.azimuth0 + p.sign[0] * std::clamp(seed[0], lower_[0], upper_[0]);
  for (int branch = 0; branch < 2; ++branch)
  {
    const double u = branch == 0 ? u_abs : -u_abs;
    // The plane's forward axis U(a) = (cos a, sin a) and normal N(a) = (sin a, -cos a):
    // u U(a) + d N(a) = rel, i.e. rel = R(a) (u, -d).
    double azimuth;
    if (u_abs < 1e-12 && std::abs(d) < 1e-12)
    {
      azimuth = seed_azimuth + (branch == 0 ? 0.0 : kPi);  // on the waist axis: any azimuth
    }
    else
    {
      azimuth = std::atan2(rel.y(), rel.x()) - std::atan2(-d, u);
    }
    const double waist = p.sign[0] * (azimuth - p.azimuth0);
    const Eigen::Vector2d tool(u, t.position.z());
    for (int face = 0; face < 2; ++face)
    {
      const double phi = face == 0 ? t.pitch : kPi - t.pitch;
      if (face == 1 && std::abs(angleDiff(phi, t.pitch)) < 1e-12)
      {
        break;  // straight up or down: one direction
      }
      if (t.outward && std::cos(phi) * u < -1e-9)
      {
        out->skipped_backward = true;
        continue;  // the approach would point back towards the waist axis
      }
      addElbowSolutions(waist, tool, phi, lateral_miss, out);
    }
  }
}

void ArmIk::addElbowSolutions(double waist, const Eigen::Vector2d& tool, double phi, double lateral_miss,
                              Candidates* out) const
{
  const Planar& p = planar_;
  const double sum = phi - p.pitch0;  // of the three signed pitch angles
  const Eigen::Vector2d wrist = tool - rot2(sum, p.neck_to_tool);
  const Eigen::Vector2d sw = wrist - p.shoulder;
  const double dist = sw.norm();
  double c = (dist * dist - p.len1 * p.len1 - p.len2 * p.len2) / (2 * p.len1 * p.len2);
  bool exact = true;
  if (c > 1.0)
  {
    out->missed(dist - (p.len1 + p.len2), lateral_miss, false);
    exact = false;
  }
  else if (c < -1.0)
  {
    out->missed(std::abs(p.len1 - p.len2) - dist, lateral_miss, true);
    exact = false;
  }
  else if (lateral_miss > 0)
  {
    out->missed(0.0, lateral_miss, true);
    exact = false;
  }
  c = std::clamp(c, -1.0, 1.0);
  const double gamma0 = std::acos(c);
  for (int elbow = 0; elbow < 2; ++elbow)
  {
    const double gamma = elbow == 0 ? gamma0 : -gamma0;  // link 2's angle from link 1
    if (elbow == 1 && gamma0 < 1e-12)
    {
      break;
    }
    const double a1 =
        std::atan2(sw.y(), sw.x()) - std::atan2(p.len2 * std::sin(gamma), p.len1 + p.len2 * std::cos(gamma));
    const double s1 = a1 - p.dir1;
    const double s2 = gamma - (p.dir2 - p.dir1);
    const double s3 = sum - s1 - s2;
    out->geo[out->n_geo++] = {Eigen::Vector4d(waist, p.sign[1] * s1, p.sign[2] * s2, p.sign[3] * s3), exact};
  }
}

void ArmIk::chooseNearest(const ArmTarget& t, const Eigen::Vector4d& seed4, const Candidates& candidates,
                          Choice* choice) const
{
  for (int g = 0; g < candidates.n_geo; ++g)
  {
    const Geometric& geo = candidates.geo[g];
    choice->any_exact = choice->any_exact || geo.exact;
    const LimitWraps w = wrapIntoLimits(geo.q, lower_, upper_);
    if (geo.exact && w.worst >= 0 && w.violation < choice->least_violation)
    {
      choice->least_violation = w.violation;
      choice->violated_joint = w.worst;
      choice->violated_value = w.nearest[w.worst];
      choice->violated_limit = w.nearest[w.worst] < lower_[w.worst] ? lower_[w.worst] : upper_[w.worst];
    }
    if (choice->n_starts < 8)
    {
      choice->starts[choice->n_starts++] = w.nearest;
    }
    if (!geo.exact || w.worst >= 0)
    {
      continue;
    }
    for (int c = 0; c < w.combinations(); ++c)
    {
      Eigen::Vector4d q = w.combination(c);
      const double distance = (q - seed4).squaredNorm();
      if (distance >= choice->best_distance)
      {
        continue;
      }
      if (!meetsTarget(t, &q))
      {
        continue;
      }
      choice->best = q;
      choice->best_distance = distance;
    }
  }
}

bool ArmIk::meetsTarget(const ArmTarget& t, Eigen::Vector4d* q) const
{
  const Eigen::Isometry3d fk = chain_.forwardImpl(q->data(), nullptr, nullptr);
  if (missesTarget(fk, t))
  {
    // Rounding near a singularity: a few Gauss-Newton steps, then the check again.
    refine(t, q, kPolishIterations);
    const Eigen::Isometry3d fk2 = chain_.forwardImpl(q->data(), nullptr, nullptr);
    if (missesTarget(fk2, t))
    {
      return false;
    }
  }
  return true;
}

void ArmIk::explainFailure(const Candidates& candidates, const Choice& choice, IkResult* res) const
{
  if (choice.any_exact)
  {
    res->status = IkStatus::kJointLimit;
    if (choice.violated_joint >= 0)
    {
      res->reason = jointLimitReason(chain_.jointNames()[choice.violated_joint], choice.violated_value,
                                     choice.violated_limit, margin_);
    }
    else
    {
      res->reason = "no solution within the limits passed the forward kinematics check";
    }
  }
  else
  {
    res->status = IkStatus::kOutOfReach;
    res->reason = !std::isfinite(candidates.reach_miss) && candidates.skipped_backward
                      ? std::string("reachable only with the approach pointing back towards the robot")
                      : format(candidates.reach_too_close ? "too close by %.1f cm" : "out of reach by %.1f cm",
                               100.0 * candidates.reach_miss);
  }
}

void ArmIk::refineNearestReachable(const ArmTarget& t, const Eigen::Vector4d& seed4, Choice* choice) const
{
  // The nearest reachable angles within the limits, from every candidate and the seed.
  choice->starts[choice->n_starts++] = seed4;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int s = 0; s < choice->n_starts; ++s)
  {
    Eigen::Vector4d q = choice->starts[s];
    const double cost = refine(t, &q, kRefineIterations);
    if (cost < best_cost)
    {
      best_cost = cost;
      choice->best = q;
    }
  }
}

void ArmIk::measureErrors(const ArmTarget& t, const Eigen::Vector4d& q, IkResult* res) const
{
  const Eigen::Isometry3d fk = chain_.forwardImpl(q.data(), nullptr, nullptr);
  res->position_error = (fk.translation() - t.position).norm();
  res->pitch_error = std::abs(approachPitch(fk) - t.pitch);
}

}  // namespace kinematics
}  // namespace servosila_engineer
