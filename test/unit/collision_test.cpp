// The collision primitives and the robot's collision model (issue 30), ROS-free:
// distances against brute force over sampled surface points, overlaps, the ground, the
// workspace file's errors, and the URDF's bodies in the postures the issue names.
#include "servosila_engineer/kinematics/collision.h"
#include "servosila_engineer/kinematics/collision_model.h"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "servosila_test/package_files.h"

#include "servosila_engineer/kinematics/arm_kinematics.h"

namespace k = servosila_engineer::kinematics;
using k::Primitive;

namespace
{
const std::string kSource = SERVOSILA_SOURCE_DIR;

using servosila_test::readFile;

Eigen::Isometry3d pose(double x, double y, double z, double roll = 0, double pitch = 0, double yaw = 0)
{
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, z);
  t.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return t;
}

/// Points on a primitive's surface, n per unit of each parameter.
std::vector<Eigen::Vector3d> surface(const Primitive& p, const Eigen::Isometry3d& at, int n)
{
  std::vector<Eigen::Vector3d> pts;
  if (p.type == Primitive::Type::kBox)
  {
    const Eigen::Vector3d h = p.half_extents;
    for (int face = 0; face < 6; ++face)
    {
      const int axis = face / 2;
      const double side = face % 2 ? 1.0 : -1.0;
      for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j)
        {
          Eigen::Vector3d l;
          l[axis] = side * h[axis];
          l[(axis + 1) % 3] = (2.0 * i / n - 1.0) * h[(axis + 1) % 3];
          l[(axis + 2) % 3] = (2.0 * j / n - 1.0) * h[(axis + 2) % 3];
          pts.push_back(at * l);
        }
    }
    return pts;
  }
  // Spheres and capsules: the sphere about each of a few points of the core.
  const int segs = p.type == Primitive::Type::kCapsule ? n : 0;
  for (int s = 0; s <= segs; ++s)
  {
    const double z = segs ? (2.0 * s / segs - 1.0) * p.half_length : 0.0;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j < 2 * n; ++j)
      {
        const double th = M_PI * i / n, ph = M_PI * j / n;
        pts.push_back(at * Eigen::Vector3d(p.radius * std::sin(th) * std::cos(ph),
                                           p.radius * std::sin(th) * std::sin(ph), z + p.radius * std::cos(th)));
      }
  }
  return pts;
}

double bruteForce(const Primitive& a, const Eigen::Isometry3d& pa, const Primitive& b, const Eigen::Isometry3d& pb,
                  int n)
{
  const auto sa = surface(a, pa, n), sb = surface(b, pb, n);
  double best = 1e9;
  for (const auto& x : sa)
    for (const auto& y : sb)
      best = std::min(best, (x - y).norm());
  return best;
}

Primitive randomPrimitive(std::mt19937* rng)
{
  std::uniform_real_distribution<double> size(0.02, 0.3);
  switch ((*rng)() % 3)
  {
    case 0:
      return Primitive::sphere(size(*rng) / 2);
    case 1:
      return Primitive::capsule(size(*rng) / 4, size(*rng));
    default:
      return Primitive::box(Eigen::Vector3d(size(*rng), size(*rng), size(*rng)));
  }
}
}  // namespace

