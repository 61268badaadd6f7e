// The arm's kinematics (issue 22) on the package's own URDF: the chain and its errors,
// forward kinematics against KDL's and against numbers worked out by hand, the analytic
// inverse (round trips, branches and the seed, out of reach, joint limits, bad input)
// and the front camera's chain.
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/jntarray.hpp>

#include "servosila_engineer/kinematics/arm_kinematics.h"

namespace
{
using servosila_engineer::kinematics::approachPitch;
using servosila_engineer::kinematics::ArmChain;
using servosila_engineer::kinematics::ArmIk;
using servosila_engineer::kinematics::ArmTarget;
using servosila_engineer::kinematics::IkResult;
using servosila_engineer::kinematics::IkStatus;
using servosila_engineer::kinematics::ikStatusName;
using servosila_engineer::kinematics::toolOrientation;

constexpr double kPi = 3.14159265358979323846;
const std::vector<std::string> kJoints = {"waist", "shoulder", "elbow", "neck"};

const std::string& urdf()
{
  static const std::string text = []
  {
    std::ifstream f(SERVOSILA_ARM_URDF);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }();
  return text;
}

/// urdf() with one occurrence of `from` replaced (throws if it is not there, so that a
/// changed URDF cannot turn a test into a no-op).
std::string edited(const std::string& from, const std::string& to, std::string text = urdf())
{
  const auto at = text.find(from);
  if (at == std::string::npos)
  {
    throw std::runtime_error("'" + from + "' is not in the URDF");
  }
  return text.replace(at, from.size(), to);
}

ArmChain loadChain(const std::string& tip = "gripper_tool_frame", const std::string& text = urdf())
{
  ArmChain chain;
  const std::string why = ArmChain::fromUrdf(text, "base_link", tip, kJoints, &chain);
  if (!why.empty())
  {
    throw std::runtime_error(why);
  }
  return chain;
}

ArmIk makeIk(double margin, const ArmChain& chain = loadChain())
{
  ArmIk ik;
  const std::string why = ArmIk::create(chain, margin, &ik);
  if (!why.empty())
  {
    throw std::runtime_error(why);
  }
  return ik;
}

Eigen::VectorXd randomWithin(const ArmChain& chain, double margin, std::mt19937& rng)
{
  Eigen::VectorXd q(chain.size());
  for (std::size_t i = 0; i < chain.size(); ++i)
  {
    std::uniform_real_distribution<double> u(chain.limits()[i].lower + margin, chain.limits()[i].upper - margin);
    q[i] = u(rng);
  }
  return q;
}

Eigen::VectorXd vec4(double a, double b, double c, double d)
{
  Eigen::VectorXd q(4);
  q << a, b, c, d;
  return q;
}

ArmTarget targetOf(const ArmChain& chain, const Eigen::VectorXd& q)
{
  const Eigen::Isometry3d t = chain.forward(q);
  ArmTarget target;
  target.position = t.translation();
  target.pitch = approachPitch(t);
  return target;
}

Eigen::Isometry3d kdlForward(const ArmChain& chain, const Eigen::VectorXd& q)
{
  KDL::ChainFkSolverPos_recursive fk(chain.kdlChain());
  KDL::JntArray jq(q.size());
  jq.data = q;
  KDL::Frame f;
  EXPECT_GE(fk.JntToCart(jq, f), 0);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      t.linear()(r, c) = f.M(r, c);
    }
    t.translation()(r) = f.p(r);
  }
  return t;
}

/// The number in a reason such as "out of reach by 114.0 cm" (NaN if none).
double numberAfter(const std::string& text, const std::string& prefix)
{
  const auto at = text.find(prefix);
  if (at == std::string::npos)
  {
    return std::nan("");
  }
  return std::strtod(text.c_str() + at + prefix.size(), nullptr);
}

// --- ArmChain ------------------------------------------------------------------------

TEST(ArmChainTest, LoadsTheArmWithItsLimits)
{
  ArmChain chain;
  ASSERT_EQ(ArmChain::fromUrdf(urdf(), "base_link", "gripper_tool_frame", kJoints, &chain), "");
  EXPECT_EQ(chain.size(), 4u);
  EXPECT_EQ(chain.jointNames(), kJoints);
  EXPECT_EQ(chain.base(), "base_link");
  EXPECT_EQ(chain.tip(), "gripper_tool_frame");
  EXPECT_EQ(chain.kdlChain().getNrOfJoints(), 4u);
  const double lower[4] = {-3.7385, -0.2862, -3.7856, 0.0}, upper[4] = {2.3963, 1.9931, 0.0, 3.2952};
  ASSERT_EQ(chain.limits().size(), 4u);
  for (int i = 0; i < 4; ++i)
  {
    EXPECT_DOUBLE_EQ(chain.limits()[i].lower, lower[i]) << kJoints[i];
    EXPECT_DOUBLE_EQ(chain.limits()[i].upper, upper[i]) << kJoints[i];
  }
}

