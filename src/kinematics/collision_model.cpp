#include "servosila_engineer/kinematics/collision_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include <urdf/model.h>
#include <yaml-cpp/yaml.h>

namespace servosila_engineer
{
namespace kinematics
{
namespace
{
Eigen::Isometry3d isometry(const urdf::Pose& p)
{
  double x = 0, y = 0, z = 0, w = 1;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

std::string bodyName(const std::string& link)
{
  if (link == "base_link")
    return "chassis";
  const std::string suffix = "_link";
  if (link.size() > suffix.size() && link.compare(link.size() - suffix.size(), suffix.size(), suffix) == 0)
    return link.substr(0, link.size() - suffix.size());
  return link;
}

/// A URDF collision geometry as a primitive. "" or why not.
std::string primitiveOf(const urdf::Geometry& g, const std::string& link, Primitive* out)
{
  const std::string where = "link '" + link + "': ";
  if (g.type == urdf::Geometry::BOX)
  {
    const auto& b = static_cast<const urdf::Box&>(g);
    *out = Primitive::box(Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z));
    if (!(out->half_extents.minCoeff() >= 0.0) || !out->half_extents.allFinite())
      return where + "a box with a negative or non-finite size";
    return "";
  }
  if (g.type == urdf::Geometry::CYLINDER)
  {
    const auto& c = static_cast<const urdf::Cylinder&>(g);
    if (!(c.radius >= 0.0 && c.length >= 0.0 && std::isfinite(c.radius) && std::isfinite(c.length)))
      return where + "a cylinder with a negative or non-finite size";
    *out = Primitive::box(Eigen::Vector3d(2.0 * c.radius, 2.0 * c.radius, c.length));
    return "";
  }
  if (g.type == urdf::Geometry::SPHERE)
  {
    const auto& s = static_cast<const urdf::Sphere&>(g);
    if (!(s.radius >= 0.0 && std::isfinite(s.radius)))
      return where + "a sphere with a negative or non-finite radius";
    *out = Primitive::sphere(s.radius);
    return "";
  }
  return where + "its collision geometry is a mesh; give a box, cylinder or sphere";
}

// --- the workspace file ------------------------------------------------------------

bool numbers(const YAML::Node& n, std::size_t count, std::vector<double>* out)
{
  if (!n || !n.IsSequence() || n.size() != count)
    return false;
  out->clear();
  for (const auto& v : n)
  {
    double x = 0.0;
    try
    {
      x = v.as<double>();
    }
    catch (const YAML::Exception&)
    {
      return false;
    }
    if (!std::isfinite(x))
      return false;
    out->push_back(x);
  }
  return true;
}

std::string parseObject(const YAML::Node& o, const std::string& where, WorldObject* w)
{
  if (!o.IsMap() || !o["name"])
    return where + ": needs a name";
  w->name = o["name"].as<std::string>();
  const std::string at = where + " (" + w->name + ")";
  std::vector<double> v;
  if (!numbers(o["xyz"], 3, &v))
    return at + ": xyz needs three numbers (m, the centre in the workspace's frame)";
  w->pose = Eigen::Isometry3d::Identity();
  w->pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  double yaw = 0.0;
  if (o["yaw"])
    yaw = o["yaw"].as<double>();
  if (!std::isfinite(yaw))
    return at + ": yaw is not a finite number";
  w->pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  if (o["box"])
  {
    if (!numbers(o["box"], 3, &v) || *std::min_element(v.begin(), v.end()) <= 0.0)
      return at + ": box needs three sizes > 0 (m: x, y, z)";
    w->shape = Primitive::box(Eigen::Vector3d(v[0], v[1], v[2]));
  }
  else if (o["sphere"])
  {
    const double r = o["sphere"].as<double>();
    if (!(r > 0.0 && std::isfinite(r)))
      return at + ": sphere needs a radius > 0 (m)";
    w->shape = Primitive::sphere(r);
  }
  else if (o["cylinder"])
  {
    if (!numbers(o["cylinder"], 2, &v) || v[0] <= 0.0 || v[1] <= 0.0)
      return at + ": cylinder needs [radius, length] > 0 (m, its axis vertical)";
    w->shape = Primitive::box(Eigen::Vector3d(2.0 * v[0], 2.0 * v[0], v[1]));
  }
  else
  {
    return at + ": needs box, sphere or cylinder";
  }
  return "";
}

std::string parseWorkspaceNode(const YAML::Node& root, const std::string& where, Workspace* ws)
{
  if (!root.IsMap())
    return where + ": not a YAML map";
  if (root["frame"])
    ws->frame = root["frame"].as<std::string>();
  ws->ground = false;
  if (root["ground"])
  {
    const YAML::Node g = root["ground"];
    if (!g.IsMap() || !g["z"])
      return where + ": ground needs z (m, the plane's height in the frame)";
    ws->ground_z = g["z"].as<double>();
    if (!std::isfinite(ws->ground_z))
      return where + ": ground z is not a finite number";
    ws->ground = true;
  }
  if (root["objects"])
  {
    if (!root["objects"].IsSequence())
      return where + ": objects must be a list";
    for (std::size_t i = 0; i < root["objects"].size(); ++i)
    {
      WorldObject w;
      std::string e = parseObject(root["objects"][i], where + ": objects[" + std::to_string(i) + "]", &w);
      if (!e.empty())
        return e;
      ws->objects.push_back(w);
    }
  }
  if (root["disabled_pairs"])
  {
    const YAML::Node d = root["disabled_pairs"];
    if (!d.IsSequence())
      return where + ": disabled_pairs must be a list of [link, link]";
    for (std::size_t i = 0; i < d.size(); ++i)
    {
      if (!d[i].IsSequence() || d[i].size() != 2)
        return where + ": disabled_pairs[" + std::to_string(i) + "] must be [link, link]";
      ws->disabled_pairs.emplace_back(d[i][0].as<std::string>(), d[i][1].as<std::string>());
    }
  }
  if (root["support"])
  {
    const YAML::Node s = root["support"];
    const std::string at = where + ": support";
    if (!s.IsMap())
      return at + " must be a map (surfaces, links, clearance, slowdown_distance)";
    try
    {
      if (s["surfaces"])
        ws->support.surfaces = s["surfaces"].as<std::vector<std::string>>();
      if (s["links"])
        ws->support.links = s["links"].as<std::vector<std::string>>();
    }
    catch (const YAML::Exception&)
    {
      return at + ": surfaces and links must be lists of names";
    }
    if (s["clearance"])
      ws->support.clearance = s["clearance"].as<double>();
    if (s["slowdown_distance"])
      ws->support.slowdown_distance = s["slowdown_distance"].as<double>();
    if (!(std::isfinite(ws->support.clearance) && ws->support.clearance >= 0.0))
      return at + ": clearance must be >= 0 (m)";
    if (!(std::isfinite(ws->support.slowdown_distance) && ws->support.slowdown_distance > ws->support.clearance))
      return at + ": slowdown_distance must be greater than its clearance (m)";
  }
  return "";
}

// --- CollisionModel::create's steps ----------------------------------------------------

bool disabled(const Workspace& ws, const std::string& a, const std::string& b)
{
  for (const auto& p : ws.disabled_pairs)
    if ((p.first == a && p.second == b) || (p.first == b && p.second == a))
      return true;
  return false;
}
}  // namespace

std::string parseWorkspace(const std::string& yaml, const std::string& where, Workspace* out)
{
  Workspace ws;
  try
  {
    std::string e = parseWorkspaceNode(YAML::Load(yaml), where, &ws);
    if (!e.empty())
      return e;
  }
  catch (const YAML::Exception& e)
  {
    return where + ": " + e.what();
  }
  *out = ws;
  return "";
}

std::string loadWorkspace(const std::string& path, Workspace* out)
{
  std::ifstream f(path);
  if (!f)
    return path + ": cannot be read";
  std::stringstream s;
  s << f.rdbuf();
  return parseWorkspace(s.str(), path, out);
}

// create()'s steps, on the model being built.
struct CollisionModel::Builder
{
  CollisionModel m;
  std::vector<urdf::LinkConstSharedPtr> order;  ///< the tree below the frame, parents first
  std::vector<int> group;                       ///< per link: its rigid group (the link whose joint moves it)
  std::vector<bool> arm;                        ///< per link: the arm moves it
  std::vector<int> body_group;                  ///< per body: its link's group (-2: the world)

