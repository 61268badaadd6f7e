// rostest: the grasp pipeline against the simulated world, as nodes or as nodelets
// (launch/grasp_sim.launch): sim_camera renders a scene, grasp_estimator turns the
// image into a gripper pose, and the pose is checked against sim_camera's ground
// truth (the same stamp) with the thesis's tolerances. Also: ~set_scene's checks,
// an unsupported encoding (a second estimator, fed by this test), the debug image,
// and start-up with a bad model file.
//
// Private parameters: mode ("node" | "nodelet" | "v4l2"), ns (grasp_sim.launch's
// namespace; or, apart, sim_ns for sim_camera's and pose_ns for the estimator's),
// manager (nodelet mode), objects (how many random objects), seed, enc_ns (the second
// estimator's namespace), settle and timeout (s).
//
// In v4l2 mode (test/v4l2/grasp_v4l2.test) the frames go through a real V4L2 device
// and the camera nodelet, which stamps them at capture: an estimate belongs to a scene
// if it is stamped `settle` seconds after the scene's first ground truth or later.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/Image.h>

#include "servosila_engineer/GraspDescriptors.h"
#include "servosila_engineer/SetScene.h"
#include "servosila_engineer/grasp/datasets.h"
#include "servosila_engineer/grasp/scene.h"
#include "servosila_test/startup_failure.h"
#include "servosila_test/wait_for.h"

using namespace servosila_engineer;
using servosila_test::waitFor;

namespace
{
double rollOf(const geometry_msgs::Quaternion& q)
{
  // Poses here turn about x only (yaw 0, pitch 0).
  return 2.0 * std::atan2(q.x, q.w) * 180.0 / M_PI;
}

std::string tempPath(const std::string& name)
{
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir ? dir : "/tmp") + "/servosila_grasp_rostest_" + name;
}

