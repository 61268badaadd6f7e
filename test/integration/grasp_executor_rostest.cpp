// rostest: grasp_executor moving mock_robot's arm through the real bridge, judged on
// what the mock's motors did (its --record-motors CSV: speeds and encoder counts every
// 20 ms), with forward kinematics by KDL on the URDF (not the executor's own code)
// and the counts turned into angles with config/teleop.yaml's calibration.
//
// Private parameters: motors_csv (the mock's --record-motors file), bridge (the
// bridge's name), executor (grasp_executor's name), grasps (how many targets, 6).
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <future>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <geometry_msgs/PoseStamped.h>
#include <ros/topic.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_srvs/Trigger.h>

#include "servosila_engineer/Grasp.h"
#include "servosila_test/mock_motors.h"
#include "servosila_test/startup_failure.h"

namespace
{
using servosila_test::ArmModel;
using servosila_test::MotorRow;
using servosila_test::readMotorCsv;

double wallNow()
{
  return ros::WallTime::now().toSec();
}

class GraspExecutorTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    ros::NodeHandle pnh("~");
    ASSERT_TRUE(pnh.getParam("motors_csv", csv_));
    pnh.param<std::string>("bridge", bridge_, "/teleop_bridge");
    pnh.param<std::string>("executor", executor_, "/grasp_executor");
    pnh.param("grasps", grasps_, 6);
    ASSERT_EQ(arm_.load(nh_, bridge_), "");
    estop_pub_ = nh_.advertise<std_msgs::Bool>("e_stop", 1, true);
    grasp_ = nh_.serviceClient<servosila_engineer::Grasp>(executor_ + "/grasp");
    home_ = nh_.serviceClient<std_srvs::Trigger>(executor_ + "/home");
    cancel_ = nh_.serviceClient<std_srvs::Trigger>(executor_ + "/cancel");
    ASSERT_TRUE(grasp_.waitForExistence(ros::Duration(30.0)));
    ASSERT_TRUE(home_.waitForExistence(ros::Duration(5.0)));
    // The mock has been recording.
    const double until = wallNow() + 10.0;
    while (readMotorCsv(csv_).empty() && wallNow() < until)
      ros::WallDuration(0.1).sleep();
    ASSERT_FALSE(readMotorCsv(csv_).empty()) << csv_;
    // The bridge's joint_states flow (the executor refuses to start without them).
    ASSERT_TRUE(ros::topic::waitForMessage<sensor_msgs::JointState>("joint_states", nh_, ros::Duration(20.0)));
    ros::WallDuration(0.5).sleep();
  }

  MotorRow lastRow() const
  {
    const auto rows = readMotorCsv(csv_);
    return rows.empty() ? MotorRow() : rows.back();
  }

  void goHome()
  {
    std_srvs::Trigger t;
    // At start-up the executor refuses until the bridge's latched e_stop_state and
    // active_source have reached it ("... yet").
    const double until = wallNow() + 15.0;
    do
    {
      ASSERT_TRUE(home_.call(t));
    } while (!t.response.success && t.response.message.find(" yet") != std::string::npos && wallNow() < until &&
             (ros::WallDuration(0.2).sleep(), true));
    ASSERT_TRUE(t.response.success) << t.response.message;
  }

  static geometry_msgs::PoseStamped target(double x, double y, double z, double pitch_rad)
  {
    geometry_msgs::PoseStamped p;
    p.header.frame_id = "base_link";
    p.pose.position.x = x;
    p.pose.position.y = y;
    p.pose.position.z = z;
    // Rz(azimuth from the waist axis) * Ry(-pitch): x is the approach.
    const double az = std::atan2(y, x + 0.10);
    const Eigen_q q = quaternion(az, pitch_rad);
    p.pose.orientation.x = q.x;
    p.pose.orientation.y = q.y;
    p.pose.orientation.z = q.z;
    p.pose.orientation.w = q.w;
    return p;
  }
  struct Eigen_q
  {
    double x, y, z, w;
  };
  static Eigen_q quaternion(double az, double pitch_rad)
  {
    // q = qz(az) * qy(-pitch)
    const double cz = std::cos(az / 2), sz = std::sin(az / 2), cy = std::cos(-pitch_rad / 2),
                 sy = std::sin(-pitch_rad / 2);
    return {-sz * sy, cz * sy, sz * cy, cz * cy};
  }

  /// From the observation posture, a grasp of target started on another thread;
  /// returns once the arm moves (after the gripper opened), or after 20 s.
  std::future<bool> startGrasp(servosila_engineer::Grasp* g, const geometry_msgs::PoseStamped& pose)
  {
    goHome();
    g->request.target = pose;
    std::future<bool> call = std::async(std::launch::async, [this, g] { return grasp_.call(*g); });
    const double until = wallNow() + 20.0;
    while (lastRow().armStill() && wallNow() < until)
      ros::WallDuration(0.02).sleep();
    return call;
  }

  /// Nothing of the arm moved between t0 and t1 (s, wall).
  void expectArmStill(double t0, double t1, const char* what)
  {
    const auto rows = readMotorCsv(csv_);
    const MotorRow* first = nullptr;
    int n = 0;
    for (const MotorRow& r : rows)
    {
      if (r.t < t0 || r.t > t1)
        continue;
      ++n;
      if (first == nullptr)
        first = &r;
      EXPECT_TRUE(r.armStill()) << what << ": an arm motor moved at " << r.t;
      for (int d : servosila_test::kArmDevice)
        EXPECT_EQ(r.position[d], first->position[d]) << what << ": device " << d << " moved";
    }
    EXPECT_GT(n, 10) << what << ": the record has no rows for the window";
  }

  ros::NodeHandle nh_;
  std::string csv_, bridge_, executor_;
  int grasps_ = 6;
  ArmModel arm_;
  ros::Publisher estop_pub_;
  ros::ServiceClient grasp_, home_, cancel_;
};

