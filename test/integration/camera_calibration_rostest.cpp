// The camera driver's calibration against a real roscore (camera_calibration.test):
// the set_camera_info service that cameracalibrator.py's Commit calls, what the
// camera publishes after it (from the next frame on), the file it saves, what a
// restarted driver loads (exactly the same K, D, R and P), and the bad cases: a
// calibration of another size, an unknown model, a malformed file, an unwritable URL.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/SetCameraInfo.h>

#include <opencv2/imgproc.hpp>

#include "servosila_engineer/camera/calibration.h"
#include "servosila_engineer/camera/v4l2_output.h"
#include "servosila_test/camera_helpers.h"
#include "servosila_test/wait_for.h"

namespace cam = servosila_engineer::camera;
using servosila_test::waitFor;

namespace
{
// The camera_info and image messages of one camera, as they arrive.
class CameraWatch
{
public:
  CameraWatch(ros::NodeHandle& nh, const std::string& ns)
  {
    info_sub_ = nh.subscribe<sensor_msgs::CameraInfo>(ns + "/camera_info", 20,
                                                      [this](const sensor_msgs::CameraInfoConstPtr& m)
                                                      {
                                                        std::lock_guard<std::mutex> l(mutex_);
                                                        infos_.push_back(*m);
                                                      });
    image_sub_ = nh.subscribe<sensor_msgs::Image>(ns + "/image_raw", 20,
                                                  [this](const sensor_msgs::ImageConstPtr& m)
                                                  {
                                                    std::lock_guard<std::mutex> l(mutex_);
                                                    images_[m->header.stamp.toNSec()] = m->header.frame_id;
                                                  });
  }
  /// The first camera_info stamped after t, waiting up to 10 s.
  bool infoAfter(const ros::Time& t, sensor_msgs::CameraInfo* out)
  {
    return waitFor(
        [&]
        {
          std::lock_guard<std::mutex> l(mutex_);
          for (const auto& i : infos_)
            if (i.header.stamp > t)
            {
              *out = i;
              return true;
            }
          return false;
        },
        10.0);
  }
  std::vector<sensor_msgs::CameraInfo> infos()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return infos_;
  }
  std::map<std::uint64_t, std::string> images()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return images_;
  }

private:
  std::mutex mutex_;
  std::vector<sensor_msgs::CameraInfo> infos_;
  std::map<std::uint64_t, std::string> images_;
  ros::Subscriber info_sub_, image_sub_;
};

sensor_msgs::CameraInfo calibration160(const std::string& model)
{
  sensor_msgs::CameraInfo c;
  c.width = 160;
  c.height = 120;
  c.distortion_model = model;
  c.D = model == cam::kEquidistant ? std::vector<double>{0.0123456789012345, -0.002, 3e-4, -1e-5}
                                   : std::vector<double>{-0.2871234567890123, 0.081, 1.3e-4, -2.1e-4, 0.0};
  c.K = {101.23456789012345, 0, 79.5, 0, 101.5, 59.75, 0, 0, 1};
  c.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  c.P = {99.125, 0, 78.5, 0, 0, 99.125, 60.25, 0, 0, 0, 1, 0};
  return c;
}

void expectSameCalibration(const sensor_msgs::CameraInfo& want, const sensor_msgs::CameraInfo& got)
{
  EXPECT_EQ(want.width, got.width);
  EXPECT_EQ(want.height, got.height);
  EXPECT_EQ(want.distortion_model, got.distortion_model);
  EXPECT_EQ(want.D, got.D);  // exact, to the bit
  EXPECT_EQ(want.K, got.K);
  EXPECT_EQ(want.R, got.R);
  EXPECT_EQ(want.P, got.P);
}

bool callSet(const std::string& ns, const sensor_msgs::CameraInfo& info, sensor_msgs::SetCameraInfo::Response* res)
{
  sensor_msgs::SetCameraInfo srv;
  srv.request.camera_info = info;
  if (!ros::service::waitForService(ns + "/set_camera_info", ros::Duration(10.0)))
    return false;
  if (!ros::service::call(ns + "/set_camera_info", srv))
    return false;
  *res = srv.response;
  return true;
}

bool fileExists(const std::string& path)
{
  return std::ifstream(path).good();
}
}  // namespace

class CalibrationTest : public ::testing::Test
{
protected:
  static void SetUpTestCase()
  {
    ros::NodeHandle p("~");
    p.getParam("replay_file", replay_file_);
    p.getParam("calibration_dir", dir_);
    // The cameras replay this file (they retry until it appears).
    const std::string tmp = replay_file_ + ".part";
    {
      std::ofstream f(tmp, std::ios::binary);
      for (std::uint32_t i = 0; i < 300; ++i)
      {
        const auto frame = cam::makeTestFrame(160 * 120, i);
        f.write(reinterpret_cast<const char*>(frame.data()), static_cast<std::streamsize>(frame.size()));
      }
    }
    ASSERT_EQ(0, std::rename(tmp.c_str(), replay_file_.c_str()));
  }
  static void TearDownTestCase() { std::remove(replay_file_.c_str()); }
  servosila_test::Diag calibrationDiag(const std::string& ns, int level)
  {
    const std::string name = ns + "/driver: calibration";
    diags_.forget(name);
    waitFor([&] { return diags_.get(name).level == level; }, 10.0);
    return diags_.get(name);
  }

