#include "servosila_engineer/grasp/robot_view.h"

#include <GL/osmesa.h>
// osmesa.h before glu.h: it brings GL/gl.h.
#include <GL/glu.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "gl_shapes.h"
#include "robot_view_yaml.h"
#include "servosila_engineer/grasp/datasets.h"

namespace servosila_engineer
{
namespace grasp
{
namespace
{
constexpr double kGround = -0.1;  // base_link is 0.1 m above the ground
constexpr double kDeg = 180.0 / M_PI;

using Vec3 = std::array<double, 3>;

// R(q) as rows, q = (x, y, z, w), normalised.
std::array<Vec3, 3> rotation(const std::array<double, 4>& q_in)
{
  const double n = std::sqrt(q_in[0] * q_in[0] + q_in[1] * q_in[1] + q_in[2] * q_in[2] + q_in[3] * q_in[3]);
  const double x = q_in[0] / n, y = q_in[1] / n, z = q_in[2] / n, w = q_in[3] / n;
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
           {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
           {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}}};
}

std::string num(double v)
{
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

template <typename T>
std::string list(const T& v)
{
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i)
    s += (i ? ", " : "") + num(v[i]);
  return s + "]";
}

using detail::kEnvAmbient;
using detail::kEnvDiffuse;
using detail::kObject;
using detail::kShininess;
using detail::kSpecular;

// A box from its centre and size (base_link), turned by yaw (rad) about z.
void box(double cx, double cy, double cz, double sx, double sy, double sz, double yaw)
{
  glPushMatrix();
  glTranslated(cx, cy, cz);
  glRotated(yaw * kDeg, 0, 0, 1);
  glScaled(sx, sy, sz);
  detail::solidCube();
  glPopMatrix();
}

}  // namespace

CameraIntrinsics CameraIntrinsics::scaled(int w, int h) const
{
  CameraIntrinsics c = *this;
  const double sx = static_cast<double>(w) / width, sy = static_cast<double>(h) / height;
  c.width = w;
  c.height = h;
  c.fx = fx * sx;
  c.fy = fy * sy;
  c.cx = (cx + 0.5) * sx - 0.5;
  c.cy = (cy + 0.5) * sy - 0.5;
  return c;
}

std::string CameraIntrinsics::validate() const
{
  if (width < 1 || height < 1 || width > 8192 || height > 8192)
    return "image size " + std::to_string(width) + "x" + std::to_string(height) + " is out of range 1..8192";
  if (!std::isfinite(fx) || !std::isfinite(fy) || fx <= 0 || fy <= 0)
    return "focal lengths must be positive and finite";
  if (!std::isfinite(cx) || !std::isfinite(cy))
    return "the principal point must be finite";
  return std::string();
}

CameraIntrinsics defaultFrontZoomIntrinsics()
{
  CameraIntrinsics c;
  c.width = 1280;
  c.height = 720;
  c.fx = c.fy = 640.0 / std::tan(35.0 * M_PI / 180.0);
  c.cx = 639.5;
  c.cy = 359.5;
  return c;
}

std::string loadCalibrationIntrinsics(const std::string& path, CameraIntrinsics* out)
{
  try
  {
    const YAML::Node n = YAML::LoadFile(path);
    CameraIntrinsics c;
    c.width = n["image_width"].as<int>();
    c.height = n["image_height"].as<int>();
    const YAML::Node k = n["camera_matrix"]["data"];
    if (!k.IsSequence() || k.size() != 9)
      return path + ": camera_matrix.data must hold 9 numbers";
    c.fx = k[0].as<double>();
    c.cx = k[2].as<double>();
    c.fy = k[4].as<double>();
    c.cy = k[5].as<double>();
    const std::string e = c.validate();
    if (!e.empty())
      return path + ": " + e;
    *out = c;
    return std::string();
  }
  catch (const YAML::Exception& e)
  {
    return path + ": not a camera calibration file (" + std::string(e.what()) + ")";
  }
}

std::array<double, 3> RigidPose::apply(const std::array<double, 3>& p) const
{
  const auto r = rotation(q);
  Vec3 o{};
  for (int i = 0; i < 3; ++i)
    o[i] = r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i];
  return o;
}