  /// The link below order[parent] that child's joint holds: "" or why not.
  std::string addLink(const urdf::LinkConstSharedPtr& child, std::size_t parent,
                      const std::vector<std::string>& arm_joints)
  {
    const urdf::JointConstSharedPtr& j = child->parent_joint;
    Link l;
    l.name = child->name;
    l.parent = static_cast<int>(parent);
    l.origin = isometry(j->parent_to_joint_origin_transform);
    l.axis = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z);
    if (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS)
      l.motion = Link::Motion::kRevolute;
    else if (j->type == urdf::Joint::PRISMATIC)
      l.motion = Link::Motion::kPrismatic;
    else if (j->type != urdf::Joint::FIXED)
      return "joint '" + j->name + "' is floating or planar: not supported";
    if (l.motion != Link::Motion::kFixed)
    {
      if (!(l.axis.norm() > 0.0))
        return "joint '" + j->name + "' has a zero axis";
      l.axis.normalize();
      l.joint = static_cast<int>(m.joint_names_.size());
      m.joint_names_.push_back(j->name);
    }
    const int index = static_cast<int>(order.size());
    order.push_back(child);
    group.push_back(l.motion != Link::Motion::kFixed ? index : group[parent]);
    arm.push_back(arm[parent] || std::find(arm_joints.begin(), arm_joints.end(), j->name) != arm_joints.end());
    m.links_.push_back(l);
    return "";
  }