class GraspSimTest : public ::testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    ros::NodeHandle pnh("~");
    pnh.param<std::string>("mode", mode_, "node");
    std::string ns;
    pnh.param<std::string>("ns", ns, "/grasp");
    pnh.param<std::string>("sim_ns", sim_ns_, ns);
    pnh.param<std::string>("pose_ns", pose_ns_, ns);
    pnh.param("settle", settle_, 0.0);
    pnh.param("timeout", timeout_, 10.0);
    pnh.param<std::string>("manager", manager_, "");
    pnh.param<std::string>("enc_ns", enc_ns_, "/enc");
    pnh.param("objects", objects_, 12);
    pnh.param("seed", seed_, 1);
  }

  void SetUp() override
  {
    ros::NodeHandle nh;
    pose_sub_ = nh.subscribe<geometry_msgs::PoseStamped>(pose_ns_ + "/grasp_pose", 50,
                                                         [this](const geometry_msgs::PoseStamped::ConstPtr& m)
                                                         {
                                                           std::lock_guard<std::mutex> l(mutex_);
                                                           poses_.push_back(*m);
                                                         });
    truth_sub_ = nh.subscribe<geometry_msgs::PoseStamped>(sim_ns_ + "/grasp_truth", 50,
                                                          [this](const geometry_msgs::PoseStamped::ConstPtr& m)
                                                          {
                                                            std::lock_guard<std::mutex> l(mutex_);
                                                            truths_.push_back(*m);
                                                          });
    desc_sub_ = nh.subscribe<GraspDescriptors>(pose_ns_ + "/grasp_descriptors", 50,
                                               [this](const GraspDescriptors::ConstPtr& m)
                                               {
                                                 std::lock_guard<std::mutex> l(mutex_);
                                                 descriptors_.push_back(*m);
                                               });
    diag_sub_ =
        nh.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 50,
                                                       [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& m)
                                                       {
                                                         std::lock_guard<std::mutex> l(mutex_);
                                                         for (const auto& s : m->status)
                                                           diag_[s.name] = s;
                                                       });
    scene_ = nh.serviceClient<SetScene>(sim_ns_ + "/camera/set_scene");
    ASSERT_TRUE(scene_.waitForExistence(ros::Duration(3 * timeout_))) << sim_ns_ << "/camera/set_scene";
    ASSERT_TRUE(
        waitFor([&] { return pose_sub_.getNumPublishers() > 0 && truth_sub_.getNumPublishers() > 0; }, 3 * timeout_));
  }

  // Sets the scene; "" or why not.
  std::string setScene(const grasp::SceneObject& o, SetScene::Response* res = nullptr)
  {
    SetScene srv;
    srv.request.object = grasp::objectName(o.type);
    srv.request.height = o.height;
    srv.request.length = o.length;
    srv.request.x = o.x;
    srv.request.z = o.z;
    srv.request.yaw = o.yaw;
    if (!scene_.call(srv))
      return "the call failed";
    if (res)
      *res = srv.response;
    return srv.response.success ? std::string() : srv.response.message;
  }

  // After a scene change: the first truth of the new scene, and the estimate for the
  // same image (the same stamp). False if either does not come within `seconds`.
  bool truthAndEstimate(const grasp::GripperPose& want, double seconds, geometry_msgs::PoseStamped* truth,
                        geometry_msgs::PoseStamped* estimate)
  {
    const auto is_new = [&](const geometry_msgs::PoseStamped& t)
    {
      return std::fabs(t.pose.position.x - want.x) < 1e-9 && std::fabs(t.pose.position.y - want.y) < 1e-9 &&
             std::fabs(t.pose.position.z - want.z) < 1e-9;
    };
    return waitFor(
        [&]
        {
          std::lock_guard<std::mutex> l(mutex_);
          for (const auto& t : truths_)
          {
            if (!is_new(t))
              continue;
            // The same image (sim_camera's stamp), or in v4l2 mode the first capture
            // `settle` s after the scene was first drawn.
            for (const auto& p : poses_)
              if (settle_ > 0.0 ? p.header.stamp >= t.header.stamp + ros::Duration(settle_)
                                : p.header.stamp == t.header.stamp)
              {
                *truth = t;
                *estimate = p;
                return true;
              }
            // In v4l2 mode the first truth of the scene is the one to settle from;
            // otherwise any image of the new scene will do (one the estimator's
            // queue of 1 dropped has no estimate, the next one has).
            if (settle_ > 0.0)
              return false;
          }
          return false;
        },
        seconds);
  }

  // The subscriptions end before the members their callbacks use are destroyed
  // (the spinner is main's and keeps running between tests).
  void TearDown() override
  {
    pose_sub_.shutdown();
    truth_sub_.shutdown();
    desc_sub_.shutdown();
    diag_sub_.shutdown();
  }

  void clear()
  {
    std::lock_guard<std::mutex> l(mutex_);
    poses_.clear();
    truths_.clear();
    descriptors_.clear();
  }

  static std::string mode_, sim_ns_, pose_ns_, manager_, enc_ns_;
  static int objects_, seed_;
  static double settle_, timeout_;
  ros::Subscriber pose_sub_, truth_sub_, desc_sub_, diag_sub_;
  ros::ServiceClient scene_;
  std::mutex mutex_;
  std::vector<geometry_msgs::PoseStamped> poses_, truths_;
  std::vector<GraspDescriptors> descriptors_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diag_;
};

std::string GraspSimTest::mode_, GraspSimTest::sim_ns_, GraspSimTest::pose_ns_, GraspSimTest::manager_,
    GraspSimTest::enc_ns_;
int GraspSimTest::objects_ = 12, GraspSimTest::seed_ = 1;
double GraspSimTest::settle_ = 0.0, GraspSimTest::timeout_ = 10.0;

}  // namespace

