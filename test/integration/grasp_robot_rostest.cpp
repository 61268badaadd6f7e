// rostest: the grasp on the arm end to end (launch/grasp_robot.launch). sim_camera draws
// the robot's front camera where tf has it, grasp_estimator predicts from that image
// with config/grasp_model_robot.yaml, grasp_executor moves mock_robot's arm through the
// bridge (~grasp_seen). The test compares forward kinematics (KDL on the URDF) of the
// mock's joint counts at the moment the gripper closed with the rendered object's true
// grasp (grasp_truth, base_link): within 0.01 m on x, y and z and 4 degrees of pitch.
//
// Private parameters: motors_csv (the mock's --record-motors file), objects (20), seed,
// min_rate (0.95): the share of objects that must be grasped within the tolerance.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <ros/topic.h>

#include <cmath>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/JointState.h>
#include <std_srvs/Trigger.h>

#include <ros/package.h>

#include "servosila_engineer/Grasp.h"
#include "servosila_engineer/SetScene.h"
#include "servosila_engineer/kinematics/collision_model.h"
#include "servosila_test/mock_motors.h"

namespace
{
namespace k = servosila_engineer::kinematics;
using servosila_test::ArmModel;
using servosila_test::MotorRow;

double wallNow()
{
  return ros::WallTime::now().toSec();
}

// Table 5: the training boxes' heights, each with its seven lengths (m).
struct Shape
{
  double height, length;
};
std::vector<Shape> table5()
{
  const double heights[7] = {0.025, 0.05, 0.07, 0.09, 0.12, 0.16, 0.20};
  const double lengths[4][7] = {{0.03, 0.05, 0.07, 0.09, 0.12, 0.16, 0.20},
                                {0.03, 0.05, 0.07, 0.10, 0.12, 0.16, 0.20},
                                {0.03, 0.06, 0.09, 0.12, 0.14, 0.16, 0.20},
                                {0.03, 0.06, 0.09, 0.12, 0.15, 0.18, 0.20}};
  std::vector<Shape> s;
  for (double h : heights)
  {
    const int row = h <= 0.09 ? 0 : h == 0.12 ? 1 : h == 0.16 ? 2 : 3;
    for (double l : lengths[row])
      s.push_back({h, l});
  }
  return s;
}

class Latest
{
public:
  void onPose(const geometry_msgs::PoseStamped::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    last_ = *m;
    received_ = wallNow();
  }
  bool since(double t, geometry_msgs::PoseStamped* out)
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (received_ < t)
      return false;
    *out = last_;
    return true;
  }

private:
  std::mutex mutex_;
  geometry_msgs::PoseStamped last_;
  double received_ = -1.0;
};