TEST_F(GraspExecutorTest, HomeReachesTheObservationPosture)
{
  goHome();
  std::vector<double> posture;
  ASSERT_TRUE(nh_.getParam(executor_ + "/observation_posture", posture));
  ros::WallDuration(0.3).sleep();
  const KDL::JntArray q = arm_.angles(lastRow());
  for (unsigned j = 0; j < 4; ++j)
    EXPECT_NEAR(q(j), posture[j], 0.02) << servosila_test::kArmJoints[j];
}

TEST_F(GraspExecutorTest, GraspsTopAndSideTargetsWithinOneCentimetreAndFourDegrees)
{
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int within = 0, n = 0;
  for (int i = 0; i < grasps_; ++i, ++n)
  {
    goHome();
    const bool top = i % 2 == 0;
    // Side grasps nearer than about 0.45 m need the neck beyond its limit, and nearer
    // than about 0.55 m the head or the gripper comes within the clearance of the
    // chassis' front on the way, or at the pre-grasp (both refused).
    const double x = top ? 0.40 + 0.10 * u(rng) : 0.55 + 0.07 * u(rng);
    const double y = -0.10 + 0.20 * u(rng);
    const double z = top ? -0.04 + 0.08 * u(rng) : 0.0 + 0.10 * u(rng);
    const double p = top ? -M_PI / 2 : 0.0;
    servosila_engineer::Grasp g;
    g.request.target = target(x, y, z, p);
    const double t0 = wallNow();
    ASSERT_TRUE(grasp_.call(g));
    SCOPED_TRACE(g.response.message);
    EXPECT_TRUE(g.response.success) << "target " << x << " " << y << " " << z << " (" << (top ? "top" : "side") << ")";
    if (!g.response.success)
      continue;
    // The motors at the grasp: the first record after the gripper started closing.
    const auto rows = readMotorCsv(csv_);
    const MotorRow* at = servosila_test::graspRow(rows, t0);
    ASSERT_NE(at, nullptr) << "the gripper never opened then closed";
    EXPECT_TRUE(at->armStill()) << "the arm moved while the gripper closed";
    const KDL::Frame f = arm_.tool(*at);
    const double dp = std::sqrt(std::pow(f.p.x() - x, 2) + std::pow(f.p.y() - y, 2) + std::pow(f.p.z() - z, 2));
    const double da = std::fabs(ArmModel::pitch(f) - p) * 180.0 / M_PI;
    std::printf("grasp %d (%s) at (%.3f, %.3f, %.3f): motors %.1f mm and %.2f deg off, %.1f s [%s]\n", i,
                top ? "top" : "side", x, y, z, dp * 1000.0, da, g.response.duration, g.response.message.c_str());
    EXPECT_LT(std::fabs(f.p.x() - x), 0.01);
    EXPECT_LT(std::fabs(f.p.y() - y), 0.01);
    EXPECT_LT(std::fabs(f.p.z() - z), 0.01);
    EXPECT_LT(da, 4.0);
    // What the executor reported agrees with the motors.
    EXPECT_NEAR(g.response.position_error, dp, 0.003);
    within +=
        (std::fabs(f.p.x() - x) < 0.01 && std::fabs(f.p.y() - y) < 0.01 && std::fabs(f.p.z() - z) < 0.01 && da < 4.0)
            ? 1
            : 0;
    // After the lift: still, 5 cm above the grasp.
    ros::WallDuration(0.2).sleep();
    const MotorRow end = lastRow();
    EXPECT_TRUE(end.armStill());
    EXPECT_NEAR(arm_.tool(end).p.z() - f.p.z(), 0.05, 0.01);
  }
  std::printf("grasps within 1 cm and 4 deg: %d of %d\n", within, n);
}