TEST_F(GraspSimTest, RandomObjectsWithinTheThesisTolerances)
{
  int ok = 0;
  GraspDescriptors last_descriptors;
  std::printf("%-44s %8s %8s %8s %7s\n", "object", "dx (m)", "dy (m)", "dz (m)", "droll");
  // Table 5's shapes (the default model's training shapes), cylinders and glasses.
  for (const auto& o : grasp::randomSceneObjects(objects_, static_cast<std::uint64_t>(seed_), false))
  {
    clear();
    ASSERT_EQ(setScene(o), "");
    const grasp::GripperPose want = grasp::groundTruthGrasp(o);
    geometry_msgs::PoseStamped truth, est;
    ASSERT_TRUE(truthAndEstimate(want, timeout_, &truth, &est)) << "no estimate for the new scene";
    // The estimator publishes an image's descriptors just after its pose: waited for,
    // not assumed (checking at once failed when the last one was still on its way).
    ASSERT_TRUE(waitFor(
        [&]
        {
          std::lock_guard<std::mutex> l(mutex_);
          for (const auto& d : descriptors_)
            if (d.header.stamp == est.header.stamp)
            {
              last_descriptors = d;
              return true;
            }
          return false;
        },
        timeout_))
        << "no grasp_descriptors for the estimate's image";
    EXPECT_EQ(est.header.frame_id, "grasp_world");
    EXPECT_NEAR(rollOf(truth.pose.orientation), want.roll, 1e-6);
    const double dx = est.pose.position.x - want.x, dy = est.pose.position.y - want.y,
                 dz = est.pose.position.z - want.z, droll = rollOf(est.pose.orientation) - want.roll;
    const bool good = std::fabs(dx) < 0.01 && std::fabs(dy) < 0.01 && std::fabs(dz) < 0.01 && std::fabs(droll) < 4.0;
    ok += good;
    char name[64];
    if (o.type == grasp::ObjectType::kBox)
      std::snprintf(name, sizeof name, "box %.3f x %.3f at %.3f, %.3f", o.height, o.length, o.x, o.z);
    else
      std::snprintf(name, sizeof name, "%s at %.3f, %.3f", grasp::objectName(o.type), o.x, o.z);
    std::printf("%-44s %+8.4f %+8.4f %+8.4f %+7.2f%s\n", name, dx, dy, dz, droll, good ? "" : "  FAILED");
    EXPECT_TRUE(good) << name;
  }
  std::printf("grasp success %d of %d (|error| < 0.01 m on x y z, < 4 deg on roll)\n", ok, objects_);
  std::fflush(stdout);
  EXPECT_GT(last_descriptors.area, 500u);
  EXPECT_GE(last_descriptors.orientation, 0.0);
  EXPECT_LT(last_descriptors.orientation, 180.0);
}

TEST_F(GraspSimTest, SetSceneRefusesWhatDoesNotFitAndKeepsTheScene)
{
  grasp::SceneObject good;
  good.height = 0.12;
  good.length = 0.07;
  good.x = 0.5;
  good.z = 0.45;
  SetScene::Response res;
  ASSERT_EQ(setScene(good, &res), "");
  EXPECT_NE(res.message.find("roll -90.0"), std::string::npos) << "a side grasp: " << res.message;
  struct Case
  {
    std::string object;
    double height, length, x, z, yaw;
    std::string needle;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases{{"sphere", 0.1, 0.1, 0.5, 0.5, 0, "'sphere' is not box, cylinder or glass"},
                                {"box", -0.05, 0.1, 0.5, 0.5, 0, "height"},
                                {"box", 0.05, nan, 0.5, 0.5, 0, "length"},
                                {"box", 0.05, 0.1, 1.7, 0.5, 0, "not on the table"},
                                {"glass", 0, 0, 0.5, 0.5, nan, "yaw"}};
  for (const auto& c : cases)
  {
    SetScene srv;
    srv.request.object = c.object;
    srv.request.height = c.height;
    srv.request.length = c.length;
    srv.request.x = c.x;
    srv.request.z = c.z;
    srv.request.yaw = c.yaw;
    ASSERT_TRUE(scene_.call(srv));
    EXPECT_FALSE(srv.response.success) << c.needle;
    EXPECT_NE(srv.response.message.find(c.needle), std::string::npos) << srv.response.message;
  }
  // The scene is still the good one.
  clear();
  const grasp::GripperPose want = grasp::groundTruthGrasp(good);
  geometry_msgs::PoseStamped truth, est;
  ASSERT_TRUE(truthAndEstimate(want, timeout_, &truth, &est));
  EXPECT_NEAR(truth.pose.position.z, want.z, 1e-9);
}

TEST_F(GraspSimTest, DebugImageShowsTheMaskWhileSubscribed)
{
  ros::NodeHandle nh;
  std::mutex m;
  sensor_msgs::Image last;
  int n = 0;
  ros::Subscriber sub = nh.subscribe<sensor_msgs::Image>(pose_ns_ + "/estimator/debug_image", 2,
                                                         [&](const sensor_msgs::Image::ConstPtr& msg)
                                                         {
                                                           std::lock_guard<std::mutex> l(m);
                                                           last = *msg;
                                                           ++n;
                                                         });
  ASSERT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(m);
        return n >= 2;
      },
      10.0));
  std::lock_guard<std::mutex> l(m);
  EXPECT_EQ(last.encoding, "rgb8");
  EXPECT_EQ(last.width, 900u);
  EXPECT_EQ(last.height, 600u);
  // The mask is drawn in magenta (half-way to 255 in red and blue, green quartered),
  // the rest dimmed to half: the yellow object becomes (>= 127, < 80, >= 127).
  std::size_t magenta = 0;
  for (std::size_t i = 0; i + 2 < last.data.size(); i += 3)
    magenta += last.data[i] >= 120 && last.data[i + 1] < 80 && last.data[i + 2] >= 120;
  EXPECT_GT(magenta, 500u);
}