std::array<double, 3> RigidPose::axis(int k) const
{
  const auto r = rotation(q);
  return {r[0][k], r[1][k], r[2][k]};
}

RigidPose defaultCameraPose()
{
  // base_link <- front_zoom_optical_frame at the default posture (waist 0, shoulder
  // 1.85, elbow -1.5, neck 0.15), from the URDF's forward kinematics (printed by
  // `grasp_robot view`; grasp_robot_test checks these numbers against ArmChain).
  RigidPose p;
  p.t = {0.19362671503226001, 0.0, 0.58380264135119786};
  p.q = {-0.68512486505881809, 0.68512550765305547, -0.17493975897831299, 0.17493724237534239};
  return p;
}

RobotView defaultRobotView()
{
  RobotView v;
  v.camera_pose = defaultCameraPose();
  v.intrinsics = defaultFrontZoomIntrinsics().scaled(640, 360);
  v.intrinsics_source = "default";
  v.min_area = 213;
  return v;
}

std::string checkRobotView(const RobotView& v)
{
  std::string e = v.intrinsics.validate();
  if (!e.empty())
    return "intrinsics: " + e;
  if (v.posture.joints.size() != v.posture.positions.size())
    return "the posture has " + std::to_string(v.posture.joints.size()) + " joint names and " +
           std::to_string(v.posture.positions.size()) + " angles";
  for (double x : v.posture.positions)
    if (!std::isfinite(x))
      return "a posture angle is not finite";
  for (double x : {v.table.top_z, v.table.x, v.table.y, v.table.yaw, v.table.depth, v.table.width, v.table.area_depth,
                   v.table.area_width})
    if (!std::isfinite(x))
      return "a table value is not finite";
  if (v.table.top_z <= kGround)
    return "the table top (z " + std::to_string(v.table.top_z) + ") is not above the ground (z -0.1)";
  if (v.table.depth <= 0 || v.table.width <= 0 || v.table.area_depth < 0 || v.table.area_width < 0 ||
      v.table.area_depth > v.table.depth || v.table.area_width > v.table.width)
    return "the table's size or its object area is wrong";
  const double n = std::sqrt(v.camera_pose.q[0] * v.camera_pose.q[0] + v.camera_pose.q[1] * v.camera_pose.q[1] +
                             v.camera_pose.q[2] * v.camera_pose.q[2] + v.camera_pose.q[3] * v.camera_pose.q[3]);
  if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6)
    return "the camera pose's quaternion is not a unit quaternion";
  if (v.frame.empty() || v.camera_frame.empty())
    return "the frame names must not be empty";
  return std::string();
}

