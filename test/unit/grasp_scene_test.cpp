// The grasp scene: the thesis's ground-truth rule, and the OSMesa renderer (real
// off-screen Mesa, no display) with the segmentation on what it draws, and the
// thesis's object sets and data files. No ROS.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "servosila_engineer/grasp/datasets.h"
#include "servosila_engineer/grasp/renderer.h"
#include "servosila_engineer/grasp/vision.h"

using namespace servosila_engineer::grasp;

TEST(GraspRule, TopAndSideGraspsAsAppendixA)
{
  SceneObject box;
  box.height = 0.05;
  box.length = 0.07;
  box.x = 0.37;
  box.z = 0.4;
  GripperPose g = groundTruthGrasp(box);
  EXPECT_DOUBLE_EQ(g.x, 0.37);
  EXPECT_NEAR(g.y, 0.435 + 0.025 + 0.4 * 0.05 + 0.04, 1e-12);
  EXPECT_DOUBLE_EQ(g.z, 0.4);
  EXPECT_DOUBLE_EQ(g.roll, 0.0);
  // Tall and short: a side grasp, reaching in along the yaw.
  box.height = 0.16;
  box.length = 0.05;
  box.yaw = 30.0;
  g = groundTruthGrasp(box);
  EXPECT_NEAR(g.x, 0.37 - (0.4 * 0.05 + 0.04) * 0.5, 1e-12);
  EXPECT_NEAR(g.y, 0.435 + 0.08, 1e-12);
  EXPECT_NEAR(g.z, 0.4 - (0.4 * 0.05 + 0.04) * std::sqrt(3.0) / 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(g.roll, -90.0);
  EXPECT_DOUBLE_EQ(g.yaw, 30.0);
  // The boundaries: length == height is a top grasp; height just under 0.09 too.
  box.yaw = 0.0;
  box.height = box.length = 0.12;
  EXPECT_DOUBLE_EQ(groundTruthGrasp(box).roll, 0.0);
  box.height = 0.089;
  box.length = 0.05;
  EXPECT_DOUBLE_EQ(groundTruthGrasp(box).roll, 0.0);
  box.height = 0.09;
  EXPECT_DOUBLE_EQ(groundTruthGrasp(box).roll, -90.0);
  // Cylinder (r 0.015, h 0.10) and glass (0.025 scale, h 0.08): side grasps at mid-height.
  SceneObject c;
  c.type = ObjectType::kCylinder;
  c.x = 0.5;
  c.z = 0.6;
  g = groundTruthGrasp(c);
  EXPECT_DOUBLE_EQ(g.x, 0.5);
  EXPECT_NEAR(g.y, 0.435 + 0.05, 1e-12);
  // + 0.0041 / 2: Appendix A's cylinder grasp has this term (scene.cpp quotes it).
  EXPECT_NEAR(g.z, 0.6 - (0.015 * 0.4 + 0.04) + 0.0041 / 2, 1e-12);
  EXPECT_DOUBLE_EQ(g.roll, -90.0);
  c.type = ObjectType::kGlass;
  g = groundTruthGrasp(c);
  EXPECT_NEAR(g.y, 0.435 + 0.04, 1e-12);
  EXPECT_NEAR(g.z, 0.6 - (0.025 * 0.4 + 0.04), 1e-12);
  ObjectType t;
  EXPECT_TRUE(parseObjectType("glass", &t));
  EXPECT_EQ(t, ObjectType::kGlass);
  EXPECT_FALSE(parseObjectType("sphere", &t));
}

TEST(Renderer, DrawsTheSceneDeterministically)
{
  SceneRenderer r;
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.width(), 900);
  EXPECT_EQ(r.height(), 600);
  SceneObject box;
  box.height = 0.05;
  box.length = 0.07;
  box.x = 0.49;
  box.z = 0.5;
  std::vector<std::uint8_t> a, b, with_gripper;
  ASSERT_EQ(r.render(box, nullptr, &a), "");
  ASSERT_EQ(a.size(), 900u * 600u * 3u);
  ASSERT_EQ(r.render(box, nullptr, &b), "");
  EXPECT_EQ(a, b) << "the same scene renders the same pixels";
  const GripperPose g = groundTruthGrasp(box);
  ASSERT_EQ(r.render(box, &g, &with_gripper), "");
  EXPECT_NE(a, with_gripper) << "the gripper is drawn";
  // The yellow box is the largest region in the hue band, with a plausible size.
  Descriptors d;
  std::string why;
  ASSERT_TRUE(describeLargestRegion(a.data(), 900, 600, 2700, SegmentParams(), &d, &why)) << why;
  EXPECT_GT(d.area, 1000u);
  EXPECT_LT(d.area, 20000u);
  // Moving the box along x moves it right in the image; along z, to the left.
  SceneObject right = box, left = box;
  right.x += 0.1;
  left.z += 0.1;
  Descriptors dr, dl;
  ASSERT_EQ(r.render(right, nullptr, &b), "");
  ASSERT_TRUE(describeLargestRegion(b.data(), 900, 600, 2700, SegmentParams(), &dr, &why)) << why;
  ASSERT_EQ(r.render(left, nullptr, &b), "");
  ASSERT_TRUE(describeLargestRegion(b.data(), 900, 600, 2700, SegmentParams(), &dl, &why)) << why;
  EXPECT_GT(dr.centroid_x, d.centroid_x + 20);
  EXPECT_LT(dl.centroid_x, d.centroid_x - 20);
  // A cylinder and a glass are yellow too.
  SceneObject c;
  c.type = ObjectType::kCylinder;
  c.x = 0.4;
  c.z = 0.5;
  ASSERT_EQ(r.render(c, nullptr, &b), "");
  EXPECT_TRUE(describeLargestRegion(b.data(), 900, 600, 2700, SegmentParams(), &d, &why)) << why;
  c.type = ObjectType::kGlass;
  ASSERT_EQ(r.render(c, nullptr, &b), "");
  EXPECT_TRUE(describeLargestRegion(b.data(), 900, 600, 2700, SegmentParams(), &d, &why)) << why;
}

