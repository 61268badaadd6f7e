// The grasp scene as the robot's front camera sees it (issue 22): the camera pose from
// the URDF, the pinhole projection and the renderer, the ground-truth rule in
// base_link, the reachability of the datasets, and the model file's robot-view fields.
// No ROS.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "servosila_engineer/grasp/datasets.h"
#include "servosila_engineer/grasp/mlp.h"
#include "servosila_engineer/grasp/robot_kinematics.h"
#include "servosila_engineer/grasp/robot_view.h"
#include "servosila_engineer/grasp/vision.h"

using namespace servosila_engineer::grasp;

namespace
{
std::string urdf()
{
  std::string text;
  EXPECT_EQ(readTextFile(SERVOSILA_ARM_URDF, &text), "");
  return text;
}

double dot(const std::array<double, 3>& a, const std::array<double, 3>& b)
{
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

SceneObject box(double height, double length, double thesis_x = 0.49, double thesis_z = 0.5)
{
  SceneObject o;
  o.height = height;
  o.length = length;
  o.x = thesis_x;
  o.z = thesis_z;
  return o;
}

}  // namespace

TEST(RobotCamera, PoseFromTheUrdfAtTheObservationPosture)
{
  RobotView v = defaultRobotView();
  ASSERT_EQ(cameraPoseFromUrdf(urdf(), &v), "");
  // The shipped default pose is the forward kinematics' at the default posture.
  const RigidPose d = defaultCameraPose();
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(v.camera_pose.t[static_cast<std::size_t>(i)], d.t[static_cast<std::size_t>(i)], 1e-9);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(dot(v.camera_pose.axis(k), d.axis(k)), 1.0, 1e-9);
  // The optical axis (z) points forward and down in the arm's plane, at the pitch the
  // joints add up to (shoulder + elbow + neck - 90 degrees: neck 0 is the head down);
  // the image's x (right) is the robot's right (-y). (1e-5: the URDF writes pi / 2 as
  // 1.5708.)
  const auto z = v.camera_pose.axis(2), x = v.camera_pose.axis(0);
  const double pitch = 1.85 - 1.5 + 0.15 - 1.5708;
  EXPECT_NEAR(z[0], std::cos(pitch), 1e-5);
  EXPECT_NEAR(z[1], 0.0, 1e-5);
  EXPECT_NEAR(z[2], std::sin(pitch), 1e-5);
  EXPECT_NEAR(x[1], -1.0, 1e-5);
  // The camera sits in front of the waist, above the table.
  EXPECT_GT(v.camera_pose.t[2], v.table.top_z + 0.3);
  // Another posture, another pose: the waist turns the optical axis about z.
  v.posture.positions[0] = 0.5;
  ASSERT_EQ(cameraPoseFromUrdf(urdf(), &v), "");
  const auto z2 = v.camera_pose.axis(2);
  EXPECT_NEAR(std::atan2(z2[1], z2[0]), 0.5, 1e-5);
  // A posture outside the limits is refused.
  v.posture.positions[3] = -0.5;
  EXPECT_NE(cameraPoseFromUrdf(urdf(), &v), "");
}

TEST(RobotCamera, ProjectionFollowsTheIntrinsics)
{
  const RobotView v = defaultRobotView();
  EXPECT_NEAR(v.intrinsics.fx, 320.0 / std::tan(35.0 * M_PI / 180.0), 1e-9);
  EXPECT_DOUBLE_EQ(v.intrinsics.cx, 319.5);
  EXPECT_DOUBLE_EQ(v.intrinsics.cy, 179.5);
  const CameraIntrinsics full = defaultFrontZoomIntrinsics();
  EXPECT_EQ(full.width, 1280);
  EXPECT_DOUBLE_EQ(full.scaled(640, 360).cx, 319.5);
  // A point on the optical axis lands on the principal point; 0.1 m along the
  // camera's x and y axes at 1 m, fx * 0.1 and fy * 0.1 pixels off it.
  const auto& p = v.camera_pose;
  const auto at = [&](double a, double b, double c)
  {
    const auto x = p.axis(0), y = p.axis(1), z = p.axis(2);
    return std::array<double, 3>{p.t[0] + a * x[0] + b * y[0] + c * z[0], p.t[1] + a * x[1] + b * y[1] + c * z[1],
                                 p.t[2] + a * x[2] + b * y[2] + c * z[2]};
  };
  double u = 0, w = 0;
  ASSERT_TRUE(projectToImage(v, at(0, 0, 1.0), &u, &w));
  EXPECT_NEAR(u, v.intrinsics.cx, 1e-9);
  EXPECT_NEAR(w, v.intrinsics.cy, 1e-9);
  ASSERT_TRUE(projectToImage(v, at(0.1, -0.05, 1.0), &u, &w));
  EXPECT_NEAR(u, v.intrinsics.cx + 0.1 * v.intrinsics.fx, 1e-9);
  EXPECT_NEAR(w, v.intrinsics.cy - 0.05 * v.intrinsics.fy, 1e-9);
  EXPECT_FALSE(projectToImage(v, at(0, 0, -1.0), &u, &w));
}

TEST(RobotCamera, RenderedObjectLandsWhereTheProjectionSays)
{
  const RobotView v = defaultRobotView();
  RobotSceneRenderer r(v);
  ASSERT_TRUE(r.ok()) << r.error();
  SegmentParams seg;
  seg.min_area = v.min_area;
  RegionFinder finder(seg);
  // A small cube-like box at three places: the silhouette's centroid is the projection
  // of its centre up to a few pixels (the faces it shows).
  for (const auto& place : {std::array<double, 2>{0.25, 0.3}, {0.49, 0.5}, {0.73, 0.7}})
  {
    SceneObject o = box(0.025, 0.025, place[0], place[1]);
    RgbaFrame f;
    ASSERT_EQ(r.render(o, &f), "");
    ASSERT_EQ(f.width, 640);
    ASSERT_EQ(f.height, 360);
    Descriptors d;
    ASSERT_TRUE(finder.describe(f.data, f.width, f.height, f.stride, &d, nullptr, 4));
    double u = 0, w = 0;
    ASSERT_TRUE(projectToImage(v, objectCentreBase(o, v.table), &u, &w));
    EXPECT_NEAR(d.centroid_x - 1.0, u, 3.0);  // regionprops' centroid is 1-based
    EXPECT_NEAR(d.centroid_y - 1.0, w, 3.0);
  }
}

TEST(RobotGroundTruth, TheThesisRuleInBaseLink)
{
  TablePose t;
  // A flat box: a top grasp at its centre, 0.02 below its top, straight down.
  GripperPose g = robotGroundTruth(box(0.05, 0.07), t);
  EXPECT_NEAR(g.x, t.x, 1e-12);
  EXPECT_NEAR(g.y, t.y, 1e-12);
  EXPECT_NEAR(g.z, t.top_z + 0.05 - 0.02, 1e-12);
  EXPECT_DOUBLE_EQ(g.pitch, -90.0);
  EXPECT_TRUE(isTopGrasp(g));
  // A very flat one: half its height below the top.
  EXPECT_NEAR(robotGroundTruth(box(0.025, 0.05), t).z, t.top_z + 0.025 - 0.0125, 1e-12);
  // Tall and short: a side grasp at mid-height, horizontal.
  g = robotGroundTruth(box(0.16, 0.05), t);
  EXPECT_NEAR(g.z, t.top_z + 0.08, 1e-12);
  EXPECT_DOUBLE_EQ(g.pitch, 0.0);
  EXPECT_FALSE(isTopGrasp(g));
  // The boundaries, as the thesis's: length == height is a top grasp, height just
  // under 0.09 too, 0.09 with a shorter length is a side grasp.
  EXPECT_DOUBLE_EQ(robotGroundTruth(box(0.12, 0.12), t).pitch, -90.0);
  EXPECT_DOUBLE_EQ(robotGroundTruth(box(0.089, 0.05), t).pitch, -90.0);
  EXPECT_DOUBLE_EQ(robotGroundTruth(box(0.09, 0.05), t).pitch, 0.0);
  // Cylinders (0.10) and glasses (0.08): side grasps at mid-height.
  SceneObject c = box(0.05, 0.05);
  c.type = ObjectType::kCylinder;
  g = robotGroundTruth(c, t);
  EXPECT_DOUBLE_EQ(g.pitch, 0.0);
  EXPECT_NEAR(g.z, t.top_z + 0.05, 1e-12);
  c.type = ObjectType::kGlass;
  EXPECT_NEAR(robotGroundTruth(c, t).z, t.top_z + 0.04, 1e-12);
  // The thesis's grid corners map onto the area's corners: x 0.25 (the thesis's first
  // column) to the left (+y), z 0.3 (its first row) nearest the robot.
  g = robotGroundTruth(box(0.05, 0.07, 0.25, 0.3), t);
  EXPECT_NEAR(g.x, t.x - t.area_depth / 2, 1e-12);
  EXPECT_NEAR(g.y, t.y + t.area_width / 2, 1e-12);
  // The table's pose moves and turns the grasps with it.
  t.x = 0.5;
  t.y = 0.1;
  t.top_z = 0.05;
  t.yaw = M_PI / 2;
  g = robotGroundTruth(box(0.05, 0.07, 0.25, 0.3), t);
  EXPECT_NEAR(g.x, 0.5 - t.area_width / 2, 1e-12);
  EXPECT_NEAR(g.y, 0.1 - t.area_depth / 2, 1e-12);
  EXPECT_NEAR(g.z, 0.05 + 0.03, 1e-12);
  EXPECT_NEAR(g.yaw, 90.0, 1e-12);
}

TEST(RobotDatasets, EveryGraspIsReachableWithAFiveDegreeMargin)
{
  const RobotView v = defaultRobotView();
  const std::string u = urdf();
  for (const char* set : {"train", "mixed", "test1", "test2", "test3", "positions", "robot-mixed", "robot-shapes"})
  {
    std::vector<SceneObject> objects;
    std::string e;
    ASSERT_TRUE(robotDatasetObjects(set, 2, 5, &objects, &e)) << e;
    std::vector<GripperPose> grasps;
    for (const auto& o : objects)
      grasps.push_back(robotGroundTruth(o, v.table));
    ReachReport r;
    ASSERT_EQ(checkReachable(u, grasps, 0.0873, &r), "");
    EXPECT_EQ(r.checked, objects.size()) << set;
    EXPECT_EQ(r.reachable, objects.size()) << set << ": " << (r.failures.empty() ? "" : r.failures[0]);
    EXPECT_GE(r.min_limit_distance, 0.0873) << set;
  }
  // The check can fail: a table 0.3 m further away is out of reach.
  TablePose far = v.table;
  far.x += 0.3;
  std::vector<GripperPose> grasps = {robotGroundTruth(box(0.2, 0.2), far)};
  ReachReport r;
  ASSERT_EQ(checkReachable(u, grasps, 0.0873, &r), "");
  EXPECT_EQ(r.reachable, 0u);
  EXPECT_EQ(r.failures.size(), 1u);
}

TEST(RobotDatasets, RobotMixedIsTable5AtRandomPositionsWithCylindersAndGlasses)
{
  std::vector<SceneObject> a, b, positions;
  std::string e;
  ASSERT_TRUE(robotDatasetObjects("robot-mixed", 11, 3, &a, &e)) << e;
  ASSERT_TRUE(robotDatasetObjects("positions", 11, 3, &positions, &e)) << e;
  ASSERT_EQ(a.size(), 49u * 3 + 3 + 3);
  // Its boxes are the positions set's (the same seed), then 3 cylinders and 3 glasses.
  for (std::size_t i = 0; i < positions.size(); ++i)
  {
    EXPECT_EQ(a[i].type, ObjectType::kBox);
    EXPECT_EQ(a[i].x, positions[i].x);
    EXPECT_EQ(a[i].z, positions[i].z);
    EXPECT_EQ(a[i].height, positions[i].height);
    EXPECT_EQ(a[i].length, positions[i].length);
    EXPECT_EQ(a[i].yaw, 0.0);
  }
  for (std::size_t i = positions.size(); i < a.size(); ++i)
  {
    EXPECT_EQ(a[i].type, i < positions.size() + 3 ? ObjectType::kCylinder : ObjectType::kGlass);
    EXPECT_GE(a[i].x, 0.25);
    EXPECT_LE(a[i].x, 0.73);
    EXPECT_GE(a[i].z, 0.3);
    EXPECT_LE(a[i].z, 0.7);
  }
  // Another seed, other positions (the validation set is not the training set).
  ASSERT_TRUE(robotDatasetObjects("robot-mixed", 12, 3, &b, &e)) << e;
  ASSERT_EQ(b.size(), a.size());
  EXPECT_NE(a[0].x, b[0].x);
  EXPECT_NE(a.back().x, b.back().x);
  EXPECT_FALSE(robotDatasetObjects("nothing", 1, 3, &b, &e));
  EXPECT_NE(e.find("robot-mixed"), std::string::npos) << e;
}

TEST(RobotDatasets, EveryTrainingObjectIsSeenWhole)
{
  // Every object of Table 5 on the grid gives a region, and no region touches the
  // image's border (the view holds the largest objects at the area's corners).
  const RobotView v = defaultRobotView();
  RobotSceneRenderer r(v);
  ASSERT_TRUE(r.ok()) << r.error();
  std::vector<SceneObject> objects;
  std::string e;
  ASSERT_TRUE(robotDatasetObjects("mixed", 1, 5, &objects, &e)) << e;
  SegmentParams seg;
  seg.min_area = v.min_area;
  for (std::size_t i = 0; i < objects.size(); i += 7)
  {
    RgbaFrame f;
    ASSERT_EQ(r.render(objects[i], &f), "");
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(f.width) * f.height * 3);
    rgbaToRgb(f, rgb.data());
    const auto mask = hueMask(rgb.data(), f.width, f.height, static_cast<std::size_t>(f.width) * 3, seg);
    std::size_t area = 0, border = 0;
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x)
        if (mask[static_cast<std::size_t>(y) * f.width + x])
        {
          ++area;
          border += x == 0 || y == 0 || x == f.width - 1 || y == f.height - 1;
        }
    EXPECT_GT(area, v.min_area) << i;
    EXPECT_EQ(border, 0u) << i;
  }
}