std::string robotViewYaml(const RobotView& v, int indent)
{
  const std::string p(static_cast<std::size_t>(indent), ' ');
  std::ostringstream s;
  YAML::Emitter src;
  src << YAML::DoubleQuoted << v.intrinsics_source;
  s << p << "camera_frame: " << v.camera_frame << "\n";
  s << p << "posture:  # the observation posture (rad)\n";
  s << p << "  joints: [";
  for (std::size_t i = 0; i < v.posture.joints.size(); ++i)
    s << (i ? ", " : "") << v.posture.joints[i];
  s << "]\n" << p << "  positions: " << list(v.posture.positions) << "\n";
  s << p << "camera_pose:  # " << v.frame << " <- " << v.camera_frame << " at the posture: t (m), q (x, y, z, w)\n";
  s << p << "  t: " << list(v.camera_pose.t) << "\n";
  s << p << "  q: " << list(v.camera_pose.q) << "\n";
  s << p << "intrinsics:  # of the images the network sees (pinhole, pixels)\n";
  s << p << "  width: " << v.intrinsics.width << "\n" << p << "  height: " << v.intrinsics.height << "\n";
  s << p << "  fx: " << num(v.intrinsics.fx) << "\n" << p << "  fy: " << num(v.intrinsics.fy) << "\n";
  s << p << "  cx: " << num(v.intrinsics.cx) << "\n" << p << "  cy: " << num(v.intrinsics.cy) << "\n";
  s << p << "  source: " << src.c_str() << "\n";
  s << p << "table:  # in " << v.frame << ": top surface z, centre x y, yaw (rad), size, object area (m)\n";
  s << p << "  top_z: " << num(v.table.top_z) << "\n";
  s << p << "  x: " << num(v.table.x) << "\n" << p << "  y: " << num(v.table.y) << "\n";
  s << p << "  yaw: " << num(v.table.yaw) << "\n";
  s << p << "  depth: " << num(v.table.depth) << "\n" << p << "  width: " << num(v.table.width) << "\n";
  s << p << "  area_depth: " << num(v.table.area_depth) << "\n";
  s << p << "  area_width: " << num(v.table.area_width) << "\n";
  s << p << "min_area: " << v.min_area;
  return s.str();
}

std::string robotViewFromYaml(const YAML::Node& n, const std::string& where, RobotView* out)
{
  RobotView v;
  std::string field;
  try
  {
    const auto need = [&](const YAML::Node& parent, const char* key, const std::string& name)
    {
      field = name;
      if (!parent.IsMap() || !parent[key])
        throw std::runtime_error("missing field '" + name + "'");
      return parent[key];
    };
    const auto number = [&](const YAML::Node& parent, const char* key, const std::string& name)
    {
      const double x = need(parent, key, name).as<double>();
      if (!std::isfinite(x))
        throw std::runtime_error("'" + name + "' is not finite");
      return x;
    };
    const auto array = [&](const YAML::Node& parent, const char* key, const std::string& name, std::size_t size)
    {
      const YAML::Node a = need(parent, key, name);
      if (!a.IsSequence() || a.size() != size)
        throw std::runtime_error("'" + name + "' must be a list of " + std::to_string(size) + " numbers");
      std::vector<double> x;
      for (std::size_t i = 0; i < size; ++i)
        x.push_back(a[i].as<double>());
      return x;
    };
    if (n["frame"])
      v.frame = n["frame"].as<std::string>();
    v.camera_frame = need(n, "camera_frame", where + "camera_frame").as<std::string>();
    const YAML::Node posture = need(n, "posture", where + "posture");
    const YAML::Node joints = need(posture, "joints", where + "posture.joints");
    v.posture.joints.clear();
    for (std::size_t i = 0; joints.IsSequence() && i < joints.size(); ++i)
      v.posture.joints.push_back(joints[i].as<std::string>());
    v.posture.positions = array(posture, "positions", where + "posture.positions", v.posture.joints.size());
    const YAML::Node pose = need(n, "camera_pose", where + "camera_pose");
    const auto t = array(pose, "t", where + "camera_pose.t", 3);
    const auto q = array(pose, "q", where + "camera_pose.q", 4);
    std::copy(t.begin(), t.end(), v.camera_pose.t.begin());
    std::copy(q.begin(), q.end(), v.camera_pose.q.begin());
    const YAML::Node in = need(n, "intrinsics", where + "intrinsics");
    v.intrinsics.width = need(in, "width", where + "intrinsics.width").as<int>();
    v.intrinsics.height = need(in, "height", where + "intrinsics.height").as<int>();
    v.intrinsics.fx = number(in, "fx", where + "intrinsics.fx");
    v.intrinsics.fy = number(in, "fy", where + "intrinsics.fy");
    v.intrinsics.cx = number(in, "cx", where + "intrinsics.cx");
    v.intrinsics.cy = number(in, "cy", where + "intrinsics.cy");
    v.intrinsics_source = in["source"] ? in["source"].as<std::string>() : std::string("unknown");
    const YAML::Node tb = need(n, "table", where + "table");
    v.table.top_z = number(tb, "top_z", where + "table.top_z");
    v.table.x = number(tb, "x", where + "table.x");
    v.table.y = number(tb, "y", where + "table.y");
    v.table.yaw = number(tb, "yaw", where + "table.yaw");
    v.table.depth = number(tb, "depth", where + "table.depth");
    v.table.width = number(tb, "width", where + "table.width");
    v.table.area_depth = number(tb, "area_depth", where + "table.area_depth");
    v.table.area_width = number(tb, "area_width", where + "table.area_width");
    field = where + "min_area";
    v.min_area = need(n, "min_area", where + "min_area").as<std::size_t>();
  }
  catch (const YAML::Exception&)
  {
    return "'" + field + "' has the wrong type";
  }
  catch (const std::runtime_error& e)
  {
    return e.what();
  }
  const std::string e = checkRobotView(v);
  if (!e.empty())
    return where + ": " + e;
  *out = v;
  return std::string();
}

