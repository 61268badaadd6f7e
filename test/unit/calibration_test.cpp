// The calibration file and checks of the camera driver (camera/calibration.h):
// round trips exact to the bit, what cameracalibrator.py writes loads, and each kind
// of bad file is refused with a reason that names it.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "servosila_engineer/camera/calibration.h"

using servosila_engineer::camera::Calibration;
using servosila_engineer::camera::LoadResult;
namespace cam = servosila_engineer::camera;

namespace
{
Calibration lab(const std::string& model = cam::kPlumbBob)
{
  Calibration c;
  c.camera_name = "stereo_left";
  c.width = 744;
  c.height = 480;
  c.distortion_model = model;
  c.D = model == cam::kEquidistant ? std::vector<double>{0.1, -0.01, 0.003, -0.0004}
                                   : std::vector<double>{-0.2870, 0.0810, 1.3e-4, -2.1e-4, 0.0};
  c.K = {340.123456789012345, 0, 371.9, 0, 340.5, 240.25, 0, 0, 1};
  c.R = {0.9999, -0.01, 0.001, 0.01, 0.9999, 0.0002, -0.001, -0.0002, 1.0};
  c.P = {338.1, 0, 370.2, -73.70580, 0, 338.1, 241.7, 0, 0, 0, 1, 0};
  return c;
}

std::string tempDir()
{
  char t[] = "/tmp/calibration_testXXXXXX";
  return ::mkdtemp(t);
}

void write(const std::string& path, const std::string& text)
{
  std::ofstream(path) << text;
}

// What camera_calibration_parsers (and so cameracalibrator.py's Commit through a
// driver using camera_info_manager) writes, as saved by a real run.
const char* kParsersYaml = R"(image_width: 744
image_height: 480
camera_name: stereo_left
camera_matrix:
  rows: 3
  cols: 3
  data: [340.2, 0, 372.1, 0, 340.4, 239.8, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28, 0.08, 0.0001, -0.0002, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [300.1, 0, 370, 0, 0, 300.1, 240, 0, 0, 0, 1, 0]
)";
}  // namespace

TEST(Calibration, SaveThenLoadGivesBackTheSameBits)
{
  const std::string dir = tempDir();
  for (const char* model : {cam::kPlumbBob, cam::kEquidistant})
  {
    const Calibration c = lab(model);
    const std::string path = dir + "/deeper/camera_info/" + model + ".yaml";  // folders are created
    ASSERT_EQ("", cam::saveCalibrationFile(path, c));
    Calibration back;
    std::string error;
    ASSERT_EQ(LoadResult::kLoaded, cam::loadCalibrationFile(path, &back, &error)) << error;
    EXPECT_EQ(c.camera_name, back.camera_name);
    EXPECT_EQ(c.distortion_model, back.distortion_model);
    EXPECT_EQ(c.width, back.width);
    EXPECT_EQ(c.height, back.height);
    EXPECT_EQ(c.K, back.K);  // exact: 17 significant digits
    EXPECT_EQ(c.D, back.D);
    EXPECT_EQ(c.R, back.R);
    EXPECT_EQ(c.P, back.P);
    EXPECT_EQ("", cam::checkCalibration(back, 744, 480));
  }
}

TEST(Calibration, ANameThatIsNotPlainYamlIsQuotedAndReadBack)
{
  const std::string dir = tempDir();
  for (const std::string name : {"front zoom: #1", "[rear]", "-x", "say \"cheese\" \\o/"})
  {
    Calibration c = lab();
    c.camera_name = name;
    ASSERT_EQ("", cam::saveCalibrationFile(dir + "/n.yaml", c));
    Calibration back;
    std::string error;
    ASSERT_EQ(LoadResult::kLoaded, cam::loadCalibrationFile(dir + "/n.yaml", &back, &error)) << name << ": " << error;
    EXPECT_EQ(name, back.camera_name);
  }
}

TEST(Calibration, LoadsWhatCameraCalibrationParsersWrites)
{
  Calibration c;
  ASSERT_EQ("", cam::parseCalibrationYaml(kParsersYaml, "ost.yaml", &c));
  EXPECT_EQ("stereo_left", c.camera_name);
  EXPECT_DOUBLE_EQ(340.2, c.K[0]);
  EXPECT_DOUBLE_EQ(239.8, c.K[5]);
  EXPECT_EQ(5u, c.D.size());
  EXPECT_DOUBLE_EQ(300.1, c.P[0]);
  EXPECT_EQ("", cam::checkCalibration(c, 744, 480));
}

TEST(Calibration, NoFileIsUncalibratedNotAnError)
{
  Calibration c;
  std::string error;
  EXPECT_EQ(LoadResult::kNoFile, cam::loadCalibrationFile(tempDir() + "/none.yaml", &c, &error));
  const Calibration u = cam::uncalibrated("rear", 744, 480);
  EXPECT_FALSE(u.calibrated());
  EXPECT_EQ(744, u.width);
  EXPECT_EQ(0.0, u.K[0]);
  EXPECT_EQ("", cam::checkCalibration(u, 744, 480));
}

TEST(Calibration, WrongSizeIsRefusedSayingBothSizes)
{
  const std::string e = cam::checkCalibration(lab(), 1280, 720);
  EXPECT_NE(std::string::npos, e.find("744x480")) << e;
  EXPECT_NE(std::string::npos, e.find("1280x720")) << e;
  EXPECT_NE("", cam::checkCalibration(cam::uncalibrated("x", 640, 480), 744, 480));
}