  ros::NodeHandle nh_;
  servosila_test::DiagnosticsWatch diags_{nh_};
  static std::string replay_file_, dir_;
};
std::string CalibrationTest::replay_file_, CalibrationTest::dir_;

TEST_F(CalibrationTest, UncalibratedCameraPublishesItsSizeAndZeroK)
{
  CameraWatch w(nh_, "/cal");
  sensor_msgs::CameraInfo info;
  ASSERT_TRUE(w.infoAfter(ros::Time(0), &info)) << "no camera_info from /cal";
  EXPECT_EQ(160u, info.width);
  EXPECT_EQ(120u, info.height);
  for (double k : info.K)
    EXPECT_EQ(0.0, k);
  const auto d = calibrationDiag("cal", 0);
  EXPECT_EQ("uncalibrated", d.message);
  EXPECT_FALSE(fileExists(dir_ + "/camera_info/cal.yaml"));
}

TEST_F(CalibrationTest, CameraInfoStampAndFrameAreTheImages)
{
  CameraWatch w(nh_, "/cal");
  ASSERT_TRUE(waitFor([&] { return w.infos().size() >= 20; }, 10.0));
  const auto images = w.images();
  int matched = 0;
  for (const auto& i : w.infos())
  {
    const auto it = images.find(i.header.stamp.toNSec());
    if (it == images.end())
      continue;  // the image subscription started a frame later, or the frame is still coming
    EXPECT_EQ(it->second, i.header.frame_id);
    EXPECT_EQ("cal_optical_frame", i.header.frame_id);
    ++matched;
  }
  EXPECT_GE(matched, 15) << "camera_info stamps that are no image's stamp";
}

TEST_F(CalibrationTest, WrongSizeIsRefusedAndNothingIsSaved)
{
  sensor_msgs::CameraInfo c = calibration160(cam::kPlumbBob);
  c.width = 744;
  c.height = 480;
  sensor_msgs::SetCameraInfo::Response res;
  ASSERT_TRUE(callSet("/cal", c, &res));
  EXPECT_FALSE(res.success);
  EXPECT_NE(std::string::npos, res.status_message.find("744x480")) << res.status_message;
  EXPECT_NE(std::string::npos, res.status_message.find("160x120")) << res.status_message;
  c = calibration160("fisheye");
  ASSERT_TRUE(callSet("/cal", c, &res));
  EXPECT_FALSE(res.success);
  EXPECT_NE(std::string::npos, res.status_message.find("unknown distortion model")) << res.status_message;
  EXPECT_FALSE(fileExists(dir_ + "/camera_info/cal.yaml"));
  CameraWatch w(nh_, "/cal");
  sensor_msgs::CameraInfo info;
  ASSERT_TRUE(w.infoAfter(ros::Time::now(), &info));
  EXPECT_EQ(0.0, info.K[0]) << "a refused calibration was published";
}

TEST_F(CalibrationTest, CommitIsPublishedOnTheNextFrameSavedAndReloadedExactly)
{
  CameraWatch w(nh_, "/cal");
  sensor_msgs::CameraInfo before;
  ASSERT_TRUE(w.infoAfter(ros::Time(0), &before));
  for (const char* model : {cam::kEquidistant, cam::kPlumbBob})  // plumb_bob last: the restart checks it
  {
    const sensor_msgs::CameraInfo c = calibration160(model);
    sensor_msgs::SetCameraInfo::Response res;
    ASSERT_TRUE(callSet("/cal", c, &res));
    const ros::Time answered = ros::Time::now();
    EXPECT_TRUE(res.success) << res.status_message;
    sensor_msgs::CameraInfo info;
    ASSERT_TRUE(w.infoAfter(answered, &info));
    expectSameCalibration(c, info);  // the first frame after the answer has it
    cam::Calibration saved;
    std::string error;
    ASSERT_EQ(cam::LoadResult::kLoaded, cam::loadCalibrationFile(dir_ + "/camera_info/cal.yaml", &saved, &error))
        << error;
    EXPECT_EQ(model, saved.distortion_model);
    EXPECT_EQ(c.D, saved.D);
  }
  const auto d = calibrationDiag("cal", 0);
  EXPECT_EQ("calibrated (plumb_bob)", d.message);

  // A driver started on the same URL (as after a restart) publishes the same numbers.
  const std::string log = dir_ + "/restarted.log";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<std::string> argv = {SERVOSILA_CAMERA_EXE,
                                   "__name:=driver",
                                   "__ns:=/restarted",
                                   "_replay_file:=" + replay_file_,
                                   "_pixel_format:=GRBG",
                                   "_width:=160",
                                   "_height:=120",
                                   "_camera_name:=cal",
                                   "_camera_info_url:=file://" + dir_ + "/camera_info/${NAME}.yaml"};
  std::vector<char*> args;
  for (auto& a : argv)
    args.push_back(&a[0]);
  args.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(0, posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ));
  posix_spawn_file_actions_destroy(&fa);
  CameraWatch r(nh_, "/restarted");
  sensor_msgs::CameraInfo again;
  const bool got = r.infoAfter(ros::Time(0), &again);
  kill(pid, SIGINT);
  waitpid(pid, nullptr, 0);
  ASSERT_TRUE(got) << "no camera_info from the restarted driver (see " << log << ")";
  expectSameCalibration(calibration160(cam::kPlumbBob), again);
}