TEST(Renderer, BadSizeIsAnError)
{
  SceneRenderer r(0, 600);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error().find("out of range"), std::string::npos) << r.error();
  std::vector<std::uint8_t> rgb;
  EXPECT_FALSE(r.render(SceneObject(), nullptr, &rgb).empty());
}

TEST(Datasets, TheThesisSetsAndDataFiles)
{
  std::vector<SceneObject> objects;
  std::string e;
  ASSERT_TRUE(datasetObjects("train", 1, 5, &objects, &e)) << e;
  EXPECT_EQ(objects.size(), 1225u) << "49 boxes on the 5 x 5 grid";
  EXPECT_DOUBLE_EQ(objects[0].x, 0.25);
  EXPECT_DOUBLE_EQ(objects[24].x, 0.73);
  EXPECT_DOUBLE_EQ(objects[24].z, 0.7);
  ASSERT_TRUE(datasetObjects("test1", 1, 5, &objects, &e));
  EXPECT_EQ(objects.size(), 42u * 5u);
  for (const auto& o : objects)
  {
    EXPECT_GE(o.x, 0.25);
    EXPECT_LE(o.x, 0.73);
    EXPECT_GE(o.z, 0.3);
    EXPECT_LE(o.z, 0.7);
  }
  std::vector<SceneObject> again;
  ASSERT_TRUE(datasetObjects("test1", 1, 5, &again, &e));
  EXPECT_DOUBLE_EQ(again[17].x, objects[17].x) << "the seed fixes the positions";
  ASSERT_TRUE(datasetObjects("test2", 1, 5, &objects, &e));
  EXPECT_EQ(objects.size(), 30u * 5u);
  ASSERT_TRUE(datasetObjects("test3", 1, 5, &objects, &e));
  EXPECT_EQ(objects.size(), 50u);
  EXPECT_EQ(objects.front().type, ObjectType::kCylinder);
  EXPECT_EQ(objects.back().type, ObjectType::kGlass);
  ASSERT_TRUE(datasetObjects("mixed", 1, 5, &objects, &e));
  EXPECT_EQ(objects.size(), 1225u + 50u);
  EXPECT_FALSE(datasetObjects("test4", 1, 5, &objects, &e));
  EXPECT_NE(e.find("unknown set 'test4'"), std::string::npos) << e;

  const char* dir = std::getenv("TMPDIR");
  const std::string path = std::string(dir ? dir : "/tmp") + "/servosila_grasp_data.txt";
  std::vector<DataRow> rows(2);
  rows[0].features = {1, 2, 3, 4, 5, 6, 7};
  rows[0].pose = GripperPose{0.1, 0.2, 0.3, -90, 0, 0};
  rows[1].features = {1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 0.75};
  ASSERT_EQ(writeDataFile(path, rows, "test"), "");
  std::vector<DataRow> back;
  ASSERT_EQ(readDataFile(path, &back), "");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_DOUBLE_EQ(back[0].pose.roll, -90);
  EXPECT_DOUBLE_EQ(back[1].features[6], 0.75);
  std::ofstream(path, std::ios::app) << "1 2 3\n";
  e = readDataFile(path, &back);
  EXPECT_NE(e.find(":5: expected 13 numbers"), std::string::npos) << e;
  std::remove(path.c_str());
}