TEST(GraspRobot, GraspsRandomTable5BoxesSeenByTheRobotsCamera)
{
  ros::NodeHandle nh, pnh("~");
  std::string csv;
  ASSERT_TRUE(pnh.getParam("motors_csv", csv));
  int objects = 20, seed = 5;
  double min_rate = 0.95;
  pnh.param("objects", objects, objects);
  pnh.param("seed", seed, seed);
  pnh.param("min_rate", min_rate, min_rate);
  ArmModel arm;
  ASSERT_EQ(arm.load(nh, "/teleop_bridge"), "");
  ASSERT_TRUE(ros::topic::waitForMessage<sensor_msgs::JointState>("joint_states", nh, ros::Duration(30.0)));
  ros::ServiceClient scene = nh.serviceClient<servosila_engineer::SetScene>("/grasp/camera/set_scene");
  ros::ServiceClient home = nh.serviceClient<std_srvs::Trigger>("/grasp_executor/home");
  ros::ServiceClient seen = nh.serviceClient<std_srvs::Trigger>("/grasp_executor/grasp_seen");
  ASSERT_TRUE(scene.waitForExistence(ros::Duration(30.0)));
  ASSERT_TRUE(seen.waitForExistence(ros::Duration(30.0)));
  Latest truth, pose;
  ros::Subscriber truth_sub = nh.subscribe("/grasp/grasp_truth", 5, &Latest::onPose, &truth);
  ros::Subscriber pose_sub = nh.subscribe("/grasp/grasp_pose", 5, &Latest::onPose, &pose);

  const std::vector<Shape> shapes = table5();
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::uniform_int_distribution<std::size_t> pick(0, shapes.size() - 1);
  std::uniform_real_distribution<double> ux(0.25, 0.73), uz(0.3, 0.7);
  int within = 0, executed = 0, alternatives = 0;
  double grasp_time = 0.0;
  for (int i = 0; i < objects; ++i)
  {
    const Shape s = shapes[pick(rng)];
    servosila_engineer::SetScene set;
    set.request.object = "box";
    set.request.height = s.height;
    set.request.length = s.length;
    set.request.x = ux(rng);
    set.request.z = uz(rng);
    set.request.yaw = 0.0;
    ASSERT_TRUE(scene.call(set));
    ASSERT_TRUE(set.response.success) << set.response.message;
    std_srvs::Trigger h;
    // At start-up the executor refuses until the bridge's latched e_stop_state and
    // active_source have reached it ("... yet").
    const double ready_until = wallNow() + 15.0;
    do
    {
      ASSERT_TRUE(home.call(h));
    } while (!h.response.success && h.response.message.find(" yet") != std::string::npos && wallNow() < ready_until &&
             (ros::WallDuration(0.2).sleep(), true));
    ASSERT_TRUE(h.response.success) << h.response.message;
    // A pose and the truth from images taken at the observation posture, of this object.
    const double at_home = wallNow();
    geometry_msgs::PoseStamped predicted, true_grasp;
    const double until = at_home + 10.0;
    while (!(pose.since(at_home + 0.3, &predicted) && truth.since(at_home + 0.3, &true_grasp)) && wallNow() < until)
      ros::WallDuration(0.05).sleep();
    ASSERT_TRUE(pose.since(at_home + 0.3, &predicted)) << "no grasp_pose at the observation posture";
    ASSERT_TRUE(truth.since(at_home + 0.3, &true_grasp));
    EXPECT_EQ(true_grasp.header.frame_id, "base_link");
    EXPECT_EQ(predicted.header.frame_id, "base_link");
    const double t0 = wallNow();
    std_srvs::Trigger g;
    ASSERT_TRUE(seen.call(g));
    const auto& tp = true_grasp.pose.position;
    const double true_pitch =
        std::asin(std::max(-1.0, std::min(1.0, 2.0 * (true_grasp.pose.orientation.x * true_grasp.pose.orientation.z -
                                                      true_grasp.pose.orientation.w * true_grasp.pose.orientation.y))));
    if (!g.response.success)
    {
      std::printf("object %2d: box %.3f x %.3f at thesis x %.3f z %.3f: %s\n", i, s.height, s.length, set.request.x,
                  set.request.z, g.response.message.c_str());
      continue;
    }
    ++executed;
    // Lifted, the camera sees the scene from another posture: the estimator says so and
    // publishes no pose (it would be a wrong one).
    const double lifted = wallNow();
    ros::WallDuration(1.5).sleep();
    geometry_msgs::PoseStamped stray;
    EXPECT_FALSE(pose.since(lifted + 0.3, &stray)) << "a grasp_pose from an image taken away from the posture";
    const auto rows = servosila_test::readMotorCsv(csv);
    const MotorRow* at = servosila_test::graspRow(rows, t0);
    ASSERT_NE(at, nullptr) << "the gripper never opened then closed";
    const KDL::Frame f = arm.tool(*at);
    // A side grasp the collision check refused is done from above (issue 30): then the
    // truth is the thesis's top grasp of the box the scene holds, its tool min(0.02,
    // h / 2) below the top (the table top is at z = 0).
    const bool instead = g.response.message.find("a top grasp instead") != std::string::npos;
    const double want_z = instead ? s.height - std::min(0.02, s.height / 2.0) : tp.z;
    const double want_pitch = instead ? -M_PI / 2 : true_pitch;
    alternatives += instead ? 1 : 0;
    const double ex = f.p.x() - tp.x, ey = f.p.y() - tp.y, ez = f.p.z() - want_z;
    const double ea = std::fabs(ArmModel::pitch(f) - want_pitch) * 180.0 / M_PI;
    const bool ok = std::fabs(ex) < 0.01 && std::fabs(ey) < 0.01 && std::fabs(ez) < 0.01 && ea < 4.0;
    within += ok ? 1 : 0;
    // The time of the grasp itself, from the executor's report ("..., 14.2 s").
    const auto comma = g.response.message.rfind(", ");
    if (comma != std::string::npos)
      grasp_time += std::atof(g.response.message.c_str() + comma + 2);
    std::printf(
        "object %2d: box %.3f x %.3f, %s grasp at (%.3f, %.3f, %.3f): the arm %+.1f %+.1f %+.1f mm, %.2f deg "
        "off: %s [%s]\n",
        i, s.height, s.length, want_pitch < -0.7 ? "top" : "side", tp.x, tp.y, want_z, ex * 1000.0, ey * 1000.0,
        ez * 1000.0, ea, ok ? "ok" : "MISSED", g.response.message.c_str());
  }
  std::printf(
      "grasped within 0.01 m and 4 deg: %d of %d objects (%d executed, %d from above instead of the side); "
      "mean grasp %.1f s\n",
      within, objects, executed, alternatives, executed ? grasp_time / executed : 0.0);
  EXPECT_GE(within, static_cast<int>(std::ceil(min_rate * objects)));
}