TEST(ArmChainTest, RefusesUnparsableXmlAndLeavesTheOutputAlone)
{
  ArmChain chain = loadChain();
  for (const std::string& text :
       {std::string("<robot name=\"x\"><link name=\"a\"></robot"), std::string("not XML at all"),
        std::string("<robot name=\"x\"><joint name=\"j\" type=\"revolute\"/></robot>")})
  {
    const std::string why = ArmChain::fromUrdf(text, "base_link", "gripper_tool_frame", kJoints, &chain);
    EXPECT_NE(why.find("the URDF does not parse"), std::string::npos) << why;
  }
  EXPECT_EQ(ArmChain::fromUrdf("  \n", "base_link", "gripper_tool_frame", kJoints, &chain), "the URDF is empty");
  EXPECT_EQ(chain.size(), 4u);  // untouched by the failures
  EXPECT_EQ(chain.tip(), "gripper_tool_frame");
}

TEST(ArmChainTest, RefusesMissingLinks)
{
  ArmChain chain;
  EXPECT_EQ(ArmChain::fromUrdf(urdf(), "base_link", "no_such_link", kJoints, &chain),
            "no link 'no_such_link' in the URDF");
  EXPECT_EQ(ArmChain::fromUrdf(urdf(), "nowhere", "gripper_tool_frame", kJoints, &chain),
            "no link 'nowhere' in the URDF");
  // A chain that would go up the tree.
  EXPECT_EQ(ArmChain::fromUrdf(urdf(), "gripper_tool_frame", "base_link", kJoints, &chain),
            "link 'base_link' is not below 'gripper_tool_frame' in the URDF");
  EXPECT_EQ(chain.size(), 0u);
}

TEST(ArmChainTest, RefusesWrongJoints)
{
  ArmChain chain;
  EXPECT_EQ(ArmChain::fromUrdf(urdf(), "base_link", "gripper_tool_frame", {"waist", "shoulder", "elbow"}, &chain),
            "the chain base_link -> gripper_tool_frame has joints waist, shoulder, elbow, neck; expected waist, "
            "shoulder, elbow (not expected neck)");
  EXPECT_EQ(ArmChain::fromUrdf(urdf(), "base_link", "forearm_link", kJoints, &chain),
            "the chain base_link -> forearm_link has joints waist, shoulder, elbow; expected waist, shoulder, elbow, "
            "neck (missing neck)");
  EXPECT_EQ(
      ArmChain::fromUrdf(urdf(), "base_link", "gripper_tool_frame", {"shoulder", "waist", "elbow", "neck"}, &chain),
      "the chain base_link -> gripper_tool_frame has joints waist, shoulder, elbow, neck; expected shoulder, "
      "waist, elbow, neck (in another order)");
  const std::string renamed = edited("<joint name=\"neck\"", "<joint name=\"wrist\"");
  EXPECT_EQ(ArmChain::fromUrdf(renamed, "base_link", "gripper_tool_frame", kJoints, &chain),
            "the chain base_link -> gripper_tool_frame has joints waist, shoulder, elbow, wrist; expected waist, "
            "shoulder, elbow, neck (missing neck; not expected wrist)");
  EXPECT_EQ(chain.size(), 0u);
}

TEST(ArmChainTest, RefusesJointsThatAreNotRevoluteWithLimits)
{
  ArmChain chain;
  const std::string continuous =
      edited("<joint name=\"neck\" type=\"revolute\">", "<joint name=\"neck\" type=\"continuous\">");
  EXPECT_EQ(ArmChain::fromUrdf(continuous, "base_link", "gripper_tool_frame", kJoints, &chain),
            "joint 'neck' is continuous: it needs limits");
  const std::string prismatic =
      edited("<joint name=\"elbow\" type=\"revolute\">", "<joint name=\"elbow\" type=\"prismatic\">");
  EXPECT_EQ(ArmChain::fromUrdf(prismatic, "base_link", "gripper_tool_frame", kJoints, &chain),
            "joint 'elbow' is prismatic: only revolute joints are supported");
  const std::string empty_range =
      edited("<limit lower=\"-0.2862\" upper=\"1.9931\"", "<limit lower=\"0.5\" upper=\"0.5\"");
  EXPECT_NE(ArmChain::fromUrdf(empty_range, "base_link", "gripper_tool_frame", kJoints, &chain)
                .find("joint 'shoulder' has an empty or invalid range"),
            std::string::npos);
  EXPECT_EQ(chain.size(), 0u);
}

