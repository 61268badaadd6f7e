// The live collision check (issue 30), ROS-free, closed on the mock robot's encoders:
// ArmController with the CollisionGuard of the package's URDF and workspace drives
// mock::MockRobot; the distances are judged on the mock's joint readings through the
// collision model, as the bridge would see them. Also the guard's rules alone, and the
// controller's side of the hook (scaling, the whole posture needed).
#include "servosila_engineer/kinematics/collision_guard.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "servosila_test/package_files.h"

#include "servosila_engineer/kinematics/arm_kinematics.h"
#include "servosila_engineer/mock/mock_robot.h"
#include "servosila_engineer/protocol/si_conversion.h"
#include "servosila_engineer/teleop/arm_controller.h"

using namespace servosila_engineer;
namespace k = kinematics;
using teleop::ArmController;
using teleop::Joint;

namespace
{
const std::string kSource = SERVOSILA_SOURCE_DIR;

using servosila_test::readFile;

std::vector<std::string> bridgeJoints()
{
  std::vector<std::string> j;
  for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
    j.push_back(teleop::jointName(static_cast<Joint>(i)));
  return j;
}

/// The mock, the controller with the guard, and the loop between them: commands at
/// 50 Hz, telemetry every 0.1 s (mock_robot's rate in the launch files).
class GuardedArm : public ::testing::Test
{
protected:
  void SetUp() override
  {
    k::Workspace ws;
    ASSERT_EQ(k::loadWorkspace(kSource + "/config/workspace.yaml", &ws), "");
    const std::string urdf = readFile(kSource + "/urdf/servosila_engineer.urdf");
    ASSERT_EQ(k::CollisionModel::create(urdf, ws, {"waist"}, &model_), "");
    ASSERT_EQ(
        k::ArmChain::fromUrdf(urdf, "base_link", "gripper_tool_frame", {"waist", "shoulder", "elbow", "neck"}, &chain_),
        "");
    guard_ = k::CollisionGuard(model_, k::GuardConfig(), bridgeJoints());
    arm_.setMotionGuard(
        [this](const std::array<teleop::GuardSample, teleop::kNumJoints>& s)
        {
          std::vector<k::GuardJoint> j(s.size());
          for (std::size_t i = 0; i < s.size(); ++i)
            j[i] = {s[i].position, s[i].velocity, s[i].age, s[i].interval};
          const k::GuardVerdict v = guard_.check(j);
          return teleop::GuardResult{v.scale, v.reason};
        });
    read();
  }

  /// The mock's joints in rad, by Joint.
  std::array<double, teleop::kNumJoints> angles() const
  {
    const protocol::TelemetryPacket tel = mock_.telemetry();
    std::array<double, teleop::kNumJoints> a{};
    for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
      for (std::size_t m = 0; m < tel.motor_count; ++m)
        if (tel.motors[m].device_id == cfg_.joints[i].range.device_id)
          a[i] = teleop::radOf(cfg_.joints[i].range, tel.motors[m].position);
    return a;
  }
  /// The collision model's nearest pair at the mock's posture.
  k::CollisionModel::Contact nearest() const
  {
    const auto a = angles();
    Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model_.jointNames().size()));
    for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
      q[model_.jointIndex(teleop::jointName(static_cast<Joint>(i)))] = a[i];
    return model_.nearest(q, 1.0);
  }
  void read()
  {
    const protocol::TelemetryPacket tel = mock_.telemetry();
    for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
      for (std::size_t m = 0; m < tel.motor_count; ++m)
        if (tel.motors[m].device_id == cfg_.joints[i].range.device_id)
          arm_.setPosition(static_cast<Joint>(i), tel.motors[m].position, t_);
  }
  /// seconds of commands (rad/s by joint name, re-sent every step), closed on the mock.
  /// Returns the smallest distance seen on the mock's readings.
  double run(const std::vector<std::pair<std::string, double>>& cmd, double seconds)
  {
    double least = 1e9;
    const protocol::ControlPacket zero =
        protocol::makeDrivePacket(protocol::toDriveUnits(0, 0, protocol::SpeedScaling{}), protocol::DriveMapping{});
    for (int step = 0; step < static_cast<int>(seconds / 0.02); ++step)
    {
      for (const auto& c : cmd)
        EXPECT_EQ(arm_.setJointVelocity(c.first, c.second, t_), teleop::Refusal::kNone);
      const protocol::ControlPacket p = arm_.compose(zero, t_);
      arm_.sent(p);
      const auto bytes = protocol::encodeControl(p);
      std::string err;
      for (int i = 0; i < 2; ++i)
      {
        t_ += 0.01;
        EXPECT_TRUE(mock_.handleDatagram(bytes.data(), bytes.size(), t_, &err)) << err;
        mock_.step(t_);
      }
      if (step % 5 == 4)
        read();
      const k::CollisionModel::Contact c = nearest();
      if (c.pair >= 0)
        least = std::min(least, c.d.distance);
    }
    for (const auto& c : cmd)
      arm_.setJointVelocity(c.first, 0.0, t_);
    return least;
  }
  /// Joint by joint to a posture (no guard on the way is needed for these: each is
  /// clear of everything).
  void moveTo(double waist, double shoulder, double elbow, double neck)
  {
    auto towards = [&](Joint j, double goal)
    {
      for (int i = 0; i < 400; ++i)
      {
        const double e = goal - angles()[static_cast<std::size_t>(j)];
        if (std::fabs(e) < 0.01)
          return;
        run({{teleop::jointName(j), std::clamp(2.0 * e, -0.4, 0.4)}}, 0.1);
      }
    };
    towards(Joint::kShoulder, shoulder);
    towards(Joint::kWaist, waist);
    towards(Joint::kElbow, elbow);
    towards(Joint::kNeck, neck);
    run({}, 0.3);
  }

  const teleop::ArmConfig cfg_ = teleop::defaultArmConfig();
  mock::MockRobot mock_{mock::MockConfig{}};
  ArmController arm_{cfg_};
  k::CollisionModel model_;
  k::ArmChain chain_;
  k::CollisionGuard guard_;
  double t_ = 0.0;
};
}  // namespace

