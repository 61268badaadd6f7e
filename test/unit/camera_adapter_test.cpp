// The camera adapter's pure parts, no roscore: the in-process stamp board used for
// the stereo skew, and the dynamic_reconfigure description built from V4L2 controls.
#include <gtest/gtest.h>

#include "servosila_engineer/ros/camera_controls.h"
#include "servosila_engineer/ros/stamp_board.h"

using servosila_engineer::StampBoard;
using servosila_engineer::camera::ControlInfo;

TEST(StampBoard, NearestWithinDistance)
{
  StampBoard& b = StampBoard::instance();
  b.forget("/a");
  double s = 0.0;
  EXPECT_FALSE(b.nearest("/a", 1.0, 0.1, &s)) << "nothing posted yet";
  for (int i = 0; i < 40; ++i)
    b.post("/a", 100.0 + i / 30.0);  // 30 Hz; only the last 16 are kept
  ASSERT_TRUE(b.nearest("/a", 100.0 + 39 / 30.0 + 0.004, 1.0 / 30, &s));
  EXPECT_DOUBLE_EQ(s, 100.0 + 39 / 30.0);
  ASSERT_TRUE(b.nearest("/a", 100.0 + 30.4 / 30.0, 1.0 / 30, &s));
  EXPECT_DOUBLE_EQ(s, 100.0 + 30 / 30.0);
  EXPECT_FALSE(b.nearest("/a", 100.0 + 5 / 30.0, 0.01, &s)) << "frame 5 has left the ring";
  EXPECT_FALSE(b.nearest("/a", 200.0, 0.5, &s));
  EXPECT_FALSE(b.nearest("/b", 100.0, 10.0, &s)) << "another camera";
  b.forget("/a");
  EXPECT_FALSE(b.nearest("/a", 100.0 + 39 / 30.0, 1.0, &s));
}

TEST(CameraControls, DescriptionFromDeviceControls)
{
  std::vector<ControlInfo> cs(4);
  cs[0].name = "brightness";
  cs[0].label = "Brightness";
  cs[0].minimum = 0;
  cs[0].maximum = 255;
  cs[0].default_value = 128;
  cs[0].value = 200;
  cs[1].name = "horizontal_flip";
  cs[1].label = "Horizontal Flip";
  cs[1].type = ControlInfo::Type::kBoolean;
  cs[1].maximum = 1;
  cs[1].value = 1;
  cs[2].name = "menu";
  cs[2].label = "It's a menu";
  cs[2].type = ControlInfo::Type::kMenu;
  cs[2].maximum = 1;
  cs[2].menu = {{0, "Ze'ro"}, {1, "One"}};
  cs[3].name = "read_only";
  cs[3].read_only = true;
  cs[3].maximum = 5000000000LL;  // beyond int32: clamped, but read-only is left out anyway
  const auto d = servosila_engineer::describeControls(cs);
  ASSERT_EQ(d.groups.size(), 1u);
  EXPECT_EQ(d.groups[0].name, "Default");
  ASSERT_EQ(d.groups[0].parameters.size(), 3u) << "the read-only control is not offered";
  EXPECT_EQ(d.groups[0].parameters[0].type, "int");
  EXPECT_EQ(d.groups[0].parameters[1].type, "bool");
  const std::string& em = d.groups[0].parameters[2].edit_method;
  EXPECT_NE(em.find("'enum'"), std::string::npos) << em;
  EXPECT_NE(em.find("'Ze\\'ro'"), std::string::npos) << "quotes must be escaped for the Python clients: " << em;
  ASSERT_EQ(d.max.ints.size(), 2u);
  EXPECT_EQ(d.max.ints[0].value, 255);
  EXPECT_EQ(d.dflt.ints[0].value, 128);
  ASSERT_EQ(d.max.bools.size(), 1u);
  EXPECT_TRUE(d.max.bools[0].value);
  const auto v = servosila_engineer::controlValues(cs);
  EXPECT_EQ(v.ints[0].value, 200);
  EXPECT_TRUE(v.bools[0].value);
  ASSERT_EQ(v.groups.size(), 1u);
  EXPECT_EQ(v.groups[0].name, "Default");
}