TEST(CollisionPrimitives, KnownDistances)
{
  const Primitive unit = Primitive::box(Eigen::Vector3d(1, 1, 1));
  // Face to face, 0.5 apart: the middle of the contact face is reported.
  k::Distance d = k::distance(unit, pose(0, 0, 0), unit, pose(1.5, 0, 0));
  EXPECT_NEAR(d.distance, 0.5, 1e-12);
  EXPECT_NEAR((d.point_a - Eigen::Vector3d(0.5, 0, 0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((d.point_b - Eigen::Vector3d(1.0, 0, 0)).norm(), 0.0, 1e-9);
  // Edge to edge: a box turned 45 degrees about z beside another, along x.
  d = k::distance(unit, pose(0, 0, 0), unit, pose(2.0, 0, 0, 0, 0, M_PI / 4));
  EXPECT_NEAR(d.distance, 2.0 - 0.5 - std::sqrt(0.5), 1e-9);
  // A sphere over a box's corner.
  d = k::distance(Primitive::sphere(0.1), pose(1, 1, 1), unit, pose(0, 0, 0));
  EXPECT_NEAR(d.distance, std::sqrt(3.0) * 0.5 - 0.1, 1e-9);
  // Parallel capsules.
  d = k::distance(Primitive::capsule(0.1, 1.0), pose(0, 0, 0), Primitive::capsule(0.05, 1.0), pose(0.5, 0, 0.3));
  EXPECT_NEAR(d.distance, 0.35, 1e-9);
  // A capsule crossing a box through two faces, no corner inside either: an overlap.
  d = k::distance(Primitive::capsule(0.01, 3.0), pose(0, 0, 0), unit, pose(0, 0, 0));
  EXPECT_LT(d.distance, 0.0);
  // Two bars crossing like a plus sign: no corner of either inside the other.
  const Primitive bar = Primitive::box(Eigen::Vector3d(3.0, 0.2, 0.2));
  d = k::distance(bar, pose(0, 0, 0), bar, pose(0, 0, 0, 0, 0, M_PI / 2));
  EXPECT_LT(d.distance, 0.0);
}

TEST(CollisionPrimitives, MatchBruteForceOnRandomPairs)
{
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.4, 0.4), ang(-M_PI, M_PI);
  int apart = 0;
  for (int trial = 0; trial < 200; ++trial)
  {
    const Primitive a = randomPrimitive(&rng), b = randomPrimitive(&rng);
    const Eigen::Isometry3d pa = pose(u(rng), u(rng), u(rng), ang(rng), ang(rng), ang(rng));
    const Eigen::Isometry3d pb = pose(u(rng), u(rng), u(rng), ang(rng), ang(rng), ang(rng));
    const k::Distance d = k::distance(a, pa, b, pb);
    if (d.distance <= 0.0)
      continue;
    ++apart;
    // The nearest points are the distance apart, and no sampled pair is nearer.
    EXPECT_NEAR((d.point_a - d.point_b).norm(), d.distance, 1e-9) << trial;
    const double brute = bruteForce(a, pa, b, pb, 10);
    EXPECT_GE(brute, d.distance - 1e-9) << trial << ": " << a.describe() << " / " << b.describe();
    // Sampling 10 steps a face (at most 3 cm apart) misses the nearest points by a little.
    EXPECT_LE(brute, d.distance + 0.04) << trial << ": " << a.describe() << " / " << b.describe();
  }
  EXPECT_GT(apart, 60);
}

TEST(CollisionPrimitives, OverlapDeepensAsBoxesPush)
{
  const Primitive unit = Primitive::box(Eigen::Vector3d(1, 1, 1));
  double last = 1.0;
  for (double x = 1.2; x > 0.2; x -= 0.1)
  {
    const double d = k::distance(unit, pose(0, 0, 0), unit, pose(x, 0.1, 0, 0.1, 0, 0)).distance;
    EXPECT_LT(d, last) << x;
    last = d;
  }
  EXPECT_LT(last, -0.5);
}

TEST(CollisionPrimitives, Ground)
{
  const Primitive b = Primitive::box(Eigen::Vector3d(0.2, 0.2, 0.2));
  k::Distance d = k::distanceToGround(b, pose(0.3, 0, 0.5), 0.0);
  EXPECT_NEAR(d.distance, 0.4, 1e-12);
  EXPECT_NEAR((d.point_b - Eigen::Vector3d(0.3, 0, 0)).norm(), 0.0, 1e-9);
  d = k::distanceToGround(b, pose(0, 0, 0.1, M_PI / 4, 0, 0), 0.0);
  EXPECT_NEAR(d.distance, 0.1 - 0.1 * std::sqrt(2.0), 1e-9);
  d = k::distanceToGround(Primitive::capsule(0.05, 0.4), pose(0, 0, 0.3, 0, M_PI / 2, 0), 0.1);
  EXPECT_NEAR(d.distance, 0.15, 1e-9);
}

TEST(Workspace, TheShippedFileLoads)
{
  k::Workspace ws;
  ASSERT_EQ(k::loadWorkspace(kSource + "/config/workspace.yaml", &ws), "");
  EXPECT_EQ(ws.frame, "base_link");
  EXPECT_TRUE(ws.ground);
  EXPECT_DOUBLE_EQ(ws.ground_z, -0.1);
  ASSERT_EQ(ws.objects.size(), 1u);
  EXPECT_EQ(ws.objects[0].name, "table");
  EXPECT_GE(ws.disabled_pairs.size(), 4u);
}

TEST(Workspace, BadFilesSayWhatAndWhere)
{
  k::Workspace ws;
  EXPECT_EQ(k::loadWorkspace("/nonexistent/ws.yaml", &ws), "/nonexistent/ws.yaml: cannot be read");
  EXPECT_EQ(k::parseWorkspace("objects:\n  - {name: t, box: [0.3, 0, 0.1], xyz: [0, 0, 0]}\n", "w.yaml", &ws),
            "w.yaml: objects[0] (t): box needs three sizes > 0 (m: x, y, z)");
  EXPECT_EQ(k::parseWorkspace("objects:\n  - {name: t, box: [0.3, 0.1, 0.1]}\n", "w.yaml", &ws),
            "w.yaml: objects[0] (t): xyz needs three numbers (m, the centre in the workspace's frame)");
  EXPECT_EQ(k::parseWorkspace("ground: {z: .nan}\n", "w.yaml", &ws), "w.yaml: ground z is not a finite number");
  EXPECT_EQ(k::parseWorkspace("disabled_pairs: [[a]]\n", "w.yaml", &ws),
            "w.yaml: disabled_pairs[0] must be [link, link]");
  EXPECT_NE(k::parseWorkspace("objects: [ {name: t, box: [1, 1, 1], xyz: [0, 0", "w.yaml", &ws).find("w.yaml: "),
            std::string::npos);
}

namespace
{
class RobotModel : public ::testing::Test
{
protected:
  void SetUp() override
  {
    urdf_ = readFile(kSource + "/urdf/servosila_engineer.urdf");
    ASSERT_EQ(k::loadWorkspace(kSource + "/config/workspace.yaml", &ws_), "");
    ASSERT_EQ(k::CollisionModel::create(urdf_, ws_, {"waist"}, &model_), "");
    ASSERT_EQ(k::ArmChain::fromUrdf(urdf_, "base_link", "gripper_tool_frame", {"waist", "shoulder", "elbow", "neck"},
                                    &chain_),
              "");
  }
  /// The model's joint vector for arm angles (and flippers).
  Eigen::VectorXd q(double waist, double shoulder, double elbow, double neck, double flippers = 0.0) const
  {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model_.jointNames().size()));
    const char* names[5] = {"waist", "shoulder", "elbow", "neck", "flippers"};
    const double values[5] = {waist, shoulder, elbow, neck, flippers};
    for (int i = 0; i < 5; ++i)
      v[model_.jointIndex(names[i])] = values[i];
    return v;
  }
  std::string urdf_;
  k::Workspace ws_;
  k::CollisionModel model_;
  k::ArmChain chain_;
};
}  // namespace