std::string saveRobotView(const RobotView& v, const std::string& path)
{
  std::string text = "# The grasp scene as the robot's front camera sees it (docs/grasp.md, \"the robot's view\").\n";
  text += "frame: " + v.frame + "\n" + robotViewYaml(v, 0) + "\n";
  return writeTextFile(path, text);
}

std::string loadRobotView(const std::string& path, RobotView* v)
{
  YAML::Node root;
  std::string bad = loadYamlFile(path, "cannot read", &root);
  if (!bad.empty())
    return bad;
  const std::string e = robotViewFromYaml(root, "", v);
  return e.empty() ? e : path + ": " + e;
}

bool projectToImage(const RobotView& v, const std::array<double, 3>& p, double* u, double* w)
{
  // camera <- base: R' (p - t)
  const auto r = rotation(v.camera_pose.q);
  const Vec3 d{p[0] - v.camera_pose.t[0], p[1] - v.camera_pose.t[1], p[2] - v.camera_pose.t[2]};
  Vec3 c{};
  for (int i = 0; i < 3; ++i)
    c[i] = r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2];
  if (c[2] <= 1e-9)
    return false;
  *u = v.intrinsics.fx * c[0] / c[2] + v.intrinsics.cx;
  *w = v.intrinsics.fy * c[1] / c[2] + v.intrinsics.cy;
  return true;
}

TablePosition tablePosition(const SceneObject& o, const TablePose& table)
{
  // The thesis's grid spans x 0.25 .. 0.73 and z 0.3 .. 0.7 (datasets.cpp).
  TablePosition p;
  p.y = table.area_width / 2.0 - (o.x - 0.25) / 0.48 * table.area_width;
  p.x = -table.area_depth / 2.0 + (o.z - 0.3) / 0.4 * table.area_depth;
  return p;
}

double objectHeight(const SceneObject& o)
{
  return objectCentreY(o) * 2.0 - 2.0 * kTableTop;
}

std::array<double, 3> objectCentreBase(const SceneObject& o, const TablePose& table)
{
  const TablePosition p = tablePosition(o, table);
  const double c = std::cos(table.yaw), s = std::sin(table.yaw);
  return {table.x + c * p.x - s * p.y, table.y + s * p.x + c * p.y, table.top_z + objectHeight(o) / 2.0};
}

GripperPose robotGroundTruth(const SceneObject& o, const TablePose& table)
{
  const auto c = objectCentreBase(o, table);
  const double h = objectHeight(o);
  GripperPose g;
  g.x = c[0];
  g.y = c[1];
  g.yaw = (o.type == ObjectType::kBox ? o.yaw : 0.0) + table.yaw * kDeg;
  g.roll = 0.0;
  const bool top = o.type == ObjectType::kBox && (o.length >= o.height || o.height < 0.09);
  if (top)
  {
    g.z = table.top_z + h - std::min(0.02, h / 2.0);
    g.pitch = -90.0;
  }
  else
  {
    g.z = table.top_z + h / 2.0;
    g.pitch = 0.0;
  }
  return g;
}