// The case: from the observation posture, the pad holds the shoulder and the
// elbow down towards the chassis.
TEST_F(GuardedArm, ThePadDrivingShoulderAndElbowDownStopsShortOfTheChassis)
{
  moveTo(0.0, 1.85, -1.5, 0.15);
  ASSERT_GT(nearest().d.distance, 0.05) << model_.describe(nearest());
  const double least = run({{"shoulder", -0.3}, {"elbow", -0.3}}, 15.0);
  EXPECT_GE(least, 0.01) << model_.describe(nearest());
  // It stopped (the pad still holds both), and says why, naming the bodies.
  const auto before = angles();
  run({{"shoulder", -0.3}, {"elbow", -0.3}}, 2.0);
  const auto after = angles();
  EXPECT_NEAR(after[1], before[1], 0.01);
  EXPECT_NEAR(after[2], before[2], 0.01);
  arm_.setJointVelocity("shoulder", -0.3, t_);
  arm_.setJointVelocity("elbow", -0.3, t_);
  const std::string why = arm_.status(protocol::ControlPacket(), t_).guard.reason;
  EXPECT_NE(why.find("stopped: "), std::string::npos) << why;
  EXPECT_NE(why.find(" m from "), std::string::npos) << why;
  std::printf("stopped %.3f m short (%s): %s\n", least, model_.describe(nearest()).c_str(), why.c_str());
}

TEST_F(GuardedArm, BackingOutAlwaysMoves)
{
  moveTo(0.0, 1.85, -1.5, 0.15);
  run({{"shoulder", -0.3}, {"elbow", -0.3}}, 15.0);
  const double stopped_at = nearest().d.distance;
  const auto before = angles();
  run({{"elbow", 0.3}}, 2.0);
  EXPECT_GT(angles()[2], before[2] + 0.3) << "the elbow did not back out";
  EXPECT_GT(nearest().d.distance, stopped_at);
}

