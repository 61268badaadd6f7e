// The staged joint moves and the grasp plan (ROS-free), against a simulated arm that
// does what the protocol does: speeds only, the neck dragged by the elbow, readings
// that come at 10 Hz or once a second.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "servosila_engineer/kinematics/grasp_plan.h"
#include "servosila_engineer/kinematics/joint_motion.h"
#include "servosila_engineer/kinematics/path_check.h"

namespace k = servosila_engineer::kinematics;

namespace
{
std::vector<k::JointLimits> limits()
{
  // The URDF's limits less 5 degrees.
  const double m = 0.0873;
  return {{-3.7385 + m, 2.3963 - m}, {-0.2862 + m, 1.9931 - m}, {-3.7856 + m, 0.0 - m}, {0.0 + m, 3.2952 - m}};
}

/// The robot as the bridge and mock_robot move it: what is commanded is what moves,
/// except that while the elbow moves the neck follows it (true_coupling) and the neck's
/// own command is not sent.
struct SimArm
{
  k::Joints q = k::Joints::Zero();
  double true_coupling = -1.0083;
  void advance(const k::Joints& v, double dt)
  {
    k::Joints e = v;
    if (v[k::kElbow] != 0.0)
      e[k::kNeck] = true_coupling * v[k::kElbow];
    q += e * dt;
  }
};

struct RunResult
{
  bool done = false;
  bool failed = false;
  double time = 0.0;
  k::Joints final_q = k::Joints::Zero();
  std::string error;
  bool neck_left_limits = false;
};

/// Runs a move at a 20 Hz control rate with readings every reading_period.
RunResult run(const k::Joints& start, const k::Joints& goal, double reading_period, double true_coupling = -1.0083,
              double timeout = 120.0)
{
  k::MotionConfig c;
  k::JointMotion motion(c, limits());
  SimArm arm;
  arm.q = start;
  arm.true_coupling = true_coupling;
  k::JointPredictor pred(c.coupling);
  RunResult r;
  double t = 0.0, next_reading = 0.0;
  pred.reading(arm.q, t);
  r.error = motion.start(start, goal);
  if (!r.error.empty())
  {
    r.failed = true;
    return r;
  }
  const double dt = 0.05;
  const auto lim = limits();
  while (t < timeout)
  {
    if (t >= next_reading)
    {
      pred.reading(arm.q, t);
      next_reading += reading_period;
    }
    const double gain = std::min(c.gain, 0.8 / reading_period);
    const auto tick = motion.step(pred.predict(t), pred.lastReading(), pred.readingTime(), t, gain);
    if (tick.done || tick.failed)
    {
      r.done = tick.done;
      r.failed = tick.failed;
      r.error = motion.error();
      break;
    }
    pred.commanded(tick.velocity, t);
    arm.advance(tick.velocity, dt);
    if (arm.q[k::kNeck] < lim[3].lower - 1e-9 || arm.q[k::kNeck] > lim[3].upper + 1e-9)
      r.neck_left_limits = true;
    t += dt;
  }
  r.time = t;
  r.final_q = arm.q;
  return r;
}
}  // namespace

TEST(JointMotion, ValidateNamesTheField)
{
  k::MotionConfig c;
  EXPECT_EQ(k::validate(c), "");
  c.max_speed = 0.0;
  EXPECT_NE(k::validate(c).find("max_speed"), std::string::npos);
  c = k::MotionConfig();
  c.goal_tolerance = c.settle_tolerance / 2;
  EXPECT_NE(k::validate(c).find("goal_tolerance"), std::string::npos);
  c = k::MotionConfig();
  c.coupling = NAN;
  EXPECT_NE(k::validate(c).find("coupling"), std::string::npos);
}