TEST(ArmChainTest, ForwardMatchesKdl)
{
  const ArmChain chain = loadChain();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> any(-2 * kPi, 2 * kPi);  // in and out of the limits
  for (int n = 0; n < 500; ++n)
  {
    const Eigen::VectorXd q = vec4(any(rng), any(rng), any(rng), any(rng));
    const Eigen::Isometry3d ours = chain.forward(q), kdl = kdlForward(chain, q);
    ASSERT_LT((ours.translation() - kdl.translation()).norm(), 1e-12) << q.transpose();
    ASSERT_LT((ours.linear() - kdl.linear()).norm(), 1e-12) << q.transpose();
  }
}

TEST(ArmChainTest, ForwardAtZeroIsTheHandComputedPose)
{
  // On paper, at q = 0 (every rotation the identity, the neck's rpy 0 1.5708 0 taken as
  // a quarter turn about y, which maps the head's x to -z and its z to +x):
  //   waist axis  (-0.10, 0, 0.095)              base -> waist
  //   shoulder    (-0.10, 0, 0.175)              + (0, 0, 0.08)
  //   elbow       ( 0.30, 0, 0.175)              + (0.40, 0, 0)
  //   neck        ( 0.65, 0, 0.175)              + (0.35, 0, 0)
  //   gripper     ( 0.65 - 0.05, 0, 0.175 - 0.12) = (0.60, 0, 0.055): the head's
  //               (0.12, 0, -0.05) is 0.12 down (head x = -z) and 0.05 back (head z = +x)
  //   tool        (0.60, 0, 0.055 - 0.09) = (0.60, 0, -0.035): 0.09 more along head x
  // and the tool's x axis (the approach) points straight down: pitch -pi/2. 1.5708 is
  // pi/2 + 3.7e-6, so these hold to about 1e-6.
  const ArmChain chain = loadChain();
  const Eigen::Isometry3d t = chain.forward(Eigen::VectorXd::Zero(4));
  EXPECT_NEAR(t.translation().x(), 0.60, 1e-5);
  EXPECT_NEAR(t.translation().y(), 0.0, 1e-12);
  EXPECT_NEAR(t.translation().z(), -0.035, 1e-5);
  EXPECT_LT((t.linear().col(0) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-5);
  EXPECT_LT((t.linear().col(2) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-5);
  EXPECT_NEAR(approachPitch(t), -kPi / 2, 1e-5);
  // Shoulder up a quarter turn: the arm points straight up from the shoulder, the neck
  // axis at (-0.10, 0, 0.925); the head turned with it points forward, the tool's
  // (-0.05, -0.21) from the neck (in x, z) turned a quarter to (0.21, -0.05): the tool at
  // (0.11, 0, 0.875), level.
  const Eigen::Isometry3d up = chain.forward(vec4(0, kPi / 2, 0, 0));
  EXPECT_LT((up.translation() - Eigen::Vector3d(0.11, 0, 0.875)).norm(), 1e-5) << up.translation().transpose();
  EXPECT_NEAR(approachPitch(up), 0.0, 1e-5);
  // The waist a quarter turn: the tool at (-0.10, 0.70, -0.035).
  const Eigen::Isometry3d left = chain.forward(vec4(kPi / 2, 0, 0, 0));
  EXPECT_LT((left.translation() - Eigen::Vector3d(-0.10, 0.70, -0.035)).norm(), 1e-5) << left.translation().transpose();
}

TEST(ArmChainTest, ForwardRefusesTheWrongNumberOfAngles)
{
  const ArmChain chain = loadChain();
  EXPECT_THROW(chain.forward(Eigen::VectorXd::Zero(3)), std::invalid_argument);
}

TEST(ArmChainTest, WithinLimits)
{
  const ArmChain chain = loadChain();
  const Eigen::VectorXd lower = vec4(-3.7385, -0.2862, -3.7856, 0.0);
  EXPECT_TRUE(chain.withinLimits(lower, 0.0));
  EXPECT_FALSE(chain.withinLimits(lower, 0.01));
  EXPECT_TRUE(chain.withinLimits(vec4(-0.5, 0.8, -1.5, 1.5), 0.2));
  EXPECT_FALSE(chain.withinLimits(vec4(-0.5, 0.8, 0.1, 1.5), 0.0));
  EXPECT_FALSE(chain.withinLimits(vec4(-0.5, 0.8, std::nan(""), 1.5), 0.0));
  EXPECT_FALSE(chain.withinLimits(Eigen::VectorXd::Zero(3), 0.0));
}

TEST(ArmChainTest, ForwardIsSafeFromManyThreads)
{
  const ArmChain chain = loadChain();
  std::mt19937 rng(2);
  std::vector<Eigen::VectorXd> qs;
  std::vector<Eigen::Isometry3d> expected;
  for (int n = 0; n < 2000; ++n)
  {
    qs.push_back(randomWithin(chain, 0.0, rng));
    expected.push_back(chain.forward(qs.back()));
  }
  std::atomic<int> mismatches{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
  {
    threads.emplace_back(
        [&, t]
        {
          for (int round = 0; round < 20; ++round)
          {
            for (std::size_t n = 0; n < qs.size(); ++n)
            {
              const std::size_t k = (n * 7 + t * 131 + round) % qs.size();  // interleaved differently
              if (!chain.forward(qs[k]).isApprox(expected[k], 0.0))
              {
                ++mismatches;
              }
            }
          }
        });
  }
  for (auto& th : threads)
  {
    th.join();
  }
  EXPECT_EQ(mismatches.load(), 0);
}

TEST(ArmChainTest, TheFrontCameraChainWorksWithTheSameJoints)
{
  ArmChain camera;
  ASSERT_EQ(ArmChain::fromUrdf(urdf(), "base_link", "front_zoom_optical_frame", kJoints, &camera), "");
  const ArmChain tool = loadChain();
  // At q = 0: front_zoom_link is (0.12, 0, 0.02) in the head: 0.12 down and 0.02
  // forward of the neck (0.65, 0, 0.175), so (0.67, 0, 0.055); the optical z axis (the
  // view) is the head's x: straight down.
  const Eigen::Isometry3d t0 = camera.forward(Eigen::VectorXd::Zero(4));
  EXPECT_LT((t0.translation() - Eigen::Vector3d(0.67, 0, 0.055)).norm(), 1e-5) << t0.translation().transpose();
  EXPECT_LT((t0.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-5);
  // Both hang off head_link: the tool -> camera transform is the same at every q, and
  // the camera chain agrees with KDL's.
  const Eigen::Isometry3d tool_to_camera = tool.forward(Eigen::VectorXd::Zero(4)).inverse() * t0;
  std::mt19937 rng(3);
  for (int n = 0; n < 200; ++n)
  {
    const Eigen::VectorXd q = randomWithin(camera, 0.0, rng);
    const Eigen::Isometry3d t = camera.forward(q);
    const Eigen::Isometry3d via_tool = tool.forward(q) * tool_to_camera;
    ASSERT_LT((t.translation() - via_tool.translation()).norm(), 1e-12);
    ASSERT_LT((t.linear() - via_tool.linear()).norm(), 1e-12);
    const Eigen::Isometry3d kdl = kdlForward(camera, q);
    ASSERT_LT((t.translation() - kdl.translation()).norm(), 1e-12);
    ASSERT_LT((t.linear() - kdl.linear()).norm(), 1e-12);
  }
  // Not an arm for the inverse: its x axis leaves the arm's plane.
  ArmIk ik;
  EXPECT_NE(ArmIk::create(camera, 0.0, &ik).find("approach (x) axis"), std::string::npos);
}

// --- the conventions ------------------------------------------------------------------

TEST(ConventionsTest, ApproachPitchAndToolOrientation)
{
  for (double az : {-2.0, 0.0, 0.7, 3.0})
  {
    for (double pitch : {-kPi / 2, -1.0, 0.0, 0.4, kPi / 2})
    {
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.linear() = toolOrientation(az, pitch).toRotationMatrix();
      EXPECT_NEAR(approachPitch(t), pitch, 1e-7) << az << " " << pitch;
      const Eigen::Vector3d x(std::cos(pitch) * std::cos(az), std::cos(pitch) * std::sin(az), std::sin(pitch));
      EXPECT_LT((t.linear().col(0) - x).norm(), 1e-12);
    }
  }
  // The arm's tool carries exactly such orientations: at waist w, the tool's direction in
  // the arm's plane is -1.5708 + shoulder + elbow + neck.
  const ArmChain chain = loadChain();
  std::mt19937 rng(4);
  for (int n = 0; n < 100; ++n)
  {
    const Eigen::VectorXd q = randomWithin(chain, 0.0, rng);
    const Eigen::Matrix3d expected = toolOrientation(q[0], -1.5708 + q[1] + q[2] + q[3]).toRotationMatrix();
    ASSERT_LT((chain.forward(q).linear() - expected).norm(), 1e-12) << q.transpose();
  }
  EXPECT_STREQ(ikStatusName(IkStatus::kSolved), "solved");
  EXPECT_STREQ(ikStatusName(IkStatus::kOutOfReach), "out_of_reach");
  EXPECT_STREQ(ikStatusName(IkStatus::kJointLimit), "joint_limit");
  EXPECT_STREQ(ikStatusName(IkStatus::kBadTarget), "bad_target");
}

// --- ArmIk::create ---------------------------------------------------------------------

TEST(ArmIkTest, CreateRefusesOtherStructuresAndBadMargins)
{
  ArmIk ik;
  // The elbow about x: not parallel to the shoulder.
  const ArmChain bent =
      loadChain("gripper_tool_frame", edited("<origin xyz=\"0.40 0 0\"/>\n    <axis xyz=\"0 -1 0\"/>",
                                             "<origin xyz=\"0.40 0 0\"/>\n    <axis xyz=\"1 0 0\"/>"));
  EXPECT_EQ(ArmIk::create(bent, 0.0, &ik), "joint 'elbow' does not turn about an axis parallel to 'shoulder''s");
  // The waist about y.
  const ArmChain tilted = loadChain("gripper_tool_frame", edited("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 1 0\"/>"));
  EXPECT_EQ(ArmIk::create(tilted, 0.0, &ik), "the first joint 'waist' does not turn about the base's z axis");
  // The shoulder about z, parallel to the waist.
  const ArmChain flat =
      loadChain("gripper_tool_frame", edited("<origin xyz=\"0 0 0.08\"/>\n    <axis xyz=\"0 -1 0\"/>",
                                             "<origin xyz=\"0 0 0.08\"/>\n    <axis xyz=\"0 0 1\"/>"));
  EXPECT_EQ(ArmIk::create(flat, 0.0, &ik), "joint 'shoulder' does not turn about an axis perpendicular to 'waist''s");
  // Three joints.
  ArmChain three;
  ASSERT_EQ(ArmChain::fromUrdf(urdf(), "base_link", "forearm_link", {"waist", "shoulder", "elbow"}, &three), "");
  EXPECT_NE(ArmIk::create(three, 0.0, &ik).find("has 3"), std::string::npos);
  // Margins.
  const ArmChain chain = loadChain();
  EXPECT_NE(ArmIk::create(chain, -0.1, &ik).find("margin must be finite and >= 0"), std::string::npos);
  EXPECT_NE(ArmIk::create(chain, std::nan(""), &ik).find("margin must be finite and >= 0"), std::string::npos);
  EXPECT_NE(ArmIk::create(chain, 1.2, &ik).find("joint 'shoulder' (-0.2862 .. 1.9931 rad) has no range left"),
            std::string::npos);
  EXPECT_EQ(ik.chain().size(), 0u);  // every refusal left it alone
  EXPECT_EQ(ArmIk::create(chain, 0.05, &ik), "");
  EXPECT_EQ(ik.limitMargin(), 0.05);
  EXPECT_EQ(ik.chain().size(), 4u);
}

// --- ArmIk::solve ----------------------------------------------------------------------

void expectRoundTrips(const ArmIk& ik, double margin, int count, unsigned seed)
{
  const ArmChain& chain = ik.chain();
  std::mt19937 rng(seed);
  int solved = 0;
  for (int n = 0; n < count; ++n)
  {
    const Eigen::VectorXd q = randomWithin(chain, margin, rng);
    const ArmTarget target = targetOf(chain, q);
    const IkResult r = ik.solve(target, randomWithin(chain, margin, rng));
    ASSERT_EQ(r.status, IkStatus::kSolved) << "q " << q.transpose() << ": " << r.reason;
    ASSERT_TRUE(chain.withinLimits(r.q, margin)) << r.q.transpose();
    const Eigen::Isometry3d t = chain.forward(r.q);
    ASSERT_LT((t.translation() - target.position).norm(), 1e-6) << q.transpose();
    ASSERT_LT(std::abs(approachPitch(t) - target.pitch), 1e-6) << q.transpose();
    ASSERT_LT(r.position_error, 1e-6);
    ASSERT_LT(r.pitch_error, 1e-6);
    ASSERT_TRUE(r.reason.empty());
    ++solved;
  }
  EXPECT_EQ(solved, count);
}

TEST(ArmIkTest, RoundTripsWithinTheLimits)
{
  expectRoundTrips(makeIk(0.0), 0.0, 2000, 5);
  expectRoundTrips(makeIk(0.05), 0.05, 2000, 6);
}

TEST(ArmIkTest, SolveIsSafeFromManyThreads)
{
  const ArmIk ik = makeIk(0.0);
  std::mt19937 rng(11);
  std::vector<ArmTarget> targets;
  std::vector<Eigen::VectorXd> expected;
  const Eigen::VectorXd seed = vec4(-0.67, 0.85, -1.89, 1.65);
  for (int n = 0; n < 500; ++n)
  {
    targets.push_back(targetOf(ik.chain(), randomWithin(ik.chain(), 0.0, rng)));
    if (n % 5 == 0)
    {
      targets.back().position.x() += 1.0;  // some out of reach: the fallback too
    }
    expected.push_back(ik.solve(targets.back(), seed).q);
  }
  std::atomic<int> mismatches{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
  {
    threads.emplace_back(
        [&, t]
        {
          for (std::size_t n = 0; n < targets.size(); ++n)
          {
            const std::size_t k = (n * 3 + t * 97) % targets.size();
            if (ik.solve(targets[k], seed).q != expected[k])
            {
              ++mismatches;
            }
          }
        });
  }
  for (auto& th : threads)
  {
    th.join();
  }
  EXPECT_EQ(mismatches.load(), 0);
}

TEST(ArmIkTest, RoundTripsWithALateralOffset)
{
  // The shoulder 5 cm to the left of the waist axis: the arm's plane no longer holds it.
  const ArmChain offset =
      loadChain("gripper_tool_frame", edited("<origin xyz=\"0 0 0.08\"/>", "<origin xyz=\"0 0.05 0.08\"/>"));
  const ArmIk ik = makeIk(0.0, offset);
  expectRoundTrips(ik, 0.0, 1000, 7);
  // On the waist axis the plane passes 5 cm beside the target, whatever the waist.
  ArmTarget on_axis;
  on_axis.position = Eigen::Vector3d(-0.10, 0.0, 0.3);
  on_axis.pitch = -kPi / 2;
  const IkResult r = ik.solve(on_axis, vec4(0, 0.8, -1.5, 1.5));
  EXPECT_EQ(r.status, IkStatus::kOutOfReach);
  EXPECT_EQ(r.reason, "too close by 5.0 cm");
  EXPECT_TRUE(offset.withinLimits(r.q, 0.0));
  // Never nearer than the 5 cm beside it; more where the limits keep the arm from the
  // posture that would be (the elbow or the shoulder, here).
  EXPECT_GE(r.position_error, 0.05 - 1e-9);
  EXPECT_LT(r.position_error, 0.15);
}

/// Every distinct solution the solver gives for the target from a grid of seeds.
std::vector<Eigen::VectorXd> solutionsFromSeeds(const ArmIk& ik, const ArmTarget& target)
{
  std::vector<Eigen::VectorXd> found;
  for (double w = -3.7; w <= 2.4; w += 0.5)
  {
    for (double s : {-0.2, 0.5, 1.2, 1.9})
    {
      for (double e : {-3.7, -2.5, -1.2, -0.1})
      {
        for (double n : {0.1, 1.6, 3.2})
        {
          const IkResult r = ik.solve(target, vec4(w, s, e, n));
          EXPECT_EQ(r.status, IkStatus::kSolved);
          bool known = false;
          for (const auto& f : found)
          {
            known = known || (f - r.q).norm() < 1e-6;
          }
          if (!known)
          {
            found.push_back(r.q);
          }
        }
      }
    }
  }
  return found;
}

TEST(ArmIkTest, TheSeedPicksTheNearestSolution)
{
  // A target with several solutions within the limits (the elbow's range, 0 .. -3.79,
  // leaves few elbow-up ones; the waist's branches and the tool pointing back give more).
  const ArmIk ik = makeIk(0.0);
  std::mt19937 pick(10);
  Eigen::VectorXd q_a;
  ArmTarget target;
  std::vector<Eigen::VectorXd> found;
  for (int tries = 0; tries < 200 && found.size() < 3; ++tries)
  {
    q_a = randomWithin(ik.chain(), 0.0, pick);
    target = targetOf(ik.chain(), q_a);
    found = solutionsFromSeeds(ik, target);
  }
  ASSERT_GE(found.size(), 3u);
  bool has_a = false;
  for (const auto& f : found)
  {
    has_a = has_a || (f - q_a).norm() < 1e-6;
    // Seeded at (or next to) a solution, the solver returns that one.
    const IkResult r = ik.solve(target, f + vec4(0.01, -0.01, 0.01, -0.01));
    ASSERT_EQ(r.status, IkStatus::kSolved);
    EXPECT_LT((r.q - f).norm(), 1e-6) << f.transpose() << " gave " << r.q.transpose();
  }
  EXPECT_TRUE(has_a);
  // From any seed: the nearest of them.
  std::mt19937 rng(8);
  for (int n = 0; n < 300; ++n)
  {
    const Eigen::VectorXd seed = randomWithin(ik.chain(), 0.0, rng);
    std::size_t nearest = 0;
    for (std::size_t k = 1; k < found.size(); ++k)
    {
      if ((found[k] - seed).norm() < (found[nearest] - seed).norm())
      {
        nearest = k;
      }
    }
    const IkResult r = ik.solve(target, seed);
    ASSERT_EQ(r.status, IkStatus::kSolved);
    ASSERT_LT((r.q - found[nearest]).norm(), 1e-6) << "seed " << seed.transpose();
  }
}

TEST(ArmIkTest, BothWaistBranches)
{
  // A target with one solution facing it and one reaching over backwards (the waist
  // half a turn apart): found among random postures, then each must come back from a
  // seed near it.
  const ArmIk ik = makeIk(0.0);
  std::mt19937 rng(9);
  for (int n = 0; n < 3000; ++n)
  {
    const Eigen::VectorXd q = randomWithin(ik.chain(), 0.0, rng);
    const ArmTarget target = targetOf(ik.chain(), q);
    Eigen::VectorXd flipped = q;
    flipped[0] = q[0] + (q[0] > -0.67 ? -kPi : kPi);
    const IkResult r = ik.solve(target, flipped);
    ASSERT_EQ(r.status, IkStatus::kSolved);
    if (std::abs(std::abs(r.q[0] - q[0]) - kPi) > 0.5)
    {
      continue;  // no solution with the waist turned round
    }
    // The other branch is in the plane turned by about pi (exactly pi without a lateral
    // offset): its forward coordinate has the other sign.
    EXPECT_NEAR(std::abs(r.q[0] - q[0]), kPi, 1e-9);
    const IkResult back = ik.solve(target, q);
    ASSERT_EQ(back.status, IkStatus::kSolved);
    EXPECT_LT(std::abs(back.q[0] - q[0]), 1e-9);
    EXPECT_LT((ik.chain().forward(r.q).translation() - target.position).norm(), 1e-6);
    return;
  }
  FAIL() << "no target with both waist branches within the limits";
}

TEST(ArmIkTest, AFarTargetIsOutOfReach)
{
  // (2.0, 0, 0.2), pitch 0: 2.1 m in front of the waist axis. Level, the tool is
  // (0.21, -0.05) from the neck axis (the head down at neck 0, turned a quarter), so the
  // neck axis would be at (1.89, 0.25) in the arm's plane, 1.8915 m from the shoulder
  // (0, 0.175): beyond the 0.75 m reach by 114.1 cm. Reaching over backwards (the plane
  // turned round, the tool pointing back along it: (-0.21, 0.05) from the neck) puts
  // the neck at (-1.89, 0.15), 1.8902 m away: by 114.0 cm, the nearest.
  const ArmIk ik = makeIk(0.0);
  ArmTarget far;
  far.position = Eigen::Vector3d(2.0, 0.0, 0.2);
  far.pitch = 0.0;
  const IkResult r = ik.solve(far, vec4(0.0, 0.5, -1.0, 1.5));
  EXPECT_EQ(r.status, IkStatus::kOutOfReach);
  EXPECT_EQ(r.reason, "out of reach by 114.0 cm");
  ASSERT_EQ(r.q.size(), 4);
  EXPECT_TRUE(ik.chain().withinLimits(r.q, 0.0)) << r.q.transpose();
  // The nearest posture within the limits faces the target, stretched out: about as far
  // as the forward figure (less a little where the pitch gives way).
  EXPECT_GT(r.position_error, 1.10);
  EXPECT_LT(r.position_error, 1.1415 + 1e-4);
  const Eigen::Isometry3d t = ik.chain().forward(r.q);
  EXPECT_NEAR((t.translation() - far.position).norm(), r.position_error, 1e-12);
  EXPECT_NEAR(std::abs(approachPitch(t) - far.pitch), r.pitch_error, 1e-12);
  EXPECT_LT(r.pitch_error, 0.3);
  EXPECT_NEAR(r.q[2], 0.0, 1e-3);  // the elbow straight
  // Not far by much: 3 cm beyond the forward reach along x.
  ArmTarget near_miss = far;
  near_miss.position.x() = 0.86 + 0.03;  // see the joint limit test: 0.86 is at the edge
  near_miss.position.z() = 0.125;
  const IkResult m = ik.solve(near_miss, vec4(0.0, 0.5, -1.0, 1.5));
  EXPECT_EQ(m.status, IkStatus::kOutOfReach);
  EXPECT_NEAR(numberAfter(m.reason, "out of reach by "), 3.0, 0.05) << m.reason;
}

TEST(ArmIkTest, ATargetOnlyOutsideTheLimitsIsAJointLimit)
{
  // (0.8599, 0, 0.125), pitch 0: the neck axis at (0.7499, 0.175) in the plane, level
  // with the shoulder and 0.7499 m from it: the elbow at +-acos((0.7499^2 - 0.40^2 -
  // 0.35^2) / (2 0.40 0.35)) = +-0.0327 rad. -0.0327 is within 0 .. -3.79; with a margin
  // of 0.05 neither is. The other branches are out of reach (reaching over backwards
  // puts the neck 0.7565 m away).
  ArmTarget edge;
  edge.position = Eigen::Vector3d(0.8599, 0.0, 0.125);
  edge.pitch = 0.0;
  const IkResult free = makeIk(0.0).solve(edge, vec4(0.0, 0.5, -1.0, 1.5));
  ASSERT_EQ(free.status, IkStatus::kSolved) << free.reason;
  EXPECT_NEAR(free.q[2], -0.0327, 1e-3);

  const ArmIk ik = makeIk(0.05);
  const IkResult r = ik.solve(edge, vec4(0.0, 0.5, -1.0, 1.5));
  EXPECT_EQ(r.status, IkStatus::kJointLimit);
  EXPECT_EQ(r.reason, "elbow would be at -0.03 rad, beyond its limit -0.05 rad (with a margin of 0.05 rad)");
  ASSERT_EQ(r.q.size(), 4);
  EXPECT_TRUE(ik.chain().withinLimits(r.q, 0.05)) << r.q.transpose();
  EXPECT_NEAR(r.q[2], -0.05, 1e-6);  // the elbow at its (shrunk) limit
  EXPECT_LT(r.position_error, 1e-3);
  EXPECT_LT(r.pitch_error, 1e-2);
  EXPECT_GT(r.position_error + r.pitch_error, 1e-7);
}

TEST(ArmIkTest, BadTargets)
{
  const ArmIk ik = makeIk(0.0);
  const Eigen::VectorXd seed = vec4(0.0, 0.5, -1.0, 1.5);
  ArmTarget ok;
  ok.position = Eigen::Vector3d(0.5, 0.1, 0.2);
  ok.pitch = -1.0;
  ASSERT_EQ(ik.solve(ok, seed).status, IkStatus::kSolved);

  ArmTarget bad = ok;
  bad.position.y() = std::nan("");
  IkResult r = ik.solve(bad, seed);
  EXPECT_EQ(r.status, IkStatus::kBadTarget);
  EXPECT_EQ(r.q.size(), 0);
  EXPECT_EQ(r.reason, "the target is not finite");
  bad = ok;
  bad.pitch = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ik.solve(bad, seed).status, IkStatus::kBadTarget);
  bad = ok;
  bad.pitch = 2.0;
  r = ik.solve(bad, seed);
  EXPECT_EQ(r.status, IkStatus::kBadTarget);
  EXPECT_NE(r.reason.find("outside -pi/2 .. pi/2"), std::string::npos);
  r = ik.solve(ok, Eigen::VectorXd::Zero(3));
  EXPECT_EQ(r.status, IkStatus::kBadTarget);
  EXPECT_EQ(r.reason, "the seed has 3 joint angles; the arm has 4");
  EXPECT_EQ(ik.solve(ok, vec4(0, std::nan(""), 0, 0)).status, IkStatus::kBadTarget);
  const ArmIk none;
  EXPECT_EQ(none.solve(ok, seed).status, IkStatus::kBadTarget);
}

TEST(ArmIkTest, StraightDownAndUp)
{
  // Top grasps (pitch -pi/2) where the two in-plane directions coincide, and straight up.
  const ArmIk ik = makeIk(0.0);
  for (double pitch : {-kPi / 2, kPi / 2})
  {
    ArmTarget t;
    t.position = pitch < 0 ? Eigen::Vector3d(0.45, -0.2, 0.05) : Eigen::Vector3d(0.1, 0.3, 0.8);
    t.pitch = pitch;
    const IkResult r = ik.solve(t, vec4(0.0, 0.5, -1.0, 1.5));
    ASSERT_EQ(r.status, IkStatus::kSolved) << r.reason;
    const Eigen::Isometry3d fk = ik.chain().forward(r.q);
    EXPECT_LT((fk.translation() - t.position).norm(), 1e-6);
    EXPECT_LT(std::abs(approachPitch(fk) - pitch), 1e-6);
  }
}

}  // namespace