TEST_F(CalibrationTest, UnwritableUrlIsReportedAndTheCalibrationStaysInUse)
{
  CameraWatch w(nh_, "/unwritable");
  sensor_msgs::CameraInfo info;
  ASSERT_TRUE(w.infoAfter(ros::Time(0), &info));
  const sensor_msgs::CameraInfo c = calibration160(cam::kPlumbBob);
  sensor_msgs::SetCameraInfo::Response res;
  ASSERT_TRUE(callSet("/unwritable", c, &res));
  const ros::Time answered = ros::Time::now();
  EXPECT_FALSE(res.success);
  EXPECT_NE(std::string::npos, res.status_message.find("cannot write /proc/servosila_engineer/unwritable.yaml"))
      << res.status_message;
  EXPECT_NE(std::string::npos, res.status_message.find("in use until the driver restarts")) << res.status_message;
  ASSERT_TRUE(w.infoAfter(answered, &info));
  expectSameCalibration(c, info);
  const auto d = calibrationDiag("unwritable", 1);
  EXPECT_NE(std::string::npos, d.message.find("NOT saved")) << d.message;
}

TEST_F(CalibrationTest, BadFilesAreRefusedAtLoadNamingTheFile)
{
  struct Case
  {
    const char* ns;
    const char* file;
    const char* why;
  };
  for (const Case& k : {Case{"wrong_size", "calibration_744x480.yaml", "it is for 744x480, the camera gives 160x120"},
                        Case{"unknown_model", "calibration_unknown_model.yaml", "unknown distortion model 'fisheye'"},
                        Case{"malformed", "calibration_malformed.yaml", "line"}})
  {
    SCOPED_TRACE(k.ns);
    CameraWatch w(nh_, std::string("/") + k.ns);
    sensor_msgs::CameraInfo info;
    ASSERT_TRUE(w.infoAfter(ros::Time(0), &info));
    EXPECT_EQ(160u, info.width);
    EXPECT_EQ(0.0, info.K[0]) << "a refused file was published";
    const auto d = calibrationDiag(k.ns, 1);
    EXPECT_NE(std::string::npos, d.message.find(k.file)) << d.message;
    EXPECT_NE(std::string::npos, d.message.find(k.why)) << d.message;
    EXPECT_NE(std::string::npos, d.message.find("uncalibrated")) << d.message;
  }
}

TEST_F(CalibrationTest, ImageMonoIsTheRawFramesGreyWithItsStamp)
{
  std::mutex m;
  std::map<std::uint64_t, sensor_msgs::Image> raws;
  std::vector<sensor_msgs::Image> monos;
  ros::Subscriber r = nh_.subscribe<sensor_msgs::Image>("/cal/image_raw", 20,
                                                        [&](const sensor_msgs::ImageConstPtr& i)
                                                        {
                                                          std::lock_guard<std::mutex> l(m);
                                                          raws[i->header.stamp.toNSec()] = *i;
                                                        });
  ros::Subscriber s = nh_.subscribe<sensor_msgs::Image>("/cal/image_mono", 20,
                                                        [&](const sensor_msgs::ImageConstPtr& i)
                                                        {
                                                          std::lock_guard<std::mutex> l(m);
                                                          monos.push_back(*i);
                                                        });
  // A mono frame whose raw frame (same stamp) has arrived too.
  sensor_msgs::Image mono, raw;
  ASSERT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(m);
        for (const auto& i : monos)
        {
          const auto it = raws.find(i.header.stamp.toNSec());
          if (it != raws.end())
          {
            mono = i;
            raw = it->second;
            return true;
          }
        }
        return false;
      },
      10.0))
      << "no image_mono with an image_raw of the same stamp";
  EXPECT_EQ("mono8", mono.encoding);
  EXPECT_EQ("cal_optical_frame", mono.header.frame_id);
  ASSERT_EQ(160u, mono.step);
  ASSERT_EQ(160u * 120u, mono.data.size());
  // The grey of the Bayer frame, as OpenCV (and so image_proc) demosaics GRBG.
  const cv::Mat bayer(120, 160, CV_8UC1, raw.data.data(), raw.step);
  cv::Mat grey;
  cv::cvtColor(bayer, grey, cv::COLOR_BayerGB2GRAY);
  EXPECT_EQ(0, std::memcmp(grey.data, mono.data.data(), mono.data.size())) << "image_mono is not its frame's grey";
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "camera_calibration_rostest");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