TEST(JointPredictor, IntegratesCommandsSinceTheReadingWithTheNeckCoupled)
{
  k::JointPredictor p(-1.0);
  p.reading(k::Joints(0.0, 0.5, -1.0, 1.0), 10.0);
  p.commanded(k::Joints(0.1, 0.0, 0.2, 0.3), 10.5);  // the neck's own 0.3 is not sent
  const k::Joints q = p.predict(11.5);
  EXPECT_NEAR(q[0], 0.1, 1e-12);
  EXPECT_NEAR(q[1], 0.5, 1e-12);
  EXPECT_NEAR(q[2], -0.8, 1e-12);
  EXPECT_NEAR(q[3], 0.8, 1e-12);  // dragged by the elbow
  // A new reading replaces what was predicted up to it; the command still in force
  // keeps counting from there.
  p.reading(k::Joints(0.09, 0.5, -0.81, 0.81), 11.0);
  const k::Joints q2 = p.predict(12.0);
  EXPECT_NEAR(q2[0], 0.19, 1e-12);
  EXPECT_NEAR(q2[2], -0.61, 1e-12);
  // The neck alone moves when the elbow does not.
  p.commanded(k::Joints(0.0, 0.0, 0.0, -0.5), 12.0);
  EXPECT_NEAR(p.predict(13.0)[3], 0.61 - 0.5, 1e-12);
}

TEST(JointMotion, ReachesTheGoalAt10HzAnd1Hz)
{
  const k::Joints start(0.0, 1.3, -2.0, 1.35);
  const k::Joints goal(0.4, 0.7, -1.2, 1.1);
  for (double period : {0.1, 1.0})
  {
    SCOPED_TRACE(period);
    const RunResult r = run(start, goal, period);
    ASSERT_TRUE(r.done) << r.error;
    EXPECT_LT((r.final_q - goal).cwiseAbs().maxCoeff(), 2 * k::MotionConfig().settle_tolerance);
    EXPECT_FALSE(r.neck_left_limits);
    // Slower with rare readings, but not stuck.
    EXPECT_LT(r.time, period < 0.5 ? 15.0 : 60.0);
  }
}

TEST(JointMotion, AWrongCouplingIsCorrectedFromTheReadings)
{
  // The robot's neck follows the elbow 5 % more than the model says: the readings
  // show it, and the neck stage corrects it.
  const RunResult r = run(k::Joints(0.0, 1.3, -2.0, 1.35), k::Joints(0.0, 0.9, -1.0, 1.0), 0.1, -1.06);
  ASSERT_TRUE(r.done) << r.error;
  EXPECT_LT((r.final_q - k::Joints(0.0, 0.9, -1.0, 1.0)).cwiseAbs().maxCoeff(), 0.004);
}

TEST(JointMotion, MovesTheNeckFirstWhenTheElbowWouldDragItPastItsLimit)
{
  // The elbow straightens by 1.5 rad: the neck, dragged down by 1.51 rad from 1.0,
  // would go below its lower limit; moved up first, it lands at its goal.
  k::JointMotion m(k::MotionConfig(), limits());
  const k::Joints start(0.0, 0.5, -1.8, 1.0), goal(0.0, 0.5, -0.3, 0.5);
  ASSERT_EQ(m.start(start, goal), "");
  EXPECT_EQ(m.stage(), k::MoveStage::kNeckFirst);
  const RunResult r = run(start, goal, 0.1);
  ASSERT_TRUE(r.done) << r.error;
  EXPECT_FALSE(r.neck_left_limits);
  EXPECT_LT((r.final_q - goal).cwiseAbs().maxCoeff(), 0.004);
}

TEST(JointMotion, RefusesAMoveTheCouplingMakesImpossible)
{
  k::JointMotion m(k::MotionConfig(), limits());
  // The elbow's 3.4 rad would drag the neck by more than its whole range.
  const std::string e = m.start(k::Joints(0.0, 0.5, -3.6, 0.2), k::Joints(0.0, 0.5, -0.2, 3.0));
  EXPECT_NE(e.find("drags the neck"), std::string::npos) << e;
  EXPECT_EQ(m.stage(), k::MoveStage::kFailed);
  const auto t = m.step(k::Joints::Zero(), k::Joints::Zero(), 0.0, 0.0, 1.0);
  EXPECT_TRUE(t.failed);
  EXPECT_EQ(t.velocity, k::Joints::Zero());
}