TEST(Calibration, UnknownModelAndWrongCoefficientCountAreRefused)
{
  Calibration c = lab();
  c.distortion_model = "fisheye";
  EXPECT_NE(std::string::npos, cam::checkCalibration(c, 744, 480).find("unknown distortion model 'fisheye'"));
  c = lab(cam::kEquidistant);
  c.D.push_back(0.0);
  EXPECT_NE(std::string::npos, cam::checkCalibration(c, 744, 480).find("takes 4"));
  c = lab(cam::kRationalPolynomial);
  EXPECT_NE(std::string::npos, cam::checkCalibration(c, 744, 480).find("takes 8"));
  c.D.resize(8, 0.0);
  EXPECT_EQ("", cam::checkCalibration(c, 744, 480));
}

TEST(Calibration, NonFiniteAndNonPositiveFocalLengthsAreRefused)
{
  Calibration c = lab();
  c.D[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE("", cam::checkCalibration(c, 744, 480));
  c = lab();
  c.P[11] = std::numeric_limits<double>::infinity();
  EXPECT_NE("", cam::checkCalibration(c, 744, 480));
  c = lab();
  c.K[4] = -340;
  EXPECT_NE(std::string::npos, cam::checkCalibration(c, 744, 480).find("focal"));
  c = lab();
  c.P[0] = 0;
  EXPECT_NE(std::string::npos, cam::checkCalibration(c, 744, 480).find("P's focal"));
}

TEST(Calibration, MalformedFilesSayWhichFileAndWhat)
{
  const std::string dir = tempDir();
  const std::string bad_yaml = dir + "/bad.yaml";
  write(bad_yaml, "image_width: [744\nimage_height: 480\n");
  Calibration c;
  std::string error;
  EXPECT_EQ(LoadResult::kError, cam::loadCalibrationFile(bad_yaml, &c, &error));
  EXPECT_NE(std::string::npos, error.find(bad_yaml)) << error;
  EXPECT_NE(std::string::npos, error.find("line")) << error;  // yaml-cpp's position

  std::string short_k = kParsersYaml;
  short_k.replace(short_k.find("0, 0, 1]"), 8, "0, 0]");
  EXPECT_NE(std::string::npos, cam::parseCalibrationYaml(short_k, "k.yaml", &c).find("camera_matrix"));
  std::string no_p = kParsersYaml;
  no_p.resize(no_p.find("projection_matrix"));
  EXPECT_NE(std::string::npos, cam::parseCalibrationYaml(no_p, "p.yaml", &c).find("projection_matrix"));
  std::string text_k = kParsersYaml;
  text_k.replace(text_k.find("340.2"), 5, "abc");
  const std::string e = cam::parseCalibrationYaml(text_k, "t.yaml", &c);
  EXPECT_NE(std::string::npos, e.find("t.yaml")) << e;
  EXPECT_NE("", cam::parseCalibrationYaml("- 1\n- 2\n", "list.yaml", &c));
  EXPECT_NE("", cam::parseCalibrationYaml("", "empty.yaml", &c));
  EXPECT_EQ(LoadResult::kError, cam::loadCalibrationFile(dir, &c, &error));  // a folder
}

TEST(Calibration, UnwritablePathIsReported)
{
  const std::string dir = tempDir();
  write(dir + "/file", "x");
  const std::string e = cam::saveCalibrationFile(dir + "/file/sub/c.yaml", lab());
  EXPECT_NE(std::string::npos, e.find("cannot write")) << e;
  if (::geteuid() != 0)  // root writes anywhere: the mode check only means something for a user
  {
    ::chmod(dir.c_str(), 0500);
    EXPECT_NE("", cam::saveCalibrationFile(dir + "/c.yaml", lab()));
    ::chmod(dir.c_str(), 0700);
  }
  EXPECT_NE("", cam::saveCalibrationFile("/proc/calibration_test.yaml", lab()));  // even root cannot
}

TEST(Calibration, UrlsResolveAsCameraInfoManagerDoes)
{
  auto pkg = [](const std::string& p) { return p == "servosila_engineer" ? std::string("/opt/pkg") : std::string(); };
  std::string path;
  ASSERT_EQ("", cam::resolveCalibrationUrl("", "rear", "/home/r/.ros", pkg, &path));
  EXPECT_EQ("/home/r/.ros/camera_info/rear.yaml", path);
  ASSERT_EQ("",
            cam::resolveCalibrationUrl("file://${ROS_HOME}/camera_info/${NAME}.yaml", "front_zoom", "/rh", pkg, &path));
  EXPECT_EQ("/rh/camera_info/front_zoom.yaml", path);
  ASSERT_EQ("", cam::resolveCalibrationUrl("package://servosila_engineer/config/x.yaml", "n", "/rh", pkg, &path));
  EXPECT_EQ("/opt/pkg/config/x.yaml", path);
  EXPECT_NE("", cam::resolveCalibrationUrl("package://nope/x.yaml", "n", "/rh", pkg, &path));
  EXPECT_NE("", cam::resolveCalibrationUrl("package://servosila_engineer", "n", "/rh", pkg, &path));
  EXPECT_NE("", cam::resolveCalibrationUrl("http://x/y.yaml", "n", "/rh", pkg, &path));
  EXPECT_NE("", cam::resolveCalibrationUrl("file://relative.yaml", "n", "/rh", pkg, &path));
}