  /// The tree below root, breadth first.
  std::string readTree(const urdf::LinkConstSharedPtr& root, const std::vector<std::string>& arm_joints)
  {
    order = {root};
    group = {-1};
    arm = {false};
    m.links_.push_back(Link{root->name});
    for (std::size_t i = 0; i < order.size(); ++i)
      for (const auto& child : order[i]->child_links)
      {
        std::string e = addLink(child, i, arm_joints);
        if (!e.empty())
          return e;
      }
    for (const std::string& j : arm_joints)
      if (m.jointIndex(j) < 0)
        return "no movable joint '" + j + "' below '" + root->name + "' in the URDF";
    return "";
  }

  /// Every collision element of every link.
  std::string addRobotBodies()
  {
    for (std::size_t i = 0; i < order.size(); ++i)
      for (const auto& c : order[i]->collision_array)
      {
        if (!c || !c->geometry)
          continue;
        Body b;
        b.link = order[i]->name;
        b.name = bodyName(b.link);
        b.arm = arm[i];
        b.link_index = static_cast<int>(i);
        b.offset = isometry(c->origin);
        // A cylinder on its link's revolute axis (the waist's turntable): its pose
        // skips that joint's turn.
        const Link& own = m.links_[i];
        const Eigen::Vector3d cz = b.offset.linear().col(2), c0 = b.offset.translation();
        b.axisymmetric = c->geometry->type == urdf::Geometry::CYLINDER && own.motion == Link::Motion::kRevolute &&
                         std::fabs(std::fabs(cz.dot(own.axis)) - 1.0) < 1e-9 &&
                         (c0 - own.axis * own.axis.dot(c0)).norm() < 1e-9;
        std::string e = primitiveOf(*c->geometry, b.link, &b.shape);
        if (!e.empty())
          return e;
        m.bodies_.push_back(b);
        body_group.push_back(group[i]);
      }
    return "";
  }

  /// The workspace's objects and the ground.
  void addWorld(const Workspace& workspace)
  {
    for (const WorldObject& w : workspace.objects)
    {
      Body b;
      b.name = b.link = w.name;
      b.shape = w.shape;
      b.world = true;
      b.offset = w.pose;
      m.bodies_.push_back(b);
      body_group.push_back(-2);
    }
    if (workspace.ground)
    {
      Body b;
      b.name = b.link = "ground";
      b.world = b.ground = true;
      m.bodies_.push_back(b);
      body_group.push_back(-2);
    }
    for (const Body& b : m.bodies_)
      m.bounding_.push_back(b.ground ? 0.0 : b.shape.boundingRadius());
  }