TEST(JointMotion, RefusesGoalsOutsideTheLimits)
{
  k::JointMotion m(k::MotionConfig(), limits());
  const std::string e = m.start(k::Joints(0.0, 0.5, -1.0, 1.0), k::Joints(0.0, 2.5, -1.0, 1.0));
  EXPECT_NE(e.find("shoulder"), std::string::npos) << e;
  EXPECT_NE(m.start(k::Joints(0.0, 0.5, -1.0, NAN), k::Joints(0.0, 0.5, -1.0, 1.0)), "");
}

TEST(JointMotion, NeverFasterThanMaxSpeedAndStopsWithZero)
{
  k::MotionConfig c;
  k::JointMotion m(c, limits());
  ASSERT_EQ(m.start(k::Joints(0.0, 0.5, -1.0, 1.0), k::Joints(1.5, 0.5, -1.0, 1.0)), "");
  auto t = m.step(k::Joints(0.0, 0.5, -1.0, 1.0), k::Joints(0.0, 0.5, -1.0, 1.0), 0.0, 0.0, 2.0);
  EXPECT_NEAR(t.velocity[0], c.max_speed, 1e-12);
  EXPECT_EQ(t.velocity[1], 0.0);
  // At the goal by the prediction: zero speeds, and not done before a reading there.
  t = m.step(k::Joints(1.5, 0.5, -1.0, 1.0), k::Joints(0.0, 0.5, -1.0, 1.0), 0.0, 1.0, 2.0);
  EXPECT_EQ(t.velocity, k::Joints::Zero());
  EXPECT_FALSE(t.done);
}

TEST(JointMotion, AJointThatDoesNotMoveFailsAfterTheCorrections)
{
  // The waist is held (by the bridge, at a limit, or broken): readings never change.
  k::MotionConfig c;
  k::JointMotion m(c, limits());
  const k::Joints q(0.0, 0.5, -1.0, 1.0), goal(0.5, 0.5, -1.0, 1.0);
  ASSERT_EQ(m.start(q, goal), "");
  k::JointPredictor p(c.coupling);
  double t = 0.0;
  bool failed = false;
  for (int i = 0; i < 10000 && !failed; ++i, t += 0.05)
  {
    if (i % 2 == 0)
      p.reading(q, t);
    const auto tick = m.step(p.predict(t), p.lastReading(), p.readingTime(), t, 2.0);
    p.commanded(tick.velocity, t);
    failed = tick.failed;
    ASSERT_FALSE(tick.done);
  }
  EXPECT_TRUE(failed);
  EXPECT_NE(m.error().find("the waist does not follow"), std::string::npos) << m.error();
  EXPECT_LT(t, c.stall_time + 1.0);
}

// The plan on the package's URDF.
namespace
{
std::string readUrdf()
{
  std::ifstream f(SERVOSILA_URDF);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

struct Arm
{
  k::ArmChain chain;
  k::ArmIk ik;
  Arm()
  {
    const std::string e = k::ArmChain::fromUrdf(readUrdf(), "base_link", "gripper_tool_frame",
                                                {"waist", "shoulder", "elbow", "neck"}, &chain);
    EXPECT_EQ(e, "");
    EXPECT_EQ(k::ArmIk::create(chain, 0.0873, &ik), "");
  }
};

Eigen::Isometry3d pose(double x, double y, double z, double pitch)
{
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, z);
  t.linear() = k::toolOrientation(std::atan2(y, x + 0.10), pitch).toRotationMatrix();
  return t;
}
}  // namespace