TEST_F(RobotModel, HasEveryLinksGeometryAndSkipsAdjacentAndFixedPairs)
{
  std::vector<std::string> names;
  for (const auto& b : model_.bodies())
    names.push_back(b.name);
  for (const char* n : {"chassis", "left_track", "right_track", "flippers", "waist", "upper_arm", "forearm", "head",
                        "gripper", "front_zoom", "stereo_left", "stereo_right", "rear", "table", "ground"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  for (const char* j : {"waist", "shoulder", "elbow", "neck", "flippers"})
    EXPECT_GE(model_.jointIndex(j), 0) << j;
  auto paired = [&](const std::string& a, const std::string& b)
  {
    for (const auto& p : model_.pairs())
    {
      const std::string& x = model_.bodies()[static_cast<std::size_t>(p.a)].name;
      const std::string& y = model_.bodies()[static_cast<std::size_t>(p.b)].name;
      if ((x == a && y == b) || (x == b && y == a))
        return true;
    }
    return false;
  };
  EXPECT_TRUE(paired("gripper", "chassis"));
  EXPECT_TRUE(paired("gripper", "table"));
  EXPECT_TRUE(paired("head", "upper_arm"));
  EXPECT_TRUE(paired("forearm", "flippers"));
  EXPECT_FALSE(paired("waist", "chassis"));      // disabled: adjacent
  EXPECT_FALSE(paired("forearm", "upper_arm"));  // disabled: adjacent
  EXPECT_FALSE(paired("gripper", "head"));       // fixed to each other
  EXPECT_FALSE(paired("chassis", "table"));      // not the arm's
}

TEST_F(RobotModel, TheObservationPostureIsClear)
{
  const k::CollisionModel::Contact c = model_.nearest(q(0.0, 1.85, -1.5, 0.15), 1.0);
  ASSERT_GE(c.pair, 0);
  EXPECT_GT(c.d.distance, 0.02) << model_.describe(c);
}

TEST_F(RobotModel, AToolInsideTheChassisIsAnOverlapWithTheChassis)
{
  // The case: from the observation posture, the elbow held down until the
  // tool frame is at z = 0.002 m over x = -0.14 m (the chassis' box).
  Eigen::Vector4d arm(0.0, 1.85, -1.5, 0.15);
  for (int i = 0; i < 3000 && chain_.forward(Eigen::VectorXd(arm)).translation().z() > 0.01; ++i)
  {
    arm[2] -= 0.001;
    arm[3] += 1.0083 * 0.001;  // the neck follows the elbow
  }
  const Eigen::Vector3d tool = chain_.forward(Eigen::VectorXd(arm)).translation();
  ASSERT_LT(tool.z(), 0.01);
  const k::CollisionModel::Contact c = model_.nearest(q(arm[0], arm[1], arm[2], arm[3]), 0.1);
  ASSERT_GE(c.pair, 0);
  EXPECT_LT(c.d.distance, 0.0) << model_.describe(c);
  EXPECT_NE(model_.describe(c).find("chassis"), std::string::npos)
      << model_.describe(c) << " tool at " << tool.transpose();
}

TEST_F(RobotModel, DescribesTheNearestPairWithThePointOnTheSecond)
{
  k::CollisionModel::Contact c;
  c.pair = 0;
  c.d.distance = -0.01;
  c.d.point_b = Eigen::Vector3d(0.444, -0.001, 0.0);
  const auto& p = model_.pairs()[0];
  EXPECT_EQ(model_.describe(c), model_.bodies()[static_cast<std::size_t>(p.a)].name + " within 0.00 m of " +
                                    model_.bodies()[static_cast<std::size_t>(p.b)].name + " at (0.44, 0.00, 0.00)");
}

TEST(CollisionModelErrors, SayWhatIsWrong)
{
  k::CollisionModel m;
  k::Workspace ws;
  EXPECT_EQ(k::CollisionModel::create("", ws, {"waist"}, &m), "the URDF does not parse");
  const std::string mesh =
      "<robot name='r'><link name='base_link'><collision><geometry><mesh filename='x.stl'/></geometry></collision>"
      "</link></robot>";
  EXPECT_EQ(k::CollisionModel::create(mesh, ws, {}, &m),
            "link 'base_link': its collision geometry is a mesh; give a box, cylinder or sphere");
  ws.frame = "world";
  EXPECT_EQ(k::CollisionModel::create(mesh, ws, {}, &m), "no link 'world' (the workspace's frame) in the URDF");
  ws.frame = "base_link";
  const std::string one = "<robot name='r'><link name='base_link'/></robot>";
  EXPECT_EQ(k::CollisionModel::create(one, ws, {"waist"}, &m),
            "no movable joint 'waist' below 'base_link' in the URDF");
}