  /// The arm against everything not fixed to it, less the disabled pairs; the fingers
  /// against a support surface marked.
  void choosePairs(const Workspace& workspace)
  {
    const Workspace::Support& sup = workspace.support;
    auto listed = [](const std::vector<std::string>& names, const std::string& n)
    { return std::find(names.begin(), names.end(), n) != names.end(); };
    for (std::size_t a = 0; a < m.bodies_.size(); ++a)
    {
      if (!m.bodies_[a].arm)
        continue;
      for (std::size_t b = 0; b < m.bodies_.size(); ++b)
      {
        const bool counted_already = m.bodies_[b].arm && b <= a;
        if (counted_already || body_group[a] == body_group[b] ||
            disabled(workspace, m.bodies_[a].link, m.bodies_[b].link))
          continue;
        const bool support =
            m.bodies_[b].world && listed(sup.surfaces, m.bodies_[b].link) && listed(sup.links, m.bodies_[a].link);
        m.pairs_.push_back(Pair{static_cast<int>(a), static_cast<int>(b), support});
      }
    }
  }
};

std::string CollisionModel::create(const std::string& urdf_xml, const Workspace& workspace,
                                   const std::vector<std::string>& arm_joints, CollisionModel* out)
{
  urdf::Model model;
  if (urdf_xml.find_first_not_of(" \t\r\n") == std::string::npos || !model.initString(urdf_xml))
    return "the URDF does not parse";
  const urdf::LinkConstSharedPtr root = model.getLink(workspace.frame);
  if (!root)
    return "no link '" + workspace.frame + "' (the workspace's frame) in the URDF";
  Builder b;
  b.m.workspace_ = workspace;
  std::string e = b.readTree(root, arm_joints);
  if (e.empty())
    e = b.addRobotBodies();
  if (!e.empty())
    return e;
  b.addWorld(workspace);
  b.choosePairs(workspace);
  *out = b.m;
  return "";
}

int CollisionModel::jointIndex(const std::string& name) const
{
  const auto it = std::find(joint_names_.begin(), joint_names_.end(), name);
  return it == joint_names_.end() ? -1 : static_cast<int>(it - joint_names_.begin());
}

void CollisionModel::poses(const Eigen::VectorXd& q, std::vector<Eigen::Isometry3d>* body_poses) const
{
  thread_local std::vector<Eigen::Isometry3d> link_pose, before_joint;
  link_pose.resize(links_.size());
  before_joint.resize(links_.size());
  for (std::size_t i = 0; i < links_.size(); ++i)
  {
    const Link& l = links_[i];
    if (l.parent < 0)
    {
      link_pose[i] = before_joint[i] = Eigen::Isometry3d::Identity();
      continue;
    }
    Eigen::Isometry3d t = link_pose[static_cast<std::size_t>(l.parent)] * l.origin;
    before_joint[i] = t;
    const double v = l.joint >= 0 && l.joint < q.size() ? q[l.joint] : 0.0;
    if (l.motion == Link::Motion::kRevolute)
      t.rotate(Eigen::AngleAxisd(v, l.axis));
    else if (l.motion == Link::Motion::kPrismatic)
      t.translate(l.axis * v);
    link_pose[i] = t;
  }
  body_poses->resize(bodies_.size());
  for (std::size_t b = 0; b < bodies_.size(); ++b)
  {
    const Body& body = bodies_[b];
    const std::size_t l = static_cast<std::size_t>(body.link_index);
    // A cylinder on its own joint's axis is the same whatever that joint's angle.
    (*body_poses)[b] = body.world          ? body.offset
                       : body.axisymmetric ? before_joint[l] * body.offset
                                           : link_pose[l] * body.offset;
  }
}

void CollisionModel::distances(const std::vector<Eigen::Isometry3d>& body_poses, double cutoff,
                               std::vector<Distance>* out) const
{
  out->resize(pairs_.size());
  for (std::size_t i = 0; i < pairs_.size(); ++i)
  {
    const Body& a = bodies_[static_cast<std::size_t>(pairs_[i].a)];
    const Body& b = bodies_[static_cast<std::size_t>(pairs_[i].b)];
    const Eigen::Isometry3d& pa = body_poses[static_cast<std::size_t>(pairs_[i].a)];
    const Eigen::Isometry3d& pb = body_poses[static_cast<std::size_t>(pairs_[i].b)];
    Distance& d = (*out)[i];
    // The bounding spheres' gap is a lower bound of the distance.
    const double bound =
        b.ground ? pa.translation().z() - bounding_[static_cast<std::size_t>(pairs_[i].a)] - workspace_.ground_z
                 : (pa.translation() - pb.translation()).norm() - bounding_[static_cast<std::size_t>(pairs_[i].a)] -
                       bounding_[static_cast<std::size_t>(pairs_[i].b)];
    if (bound > cutoff)
    {
      d = Distance();
      d.distance = bound;
      continue;
    }
    d = b.ground ? distanceToGround(a.shape, pa, workspace_.ground_z) : distance(a.shape, pa, b.shape, pb);
  }
}

CollisionModel::Contact CollisionModel::nearest(const Eigen::VectorXd& q, double cutoff) const
{
  thread_local std::vector<Eigen::Isometry3d> p;
  thread_local std::vector<Distance> d;
  poses(q, &p);
  distances(p, cutoff, &d);
  Contact c;
  for (std::size_t i = 0; i < d.size(); ++i)
    if (d[i].distance <= cutoff && (c.pair < 0 || d[i].distance < c.d.distance))
    {
      c.pair = static_cast<int>(i);
      c.d = d[i];
    }
  return c;
}

std::string CollisionModel::describe(const Contact& c) const
{
  if (c.pair < 0 || c.pair >= static_cast<int>(pairs_.size()))
    return "nothing within reach";
  const Pair& p = pairs_[static_cast<std::size_t>(c.pair)];
  const Eigen::Vector3d& at = c.d.point_b;
  return bodies_[static_cast<std::size_t>(p.a)].name + " within " + metres(std::max(0.0, c.d.distance)) + " m of " +
         bodies_[static_cast<std::size_t>(p.b)].name + " at (" + metres(at.x()) + ", " + metres(at.y()) + ", " +
         metres(at.z()) + ")";
}

}  // namespace kinematics
}  // namespace servosila_engineer