TEST(GraspPlan, TopAndSideGraspsInFrontArePlannedWithPreGraspAndLift)
{
  Arm arm;
  const k::Joints home(0.0, 1.3, -2.0, 1.35);
  for (const auto& t : {pose(0.45, 0.0, 0.0, -M_PI / 2), pose(0.5, 0.1, 0.05, 0.0), pose(0.4, -0.1, -0.02, -M_PI / 2)})
  {
    const k::GraspPlan p = k::planGrasp(arm.ik, k::GraspPlanConfig(), t, home);
    ASSERT_TRUE(p.ok) << p.reason;
    double pe = 0, ae = 0;
    k::graspError(arm.chain, p.q_grasp, p.grasp, &pe, &ae);
    EXPECT_LT(pe, 1e-6);
    EXPECT_LT(ae, 1e-6);
    // The pre-grasp pose is 5 cm back along the approach, the lift 5 cm up.
    const Eigen::Vector3d pre = arm.chain.forward(Eigen::VectorXd(p.q_pregrasp)).translation();
    EXPECT_NEAR((pre - t.translation()).norm(), 0.05, 1e-6);
    EXPECT_NEAR((pre - (t.translation() - 0.05 * t.linear().col(0))).norm(), 0.0, 1e-6);
    const Eigen::Vector3d lift = arm.chain.forward(Eigen::VectorXd(p.q_lift)).translation();
    EXPECT_NEAR(lift.z() - t.translation().z(), 0.05, 1e-6);
  }
}

TEST(GraspPlan, RefusesWhatItCannotDoWithTheReason)
{
  Arm arm;
  const k::Joints home(0.0, 1.3, -2.0, 1.35);
  const k::GraspPlanConfig c;
  // Out of reach: 2 m ahead.
  k::GraspPlan p = k::planGrasp(arm.ik, c, pose(2.0, 0.0, 0.1, 0.0), home);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.reason.find("out of reach"), std::string::npos) << p.reason;
  EXPECT_TRUE(p.have_nearest);
  EXPECT_NE(p.reason.find("nearest reachable"), std::string::npos) << p.reason;
  // Behind the robot.
  p = k::planGrasp(arm.ik, c, pose(-0.5, 0.0, 0.1, 0.0), home);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.reason.find("behind the robot"), std::string::npos) << p.reason;
  // Below the ground.
  p = k::planGrasp(arm.ik, c, pose(0.45, 0.0, -0.2, -M_PI / 2), home);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.reason.find("below the ground"), std::string::npos) << p.reason;
  // NaN.
  Eigen::Isometry3d bad = pose(0.45, 0.0, 0.0, 0.0);
  bad.translation().x() = NAN;
  p = k::planGrasp(arm.ik, c, bad, home);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.reason.find("non-finite"), std::string::npos) << p.reason;
}

TEST(GraspPlan, AnObliqueApproachNeverPointsBackTowardsTheRobot)
{
  // Near the robot, a pitch of -57 degrees is also reached with the tool pointing back
  // and down (the same asin); the plan takes only the outward one, and the pre-grasp
  // pose lies back along it.
  Arm arm;
  const k::Joints home(0.0, 1.85, -1.5, 0.15);
  int planned = 0;
  for (double x : {0.30, 0.35, 0.40})
  {
    SCOPED_TRACE(x);
    const k::GraspPlan p = k::planGrasp(arm.ik, k::GraspPlanConfig(), pose(x, 0.0, 0.0, -1.0), home);
    planned += p.ok ? 1 : 0;
    if (!p.ok)
    {
      EXPECT_EQ(p.reason.find("back towards"), std::string::npos) << p.reason;
      continue;
    }
    const Eigen::Matrix3d r = arm.chain.forward(Eigen::VectorXd(p.q_grasp)).linear();
    EXPECT_GT(r.col(0).x(), 0.0) << "the approach points back: " << r.col(0).transpose();
    EXPECT_NEAR(r.col(0).z(), std::sin(-1.0), 1e-6);
    EXPECT_NEAR((p.approach - r.col(0)).norm(), 0.0, 1e-9);
    const Eigen::Vector3d pre = arm.chain.forward(Eigen::VectorXd(p.q_pregrasp)).translation();
    EXPECT_NEAR((pre - (Eigen::Vector3d(x, 0.0, 0.0) - 0.05 * r.col(0))).norm(), 0.0, 1e-6);
  }
  EXPECT_GE(planned, 1);
  // Asked outward only, the solver says so when only the backward branch exists.
  k::ArmTarget t;
  t.position = Eigen::Vector3d(0.35, 0.0, 0.0);
  t.pitch = -1.0;
  t.outward = false;
  const k::IkResult both = arm.ik.solve(t, Eigen::VectorXd(home));
  t.outward = true;
  const k::IkResult out = arm.ik.solve(t, Eigen::VectorXd(home));
  if (both.status == k::IkStatus::kSolved && out.status == k::IkStatus::kSolved)
  {
    const Eigen::Matrix3d r = arm.chain.forward(out.q).linear();
    EXPECT_GT(r.col(0).x(), 0.0);
  }
}