bool isTopGrasp(const GripperPose& g)
{
  return g.pitch < -45.0;
}

std::string robotDatasetNames()
{
  return datasetNames() + ", robot-mixed, robot-shapes";
}

bool robotDatasetObjects(const std::string& set, std::uint64_t seed, int per_object, std::vector<SceneObject>* objects,
                         std::string* error)
{
  if (set == "robot-shapes")
  {
    // 49 * per_object boxes of random height (0.025 .. 0.20) and length (0.03 .. 0.20),
    // the ranges of Table 5, at random positions.
    objects->clear();
    if (per_object < 1)
    {
      *error = "per_object must be >= 1";
      return false;
    }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> ux(0.25, 0.73), uz(0.3, 0.7), uh(0.025, 0.20), ul(0.03, 0.20);
    for (int i = 0; i < 49 * per_object; ++i)
    {
      SceneObject o;
      o.height = uh(rng);
      o.length = ul(rng);
      o.x = ux(rng);
      o.z = uz(rng);
      objects->push_back(o);
    }
    return true;
  }
  if (set != "robot-mixed")
  {
    if (datasetObjects(set, seed, per_object, objects, error))
      return true;
    if (error->rfind("unknown set", 0) == 0)
      *error = "unknown set '" + set + "' (sets: " + robotDatasetNames() + ")";
    return false;
  }
  // Table 5's boxes at per_object random positions each (the thesis's "positions"
  // set), then per_object cylinders and per_object glasses at random positions of
  // their own (the same share of the set as in "mixed": 1 of 49 each).
  if (!datasetObjects("positions", seed, per_object, objects, error))
    return false;
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> ux(0.25, 0.73), uz(0.3, 0.7);
  for (ObjectType type : {ObjectType::kCylinder, ObjectType::kGlass})
    for (int i = 0; i < per_object; ++i)
    {
      SceneObject o;
      o.type = type;
      o.x = ux(rng);
      o.z = uz(rng);
      objects->push_back(o);
    }
  return true;
}