TEST_F(GuardedArm, TheGripperDrivenIntoTheTableFromAboveStopsBeforeIt)
{
  // Over the table's middle, pointing down, 0.15 m above its top.
  k::ArmIk ik;
  ASSERT_EQ(k::ArmIk::create(chain_, 0.0873, &ik), "");
  k::ArmTarget target;
  target.position = Eigen::Vector3d(0.44, 0.0, 0.15);
  target.pitch = -M_PI / 2;
  target.outward = true;
  const k::IkResult r = ik.solve(target, Eigen::VectorXd(Eigen::Vector4d(0.0, 1.0, -1.0, 1.0)));
  ASSERT_EQ(r.status, k::IkStatus::kSolved) << r.reason;
  moveTo(r.q[0], r.q[1], r.q[2], r.q[3]);
  ASSERT_GT(nearest().d.distance, 0.05) << model_.describe(nearest());
  std::printf("over the table: %s\n", model_.describe(nearest()).c_str());
  // The table is a support surface (config/workspace.yaml): the fingers may come
  // within 5 mm of it (a top grasp of a 2.5 cm box needs 1.25 cm), never into it.
  const double least = run({{"shoulder", -0.3}}, 10.0);
  EXPECT_GE(least, 0.003) << model_.describe(nearest());
  EXPECT_NE(model_.describe(nearest()).find("table"), std::string::npos) << model_.describe(nearest());
  // And up again.
  const auto before = angles();
  run({{"shoulder", 0.3}}, 1.0);
  EXPECT_GT(angles()[1], before[1] + 0.1);
}

TEST_F(GuardedArm, EveryJointNeedsAFreshReadingOnceOneMoves)
{
  moveTo(0.0, 1.85, -1.5, 0.15);
  // Only the shoulder's reading stays fresh: the waist moves nothing.
  const protocol::ControlPacket zero;
  const auto tel = mock_.telemetry();
  t_ += 5.0;
  for (std::size_t m = 0; m < tel.motor_count; ++m)
    if (tel.motors[m].device_id == cfg_.joints[static_cast<std::size_t>(Joint::kWaist)].range.device_id)
      arm_.setPosition(Joint::kWaist, tel.motors[m].position, t_);
  ASSERT_EQ(arm_.setJointVelocity("waist", 0.3, t_), teleop::Refusal::kNone);
  const protocol::ControlPacket p = arm_.compose(zero, t_);
  EXPECT_EQ(p.axes[0], 0);
  EXPECT_EQ(p.buttons[9], 0);
  EXPECT_NE(arm_.status(zero, t_).guard.reason.find("no fresh"), std::string::npos)
      << arm_.status(zero, t_).guard.reason;
}

TEST(CollisionGuardRules, SlowsWithTheDistanceAndNeverHoldsAMotionApart)
{
  k::Workspace ws;
  ASSERT_EQ(k::loadWorkspace(kSource + "/config/workspace.yaml", &ws), "");
  k::CollisionModel model;
  ASSERT_EQ(k::CollisionModel::create(readFile(kSource + "/urdf/servosila_engineer.urdf"), ws, {"waist"}, &model), "");
  const k::CollisionGuard guard(model, k::GuardConfig(), bridgeJoints());
  // The shoulder lowered from the straight arm over the table's far edge: the gripper
  // (at q = 0, 5 mm into the table's corner) goes deeper; raised, it leaves.
  std::vector<k::GuardJoint> j(5);
  for (auto& x : j)
    x.interval = 0.1;
  j[1].velocity = -0.1;
  EXPECT_EQ(guard.check(j).scale, 0.0);
  EXPECT_NE(guard.check(j).reason.find("stopped: gripper 0.00 m from table"), std::string::npos)
      << guard.check(j).reason;
  j[1].velocity = 0.1;
  EXPECT_EQ(guard.check(j).scale, 1.0);
  EXPECT_EQ(guard.check(j).reason, "");
  // Raised 0.15 rad the gripper is a few cm above the table: lowering it is slowed,
  // not stopped, and the nearer the slower.
  double last = 1.0;
  for (double shoulder : {0.25, 0.2, 0.15, 0.1})
  {
    j[1].position = shoulder;
    j[1].velocity = -0.1;
    const k::GuardVerdict v = guard.check(j);
    EXPECT_LE(v.scale, last) << shoulder;
    last = v.scale;
  }
  EXPECT_LT(last, 1.0);
  // Nothing moving: nothing to say.
  j[1].velocity = 0.0;
  EXPECT_EQ(guard.check(j).scale, 1.0);
}

TEST(CollisionGuardRules, ConfigIsChecked)
{
  k::GuardConfig c;
  EXPECT_EQ(k::validate(c), "");
  c.stop_distance = 0.2;
  EXPECT_NE(k::validate(c).find("collision_slowdown_distance = "), std::string::npos);
  c.stop_distance = -1.0;
  EXPECT_NE(k::validate(c).find("collision_stop_distance = "), std::string::npos);
}