// The executor's path check (issue 30) on the package's URDF and the grasp scene's
// workspace (config/workspace.yaml: the ground and sim_camera's table).
namespace
{
struct Scene
{
  Arm arm;
  k::CollisionModel model;
  std::array<int, 4> index{{-1, -1, -1, -1}};
  Scene()
  {
    std::string ws_path = SERVOSILA_URDF;
    ws_path.replace(ws_path.rfind("/urdf/"), std::string::npos, "/config/workspace.yaml");
    k::Workspace ws;
    EXPECT_EQ(k::loadWorkspace(ws_path, &ws), "");
    EXPECT_EQ(k::CollisionModel::create(readUrdf(), ws, {"waist"}, &model), "");
    const char* names[4] = {"waist", "shoulder", "elbow", "neck"};
    for (std::size_t j = 0; j < 4; ++j)
      index[j] = model.jointIndex(names[j]);
  }
  /// The executor's check of a grasp from the observation posture (planMoves: the
  /// usual staging, the neck first, or through the raised pose).
  k::PathVerdict check(const Eigen::Isometry3d& target, std::vector<k::MoveRequest>* legs = nullptr)
  {
    const k::Joints home(0.0, 1.85, -1.5, 0.15);
    const k::GraspPlan p = k::planGrasp(arm.ik, k::GraspPlanConfig(), target, home);
    EXPECT_TRUE(p.ok) << p.reason;
    k::MovePlanConfig c;
    c.limits = arm.chain.limits();
    for (auto& l : c.limits)
    {
      l.lower += 0.0873;
      l.upper -= 0.0873;
    }
    std::vector<k::MoveRequest> moves = {{p.q_pregrasp, "the move to the pre-grasp", "pre-grasp", false, true},
                                         {p.q_grasp, "the approach", "approach", true, false},
                                         {p.q_lift, "the lift", "lift", true, false}};
    const Eigen::VectorXd others = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.jointNames().size()));
    k::PathVerdict v;
    v.reason = k::planMoves(model, index, others, arm.ik, c, home, &moves, &v.tool_path);
    v.ok = v.reason.empty();
    if (legs)
      *legs = moves;
    // The nearest pair over the legs chosen, checked again in one path.
    std::vector<k::PathSegment> path;
    k::Joints from = home;
    for (const auto& m : moves)
    {
      std::string e;
      const auto staged = k::stagedMove(c.motion, c.limits, from, m.goal, m.name, m.near_support, &e, m.neck_first);
      path.insert(path.end(), staged.begin(), staged.end());
      from = m.goal;
    }
    const k::PathVerdict all = k::checkPath(model, index, others, path, k::PathCheckConfig(), &arm.chain);
    v.least = all.least;
    v.least_pair = all.least_pair;
    v.samples = all.samples;
    return v;
  }
};
}  // namespace