// Issue 30 on the real processes: the planner refuses a grasp into the table before
// anything moves; the pad holding the shoulder and elbow down from the observation
// posture (the elbow alone brought the tool to z = 0.002 m inside the chassis before)
// stops with at least 0.01 m left, judged on the mock's recorded encoders through the URDF's collision model;
// and backing out moves at once.
TEST(GraspRobot, TheArmNeverHitsTheTableOrItsOwnBody)
{
  ros::NodeHandle nh, pnh("~");
  std::string csv, urdf;
  ASSERT_TRUE(pnh.getParam("motors_csv", csv));
  ASSERT_TRUE(nh.getParam("robot_description", urdf));
  ArmModel arm;
  ASSERT_EQ(arm.load(nh, "/teleop_bridge"), "");
  k::Workspace ws;
  ASSERT_EQ(k::loadWorkspace(ros::package::getPath("servosila_engineer") + "/config/workspace.yaml", &ws), "");
  k::CollisionModel model;
  ASSERT_EQ(k::CollisionModel::create(urdf, ws, {"waist"}, &model), "");
  auto nearest = [&](const MotorRow& r)
  {
    const KDL::JntArray a = arm.angles(r);
    Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.jointNames().size()));
    const char* names[4] = {"waist", "shoulder", "elbow", "neck"};
    for (unsigned j = 0; j < 4; ++j)
      q[model.jointIndex(names[j])] = a(j);
    return model.nearest(q, 1.0);
  };
  ros::ServiceClient home = nh.serviceClient<std_srvs::Trigger>("/grasp_executor/home");
  ros::ServiceClient grasp = nh.serviceClient<servosila_engineer::Grasp>("/grasp_executor/grasp");
  ASSERT_TRUE(home.waitForExistence(ros::Duration(30.0)));
  ASSERT_TRUE(grasp.waitForExistence(ros::Duration(30.0)));
  ros::Publisher pad = nh.advertise<sensor_msgs::JointState>("/joy_joint_velocity_cmd", 5);
  auto goHome = [&]
  {
    std_srvs::Trigger h;
    const double until = wallNow() + 60.0;
    do
      ASSERT_TRUE(home.call(h));
    while (!h.response.success && wallNow() < until && (ros::WallDuration(0.5).sleep(), true));
    ASSERT_TRUE(h.response.success) << h.response.message;
  };
  goHome();

  // The table case: a top grasp 5 cm below the table top.
  servosila_engineer::Grasp g;
  g.request.target.header.frame_id = "base_link";
  g.request.target.pose.position.x = 0.44;
  g.request.target.pose.position.z = -0.05;
  g.request.target.pose.orientation.y = std::sin(M_PI / 4);  // Ry(90 deg): the tool's x straight down
  g.request.target.pose.orientation.w = std::cos(M_PI / 4);
  const double t0 = wallNow();
  ASSERT_TRUE(grasp.call(g));
  const double t1 = wallNow();
  EXPECT_FALSE(g.response.success) << g.response.message;
  EXPECT_NE(g.response.message.find("within 0.00 m of table at (0.44, 0.00, 0.00)"), std::string::npos)
      << g.response.message;
  std::printf("the table case: %s\n", g.response.message.c_str());
  ros::WallDuration(0.5).sleep();
  for (const MotorRow& r : servosila_test::readMotorCsv(csv))
  {
    if (r.t > t0 && r.t < t1 + 0.3)
    {
      ASSERT_TRUE(r.armStill()) << "the arm moved at " << r.t << " for a refused grasp";
    }
  }

  // The pad holds the shoulder and the elbow down (the neck follows the elbow) until
  // they stop.
  sensor_msgs::JointState down;
  down.name = {"shoulder", "elbow"};
  down.velocity = {-0.3, -0.3};
  const double p0 = wallNow();
  for (double t = 0.0; t < 14.0; t += 0.1)
  {
    down.header.stamp = ros::Time::now();
    pad.publish(down);
    ros::WallDuration(0.1).sleep();
  }
  const double p1 = wallNow();
  double least = 1e9, elbow_2s_before = std::nan(""), elbow_at_end = std::nan("");
  std::string where;
  const auto rows = servosila_test::readMotorCsv(csv);
  for (const MotorRow& r : rows)
  {
    if (r.t < p0 || r.t > p1)
      continue;
    const k::CollisionModel::Contact c = nearest(r);
    if (c.pair >= 0 && c.d.distance < least)
    {
      least = c.d.distance;
      where = model.describe(c);
    }
    if (r.t <= p1 - 2.0)
      elbow_2s_before = arm.angles(r)(2);
    elbow_at_end = arm.angles(r)(2);
  }
  // It creeps to a stop (the speed scales with the distance left): over the last 2 s
  // of the pad's push the elbow moved at most 0.02 rad.
  std::printf("the pad's shoulder and elbow down: stopped %.3f m short (%s); the elbow's last 2 s: %.4f rad\n", least,
              where.c_str(), elbow_at_end - elbow_2s_before);
  EXPECT_GE(least, 0.01) << where;
  EXPECT_LT(least, 0.06) << "it stopped early: " << where;
  EXPECT_LT(std::fabs(elbow_at_end - elbow_2s_before), 0.02) << "the elbow did not stop while the pad held it down";

  // Backing out: the elbow up again moves at once.
  sensor_msgs::JointState up;
  up.name = {"elbow"};
  up.velocity = {0.3};
  const double b0 = wallNow();
  for (double t = 0.0; t < 2.0; t += 0.1)
  {
    up.header.stamp = ros::Time::now();
    pad.publish(up);
    ros::WallDuration(0.1).sleep();
  }
  ros::WallDuration(0.5).sleep();
  const auto after = servosila_test::readMotorCsv(csv);
  const MotorRow* first = nullptr;
  const MotorRow* last = nullptr;
  for (const MotorRow& r : after)
    if (r.t >= b0)
    {
      first = first ? first : &r;
      last = &r;
    }
  ASSERT_TRUE(first && last);
  EXPECT_GT(arm.angles(*last)(2) - arm.angles(*first)(2), 0.3) << "the elbow did not back out";
  up.velocity = {0.0};
  pad.publish(up);
  ros::WallDuration(1.0).sleep();  // the pad's source times out (0.5 s)
  goHome();
}

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "grasp_robot_rostest");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