TEST(RobotModelFile, RoundTripWithTheRobotView)
{
  Model m;
  m.net = Mlp({7, 15, 10, 4});
  std::mt19937_64 rng(3);
  m.net.initNguyenWidrow(rng);
  m.input.min = Eigen::VectorXd::Constant(7, -1.0);
  m.input.max = Eigen::VectorXd::Constant(7, 2.0);
  m.output.min = Eigen::VectorXd::Constant(4, -90.0);
  m.output.max = Eigen::VectorXd::Constant(4, 1.0);
  m.frame = "base_link";
  m.outputs = {"x", "y", "z", "pitch"};
  m.has_robot_view = true;
  m.robot_view = defaultRobotView();
  m.robot_view.table.x = 0.47;
  m.robot_view.table.yaw = 0.1;
  m.robot_view.posture.positions[1] = 1.8;
  m.robot_view.intrinsics_source = "/tmp/front_zoom.yaml";
  const std::string path = testing::TempDir() + "grasp_robot_model.yaml";
  ASSERT_EQ(saveModel(m, path, "test"), "");
  Model back;
  ASSERT_EQ(loadModel(path, &back), "");
  EXPECT_EQ(back.frame, "base_link");
  EXPECT_EQ(back.outputs, m.outputs);
  ASSERT_TRUE(back.has_robot_view);
  const RobotView& b = back.robot_view;
  EXPECT_EQ(b.frame, "base_link");
  EXPECT_EQ(b.camera_frame, "front_zoom_optical_frame");
  EXPECT_EQ(b.posture.joints, m.robot_view.posture.joints);
  EXPECT_EQ(b.posture.positions, m.robot_view.posture.positions);
  EXPECT_EQ(b.camera_pose.t, m.robot_view.camera_pose.t);
  EXPECT_EQ(b.camera_pose.q, m.robot_view.camera_pose.q);
  EXPECT_EQ(b.intrinsics.fx, m.robot_view.intrinsics.fx);
  EXPECT_EQ(b.intrinsics.width, 640);
  EXPECT_EQ(b.intrinsics_source, "/tmp/front_zoom.yaml");
  EXPECT_EQ(b.table.x, 0.47);
  EXPECT_EQ(b.table.yaw, 0.1);
  EXPECT_EQ(b.min_area, m.robot_view.min_area);
  Eigen::VectorXd in(7);
  in << 1, 2, 3, 4, 5, 6, 7;
  EXPECT_EQ(back.predict(in), m.predict(in));
  // What grasp_estimator can check with it.
  EXPECT_EQ(checkModelFrame(back, "base_link", "front_zoom_optical_frame"), "");
  EXPECT_NE(checkModelFrame(back, "grasp_world"), "");
  EXPECT_NE(checkModelFrame(back, "base_link", "stereo_left_optical_frame"), "");
  std::string why;
  EXPECT_NEAR(
      postureDeviation(back, {"neck", "elbow", "shoulder", "waist", "flippers"}, {0.15, -1.5, 1.9, 0.0, 1.0}, &why),
      0.1, 1e-12);
  EXPECT_TRUE(std::isnan(postureDeviation(back, {"waist", "shoulder", "elbow"}, {0, 1.8, -1.5}, &why)));
  EXPECT_NE(why.find("neck"), std::string::npos);
  // A robot_view block with a field missing is refused, naming it.
  std::ifstream f(path);
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto at = text.find("  min_area:");
  ASSERT_NE(at, std::string::npos);
  text.erase(at, text.find('\n', at) - at + 1);
  std::ofstream(path) << text;
  const std::string e = loadModel(path, &back);
  EXPECT_NE(e.find("robot_view.min_area"), std::string::npos) << e;
  std::remove(path.c_str());
}