TEST(PathCheck, ATopGraspBelowTheTableTopIsRefusedNamingTheBodiesAndWhere)
{
  Scene s;
  // The case: 5 cm below the table top at z = 0.
  const k::PathVerdict v = s.check(pose(0.44, 0.0, -0.05, -M_PI / 2));
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.reason.find("brings gripper within 0.00 m of table at (0.44, 0.00, 0.00)"), std::string::npos)
      << v.reason;
}

TEST(PathCheck, GraspsOnTheTableTopPass)
{
  Scene s;
  // grasp_robot.test's kinds: top grasps of a 2.5 cm box (the tool 1.25 cm over the
  // table) and a 5 cm one, a side grasp of a 12 cm one far enough out (nearer, the
  // pre-grasp puts the head at the chassis' front).
  for (const auto& t :
       {pose(0.44, 0.05, 0.0125, -M_PI / 2), pose(0.52, -0.08, 0.03, -M_PI / 2), pose(0.57, 0.05, 0.06, 0.0)})
  {
    const k::PathVerdict v = s.check(t);
    EXPECT_TRUE(v.ok) << v.reason;
    EXPECT_GT(v.least, 0.004) << v.least_pair;
    // Sampled so finely that the tool moves at most 1 cm between samples (within a leg).
    int jumps = 0;
    for (std::size_t i = 1; i < v.tool_path.size(); ++i)
      jumps += (v.tool_path[i] - v.tool_path[i - 1]).norm() > 0.01 ? 1 : 0;
    EXPECT_EQ(jumps, 0);
    std::printf("%d samples, nearest %s\n", v.samples, v.least_pair.c_str());
  }
}

TEST(PathCheck, ASideGraspTheUsualStagingSweepsThroughTheChassisGoesNeckFirst)
{
  Scene s;
  // The usual staging runs the arm stage with the neck at its start: the gripper swings
  // through the chassis' front. planMoves finds the neck first clear.
  std::vector<k::MoveRequest> legs;
  const k::PathVerdict v = s.check(pose(0.57, 0.05, 0.06, 0.0), &legs);
  ASSERT_TRUE(v.ok) << v.reason;
  ASSERT_GE(legs.size(), 3u);
  EXPECT_TRUE(legs[0].neck_first || legs.size() > 3) << "the usual staging of the move to the pre-grasp was taken";
  std::string e;
  const auto usual = k::stagedMove(k::MotionConfig(), s.arm.chain.limits(), k::Joints(0.0, 1.85, -1.5, 0.15),
                                   legs[0].goal, "the move to the pre-grasp", false, &e, false);
  ASSERT_EQ(e, "");
  const Eigen::VectorXd others = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(s.model.jointNames().size()));
  const k::PathVerdict direct = k::checkPath(s.model, s.index, others, usual, k::PathCheckConfig());
  EXPECT_FALSE(direct.ok) << "the usual staging is clear here: this case no longer shows the sweep";
  std::printf("usual staging: %s\n", direct.reason.c_str());
}

TEST(PathCheck, StagedMoveHasOneSegmentAStage)
{
  Arm arm;
  std::string e;
  // The neck would be dragged past its lower limit: it moves first.
  const auto path = k::stagedMove(k::MotionConfig(), arm.chain.limits(), k::Joints(0.0, 1.0, -2.0, 0.2),
                                  k::Joints(0.0, 1.0, -1.0, 0.3), "the move", false, &e);
  ASSERT_EQ(e, "");
  ASSERT_EQ(path.size(), 3u);
  EXPECT_EQ(path[0].name, "the move (neck first)");
  EXPECT_EQ(path[1].name, "the move (waist, shoulder and elbow)");
  EXPECT_EQ(path[2].name, "the move (neck)");
  // The arm stage drags the neck by the coupling; the last stage ends at the goal.
  EXPECT_NEAR(path[1].to[3] - path[1].from[3], -1.0083 * 1.0, 1e-9);
  EXPECT_TRUE(path[2].to.isApprox(k::Joints(0.0, 1.0, -1.0, 0.3)));
}