TEST_F(GraspExecutorTest, RefusesUnreachableAndBadTargetsAndNothingMoves)
{
  goHome();
  ros::WallDuration(0.3).sleep();
  const double t0 = wallNow();
  struct Case
  {
    geometry_msgs::PoseStamped pose;
    const char* expect;
  };
  std::vector<Case> cases;
  cases.push_back({target(1.5, 0.0, 0.1, 0.0), "out of reach"});
  cases.push_back({target(-0.6, 0.0, 0.1, 0.0), "behind the robot"});
  geometry_msgs::PoseStamped nan_pose = target(0.45, 0.0, 0.0, 0.0);
  nan_pose.pose.position.y = std::nan("");
  cases.push_back({nan_pose, "non-finite"});
  geometry_msgs::PoseStamped unknown = target(0.45, 0.0, 0.0, 0.0);
  unknown.header.frame_id = "no_such_frame";
  cases.push_back({unknown, "cannot transform"});
  geometry_msgs::PoseStamped zero_q = target(0.45, 0.0, 0.0, 0.0);
  zero_q.pose.orientation = geometry_msgs::Quaternion();
  zero_q.pose.orientation.w = 0.0;
  cases.push_back({zero_q, "unit quaternion"});
  for (const Case& c : cases)
  {
    servosila_engineer::Grasp g;
    g.request.target = c.pose;
    ASSERT_TRUE(grasp_.call(g));
    EXPECT_FALSE(g.response.success);
    EXPECT_NE(g.response.message.find(c.expect), std::string::npos) << g.response.message;
    EXPECT_EQ(g.response.message.rfind("refused", 0), 0u) << g.response.message;
  }
  ros::WallDuration(1.0).sleep();
  expectArmStill(t0, wallNow(), "refused targets");
}

TEST_F(GraspExecutorTest, CancelStopsTheArm)
{
  servosila_engineer::Grasp g;
  auto call = startGrasp(&g, target(0.45, 0.05, 0.05, 0.0));
  ASSERT_FALSE(lastRow().armStill()) << "the arm never moved";
  std_srvs::Trigger t;
  const double t0 = wallNow();
  ASSERT_TRUE(cancel_.call(t));
  ASSERT_TRUE(call.get());
  EXPECT_FALSE(g.response.success);
  EXPECT_EQ(g.response.message, "aborted: cancelled");
  ros::WallDuration(1.0).sleep();
  // Still from 0.3 s after the cancel on (a packet period and the record's 20 ms).
  expectArmStill(t0 + 0.3, wallNow(), "after ~cancel");
}