TEST(RobotModelFile, TheThesisModelStillLoadsInItsFrame)
{
  Model m;
  ASSERT_EQ(loadModel(std::string(SERVOSILA_SOURCE_DIR) + "/config/grasp_model.yaml", &m), "");
  EXPECT_EQ(m.frame, "grasp_world");
  EXPECT_EQ(m.outputs, (std::vector<std::string>{"x", "y", "z", "roll"}));
  EXPECT_FALSE(m.has_robot_view);
  EXPECT_EQ(checkModelFrame(m, "grasp_world"), "");
  EXPECT_NE(checkModelFrame(m, "grasp_world", "front_zoom_optical_frame"), "");
  EXPECT_NE(checkModelFrame(m, "base_link"), "");
  EXPECT_TRUE(std::isnan(postureDeviation(m, {"waist"}, {0.0})));
  // Saved again, a thesis model has no new fields.
  const std::string path = testing::TempDir() + "grasp_thesis_model.yaml";
  ASSERT_EQ(saveModel(m, path), "");
  std::ifstream f(path);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text.find("frame:"), std::string::npos);
  EXPECT_EQ(text.find("robot_view:"), std::string::npos);
  std::remove(path.c_str());
}

TEST(RobotModelFile, TheShippedRobotModelIsForTheDefaultView)
{
  Model m;
  ASSERT_EQ(loadModel(std::string(SERVOSILA_SOURCE_DIR) + "/config/grasp_model_robot.yaml", &m), "");
  EXPECT_EQ(checkModelFrame(m, "base_link", "front_zoom_optical_frame"), "");
  const RobotView d = defaultRobotView();
  EXPECT_EQ(postureDeviation(m, d.posture.joints, d.posture.positions), 0.0);
  EXPECT_EQ(m.outputs, (std::vector<std::string>{"x", "y", "z", "pitch"}));
}