namespace
{
// The pinhole camera: the image spans [-0.5, w - 0.5] x [-0.5, h - 0.5] pixels; GL's
// eye looks along -z with y up (the optical frame's y is down).
void placePinholeCamera(const CameraIntrinsics& k)
{
  const int w = k.width, h = k.height;
  const double n = 0.02, f = 20.0;
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glFrustum(n * (-0.5 - k.cx) / k.fx, n * (w - 0.5 - k.cx) / k.fx, -n * (h - 0.5 - k.cy) / k.fy,
            n * (k.cy + 0.5) / k.fy, n, f);
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
}

// Multiplies the model-view matrix by eye <- base, the camera at pose (base <- camera).
void viewFromCameraPose(const RigidPose& pose)
{
  // eye <- base = diag(1, -1, -1) * R' * (p - t)
  const auto r = rotation(pose.q);
  const auto& t = pose.t;
  GLdouble m[16] = {0};
  const double flip[3] = {1, -1, -1};
  for (int row = 0; row < 3; ++row)
  {
    double tt = 0;
    for (int col = 0; col < 3; ++col)
    {
      m[col * 4 + row] = flip[row] * r[col][row];
      tt -= r[col][row] * t[col];
    }
    m[12 + row] = flip[row] * tt;
  }
  m[15] = 1.0;
  glMultMatrixd(m);
}

// The object.
void drawObjectOnTable(const SceneObject& object, const TablePose& table)
{
  glMaterialfv(GL_FRONT, GL_DIFFUSE, kObject);
  glMaterialfv(GL_FRONT, GL_AMBIENT, kObject);
  const auto c = objectCentreBase(object, table);
  const double yaw = table.yaw + (object.type == ObjectType::kBox ? object.yaw / kDeg : 0.0);
  if (object.type == ObjectType::kBox)
  {
    // The length along the table's x (towards and away from the robot), the width along y.
    box(c[0], c[1], c[2], object.length, SceneObject::kBoxWidth, object.height, yaw);
  }
  else
  {
    // Standing quadrics drawn down from their top, as the thesis's scene draws them.
    const bool cylinder = object.type == ObjectType::kCylinder;
    const double height = objectHeight(object), scale = cylinder ? 0.015 : 0.025;
    glPushMatrix();
    glTranslated(c[0], c[1], table.top_z + height);
    glRotated(180, 1.0, 0.0, 0.0);
    glScaled(scale, scale, height);
    detail::standingQuadric(cylinder);
    glPopMatrix();
  }
}

// The ground, the chassis and the table (grey, as the thesis's environment).
void drawGroundChassisAndTable(const TablePose& tb)
{
  glMaterialfv(GL_FRONT, GL_DIFFUSE, kEnvDiffuse);
  glMaterialfv(GL_FRONT, GL_AMBIENT, kEnvAmbient);
  box(1.0, 0.0, kGround - 0.01, 6.0, 6.0, 0.02, 0.0);
  box(0.0, 0.0, (kGround + 0.095) / 2.0, 0.46, 0.30, 0.095 - kGround, 0.0);
  const double top = 0.02, leg = 0.04;
  box(tb.x, tb.y, tb.top_z - top / 2.0, tb.depth, tb.width, top, tb.yaw);
  const double cy = std::cos(tb.yaw), sy = std::sin(tb.yaw);
  const double leg_len = tb.top_z - top - kGround;
  for (int i = 0; i < 4 && leg_len > 0; ++i)
  {
    const double lx = (i & 1 ? 1 : -1) * (tb.depth / 2.0 - leg), ly = (i & 2 ? 1 : -1) * (tb.width / 2.0 - leg);
    box(tb.x + cy * lx - sy * ly, tb.y + sy * lx + cy * ly, kGround + leg_len / 2.0, leg, leg, leg_len, tb.yaw);
  }
}

}  // namespace

RobotSceneRenderer::RobotSceneRenderer(const RobotView& view) : view_(view)
{
  error_ = checkRobotView(view);
  if (!error_.empty())
    return;
  context_ = createOsMesaContext(view.intrinsics.width, view.intrinsics.height, &error_);
  if (!context_)
    return;
  error_ = context_->makeCurrent();
  if (!error_.empty())
    return;
  detail::setUpSceneState(view.intrinsics.width, view.intrinsics.height);
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR)
    error_ = "GL error " + std::to_string(err) + " while setting up the robot's view";
}

std::string RobotSceneRenderer::render(const SceneObject& object, RgbaFrame* frame)
{
  if (!ok())
    return error_.empty() ? std::string("no GL context") : error_;
  std::string e = context_->makeCurrent();
  if (!e.empty())
    return e;
  const CameraIntrinsics& k = view_.intrinsics;
  const int w = k.width, h = k.height;
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  placePinholeCamera(k);
  // As the thesis's scene: the light (2, 6, 3) is a direction in eye coordinates.
  const GLfloat light_position[] = {2.0f, 6.0f, 3.0f, 0.0f};
  glLightfv(GL_LIGHT0, GL_POSITION, light_position);
  viewFromCameraPose(view_.camera_pose);
  glMaterialfv(GL_FRONT, GL_SPECULAR, kSpecular);
  glMaterialfv(GL_FRONT, GL_SHININESS, kShininess);

  drawObjectOnTable(object, view_.table);
  drawGroundChassisAndTable(view_.table);
  glFinish();
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR)
    return "GL error " + std::to_string(err) + " while rendering the robot's view";
  if (detail::frameInColourBuffer(*context_, w, h, frame))
    return std::string();
  const std::size_t row = frame->stride;
  rows_.resize(row * h);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rows_.data());
  detail::flipRows(row, h, &rows_);
  frame->data = rows_.data();
  return std::string();
}

}  // namespace grasp
}  // namespace servosila_engineer