TEST_F(GraspExecutorTest, TheGamepadTakingOverAbortsTheGrasp)
{
  ros::Publisher pad = nh_.advertise<sensor_msgs::JointState>("joy_joint_velocity_cmd", 1);
  servosila_engineer::Grasp g;
  auto call = startGrasp(&g, target(0.45, 0.05, 0.05, 0.0));
  ASSERT_FALSE(lastRow().armStill()) << "the arm never moved";
  // The operator's pad (priority 100) sends a stop: it owns the robot from now on.
  sensor_msgs::JointState stop;
  stop.name = {"waist", "shoulder", "elbow", "neck"};
  stop.velocity = {0.0, 0.0, 0.0, 0.0};
  const double t0 = wallNow();
  for (int i = 0; i < 30 && call.wait_for(std::chrono::milliseconds(0)) != std::future_status::ready; ++i)
  {
    pad.publish(stop);
    ros::WallDuration(0.1).sleep();
  }
  ASSERT_TRUE(call.get());
  EXPECT_FALSE(g.response.success);
  EXPECT_EQ(g.response.message, "aborted: preempted by gamepad");
  ros::WallDuration(1.0).sleep();
  expectArmStill(t0 + 0.3, wallNow(), "after the gamepad took over");
  // The pad's timeout (0.5 s) gives the robot back before the next test.
  ros::WallDuration(1.0).sleep();
}

TEST_F(GraspExecutorTest, AnEStopReleasedAtOnceStillEndsTheGrasp)
{
  // Pressed and released within a few milliseconds, between two of the executor's
  // control periods: the grasp must not carry on after the release.
  ros::ServiceClient release = nh_.serviceClient<std_srvs::Trigger>(bridge_ + "/release");
  ASSERT_TRUE(release.waitForExistence(ros::Duration(5.0)));
  servosila_engineer::Grasp g;
  auto call = startGrasp(&g, target(0.45, 0.05, 0.05, 0.0));
  ASSERT_FALSE(lastRow().armStill()) << "the arm never moved";
  std_msgs::Bool b;
  b.data = true;
  const double t0 = wallNow();
  estop_pub_.publish(b);
  std_srvs::Trigger r;
  // The release is refused until the bridge has taken the press.
  for (int i = 0; i < 100 && !(release.call(r) && r.response.success); ++i)
    ros::WallDuration(0.005).sleep();
  ASSERT_TRUE(r.response.success) << r.response.message;
  const double released = wallNow();
  ASSERT_TRUE(call.get());
  EXPECT_FALSE(g.response.success);
  EXPECT_EQ(g.response.message, "aborted: e-stop");
  std::printf("e-stop pressed and released %.0f ms later: %s\n", (released - t0) * 1000.0, g.response.message.c_str());
  ros::WallDuration(1.5).sleep();
  expectArmStill(t0 + 0.3, wallNow(), "after an e-stop released at once");
}