TEST_F(GraspSimTest, UnsupportedEncodingIsADiagnosticAndTheEstimatorGoesOn)
{
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<sensor_msgs::Image>(enc_ns_ + "/image_raw", 2);
  std::atomic<int> got{0};
  ros::Subscriber counted = nh.subscribe<geometry_msgs::PoseStamped>(
      enc_ns_ + "/grasp_pose", 5, [&](const geometry_msgs::PoseStamped::ConstPtr&) { ++got; });
  ASSERT_TRUE(waitFor([&] { return pub.getNumSubscribers() > 0 && counted.getNumPublishers() > 0; }, 20.0));
  sensor_msgs::Image img;
  img.width = 320;
  img.height = 240;
  img.encoding = "mono8";
  img.step = 320;
  img.data.assign(320 * 240, 128);
  const std::string status_name = (enc_ns_.substr(1) + "/estimator: grasp estimator");
  const auto level_is = [&](int level, const std::string& needle)
  {
    std::lock_guard<std::mutex> l(mutex_);
    const auto it = diag_.find(status_name);
    return it != diag_.end() && it->second.level == level && it->second.message.find(needle) != std::string::npos;
  };
  ASSERT_TRUE(waitFor(
      [&]
      {
        img.header.stamp = ros::Time::now();
        pub.publish(img);
        return level_is(diagnostic_msgs::DiagnosticStatus::ERROR, "'mono8' is not supported");
      },
      10.0))
      << "no ERROR naming the encoding in " << status_name;
  EXPECT_EQ(got, 0);
  // Then a usable rgb8 image with a yellow box: a pose, and the status recovers.
  img.encoding = "rgb8";
  img.step = 320 * 3;
  img.data.assign(320 * 240 * 3, 100);
  for (int y = 100; y < 160; ++y)
    for (int x = 120; x < 150; ++x)
    {
      std::uint8_t* p = &img.data[static_cast<std::size_t>(y * 320 + x) * 3];
      p[0] = 255;
      p[1] = 237;
      p[2] = 0;
    }
  EXPECT_TRUE(waitFor(
      [&]
      {
        img.header.stamp = ros::Time::now();
        pub.publish(img);
        return got > 0 && level_is(diagnostic_msgs::DiagnosticStatus::OK, "object found");
      },
      10.0));
  // An image with nothing yellow: "no object found" is a warning, not a crash.
  img.data.assign(320 * 240 * 3, 100);
  EXPECT_TRUE(waitFor(
      [&]
      {
        img.header.stamp = ros::Time::now();
        pub.publish(img);
        return level_is(diagnostic_msgs::DiagnosticStatus::WARN, "no object found");
      },
      10.0));
}

TEST_F(GraspSimTest, BadModelFileStopsStartUpSayingWhatIsWrong)
{
  // A model file with one weight that is not finite, and one that is not there.
  const std::string broken = tempPath("nan_model.yaml");
  {
    std::ifstream in(std::string(SERVOSILA_SOURCE_DIR) + "/config/grasp_model.yaml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find("    b: [");
    ASSERT_NE(at, std::string::npos);
    text.insert(at + 8, ".nan, ");
    // Keep the count right: drop the first value that followed.
    const auto comma = text.find(',', at + 8 + 6);
    text.erase(at + 8 + 6, comma - (at + 8 + 6) + 1);
    std::ofstream(broken) << text;
  }
  struct Case
  {
    std::string file, needle;
  };
  const std::vector<Case> cases{{broken, "'weights[0].b[0]' is not finite"},
                                {tempPath("no_such_model.yaml"), "cannot read"}};
  for (const auto& c : cases)
  {
    if (mode_ == "node")
    {
      std::string out;
      const int rc = servosila_test::runProcess({SERVOSILA_ESTIMATOR_EXE, "__name:=bad_estimator", "_model:=" + c.file},
                                                20.0, &out);
      EXPECT_EQ(rc, 1) << out;
      EXPECT_NE(out.find(c.needle), std::string::npos) << out;
      EXPECT_NE(out.find(c.file), std::string::npos) << "the message names the file: " << out;
    }
    else
    {
      const std::string name = "/bad_estimator";
      EXPECT_EQ(servosila_test::nodeletLoadFails(
                    manager_, name, "servosila_engineer/GraspEstimator",
                    [&] { ros::param::set(name + "/model", c.file); }, c.needle),
                "");
    }
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "grasp_sim_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  return rc;
}