TEST_F(GraspExecutorTest, EStopDuringAGraspStopsTheArmWithinAPacketPeriod)
{
  servosila_engineer::Grasp g;
  auto call = startGrasp(&g, target(0.45, -0.05, 0.0, -M_PI / 2));
  ASSERT_FALSE(lastRow().armStill()) << "the arm never moved";
  std_msgs::Bool b;
  b.data = true;
  const double t0 = wallNow();
  estop_pub_.publish(b);
  ASSERT_TRUE(call.get());
  EXPECT_FALSE(g.response.success);
  EXPECT_EQ(g.response.message, "aborted: e-stop");
  ros::WallDuration(0.5).sleep();
  const auto rows = readMotorCsv(csv_);
  double stopped_at = -1.0;
  for (const MotorRow& r : rows)
    if (r.t >= t0 && r.armStill())
    {
      stopped_at = r.t;
      break;
    }
  ASSERT_GT(stopped_at, 0.0) << "the arm never stopped";
  double rate = 5.0;
  nh_.getParam(bridge_ + "/rate", rate);
  std::printf("e-stop: the mock's arm stopped %.0f ms after it was published (packet period %.0f ms)\n",
              (stopped_at - t0) * 1000.0, 1000.0 / rate);
  EXPECT_LT(stopped_at - t0, 1.0 / rate);
  expectArmStill(stopped_at + 0.021, wallNow(), "after the e-stop");
  // The arm refuses to start while the e-stop is engaged.
  servosila_engineer::Grasp again;
  again.request.target = target(0.45, 0.0, 0.05, 0.0);
  ASSERT_TRUE(grasp_.call(again));
  EXPECT_FALSE(again.response.success);
  EXPECT_NE(again.response.message.find("e-stop"), std::string::npos) << again.response.message;
}

TEST_F(GraspExecutorTest, StartUpRefusesAModelWithoutTheChainOrTheBridgesJoints)
{
  std::string urdf;
  ASSERT_TRUE(nh_.getParam("robot_description", urdf));
  auto replaced = [&](const std::string& from, const std::string& to)
  {
    std::string u = urdf;
    for (std::size_t at = u.find(from); at != std::string::npos; at = u.find(from, at + to.size()))
      u.replace(at, from.size(), to);
    return u;
  };
  struct Case
  {
    const char* ns;
    std::string description;  // "" : none
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"/bad_no_description", "", "no robot_description"},
      {"/bad_no_tool", replaced("gripper_tool_frame", "gripper_other_frame"), "gripper_tool_frame"},
      {"/bad_joint_name", replaced("name=\"neck\"", "name=\"head_tilt\""), "neck"},
      {"/bad_xml", "<robot name=", "robot_description"},
  };
  for (const Case& c : cases)
  {
    if (!c.description.empty())
      nh_.setParam(std::string(c.ns) + "/robot_description", c.description);
    std::string out;
    const int rc = servosila_test::runProcess({SERVOSILA_EXECUTOR_EXE, std::string("__ns:=") + c.ns}, 20.0, &out);
    EXPECT_EQ(rc, 1) << c.ns << ": " << out;
    EXPECT_NE(out.find(c.expect), std::string::npos) << c.ns << ": " << out;
    std::printf("%s: exit %d: %s\n", c.ns, rc, out.substr(0, out.find('\n')).c_str());
  }
}

TEST_F(GraspExecutorTest, TheEstimatorRefusesARobotModelForAnotherPostureOrFrame)
{
  const std::string model = std::string(SERVOSILA_SOURCE_DIR) + "/config/grasp_model_robot.yaml";
  // Each case in a node name of its own, its parameters set here (a list cannot be
  // given on the command line).
  XmlRpc::XmlRpcValue other_posture;
  for (int j = 0; j < 4; ++j)
    other_posture[j] = std::vector<double>{0.0, 1.0, -1.5, 0.15}[static_cast<std::size_t>(j)];
  nh_.setParam("/bad_estimator_posture/observation_posture", other_posture);
  nh_.setParam("/bad_estimator_frame/frame", std::string("odom"));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"bad_estimator_posture", "trained for the observation posture"}, {"bad_estimator_frame", "odom"}};
  for (const auto& c : cases)
  {
    std::string out;
    const int rc =
        servosila_test::runProcess({SERVOSILA_ESTIMATOR_EXE, "__name:=" + c.first, "_model:=" + model}, 20.0, &out);
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find(c.second), std::string::npos) << out;
    std::printf("%s: exit %d: %s\n", c.first.c_str(), rc, out.substr(0, out.find('\n')).c_str());
  }
}

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "grasp_executor_rostest");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
