// The collision model's speed (issue 30): distance queries per second for the whole
// robot against the workspace, the time of one link pair, and what the live check adds
// to each joint command in the bridge (ArmController::compose with and without the
// guard, p50 and p99), on random postures within the joint limits.
//   collision_bench [--urdf FILE] [--workspace FILE] [--postures N] [--runs N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "servosila_engineer/kinematics/arm_kinematics.h"
#include "servosila_engineer/kinematics/collision_guard.h"
#include "servosila_engineer/protocol/si_conversion.h"
#include "servosila_engineer/teleop/arm_controller.h"

using namespace servosila_engineer;
namespace k = kinematics;
using Clock = std::chrono::steady_clock;

namespace
{
double seconds(Clock::time_point a, Clock::time_point b)
{
  return std::chrono::duration<double>(b - a).count();
}

double percentile(std::vector<double> v, double p)
{
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

double median(std::vector<double> v)
{
  return percentile(std::move(v), 0.5);
}
}  // namespace

int main(int argc, char** argv)
{
  std::string urdf_path = std::string(SERVOSILA_SOURCE_DIR) + "/urdf/servosila_engineer.urdf";
  std::string ws_path = std::string(SERVOSILA_SOURCE_DIR) + "/config/workspace.yaml";
  int postures = 2000, runs = 5;
  for (int i = 1; i + 1 < argc; i += 2)
  {
    if (!std::strcmp(argv[i], "--urdf"))
      urdf_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--workspace"))
      ws_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--postures"))
      postures = std::max(10, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--runs"))
      runs = std::max(1, std::atoi(argv[i + 1]));
  }
  std::ifstream f(urdf_path);
  std::stringstream text;
  text << f.rdbuf();
  k::Workspace ws;
  std::string e = k::loadWorkspace(ws_path, &ws);
  k::CollisionModel model;
  if (e.empty())
    e = k::CollisionModel::create(text.str(), ws, {"waist"}, &model);
  k::ArmChain chain;
  if (e.empty())
    e = k::ArmChain::fromUrdf(text.str(), "base_link", "gripper_tool_frame", {"waist", "shoulder", "elbow", "neck"},
                              &chain);
  if (!e.empty())
  {
    std::fprintf(stderr, "collision_bench: %s\n", e.c_str());
    return 1;
  }
  std::printf("collision_bench: %zu bodies, %zu checked pairs (%s, %s)\n", model.bodies().size(), model.pairs().size(),
              urdf_path.c_str(), ws_path.c_str());

  // Random postures within the arm's limits (the flippers at 0).
  std::mt19937 rng(30);
  const char* names[4] = {"waist", "shoulder", "elbow", "neck"};
  std::vector<Eigen::VectorXd> qs;
  for (int i = 0; i < postures; ++i)
  {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.jointNames().size()));
    for (std::size_t j = 0; j < 4; ++j)
    {
      std::uniform_real_distribution<double> u(chain.limits()[j].lower, chain.limits()[j].upper);
      q[model.jointIndex(names[j])] = u(rng);
    }
    qs.push_back(q);
  }

  // 1. The whole robot against the workspace: every pair exact (no cutoff), and with
  //    the bridge's cutoff (the slowdown distance, 0.10 m: far pairs by bounding spheres).
  std::vector<Eigen::Isometry3d> poses;
  std::vector<k::Distance> d;
  std::vector<double> full_rate, cut_rate, pair_us;
  double sink = 0.0;
  for (int r = 0; r < runs; ++r)
  {
    auto t0 = Clock::now();
    for (const auto& q : qs)
    {
      model.poses(q, &poses);
      model.distances(poses, 1e9, &d);
      sink += d[0].distance;
    }
    auto t1 = Clock::now();
    for (const auto& q : qs)
    {
      model.poses(q, &poses);
      model.distances(poses, 0.10, &d);
      sink += d[0].distance;
    }
    auto t2 = Clock::now();
    full_rate.push_back(postures / seconds(t0, t1));
    cut_rate.push_back(postures / seconds(t1, t2));
    pair_us.push_back(1e6 * seconds(t0, t1) /
                      (static_cast<double>(postures) * static_cast<double>(model.pairs().size())));
  }
  std::printf("whole-robot distance queries: %.0f /s every pair exact, %.0f /s with the 0.10 m cutoff (median of %d)\n",
              median(full_rate), median(cut_rate), runs);
  std::printf("one link pair, exact: %.2f us (median of %d; poses included)\n", median(pair_us), runs);

  // 2. The bridge's added latency per joint command: compose() with the guard against
  //    compose() without, on the same postures and commands.
  const teleop::ArmConfig cfg = teleop::defaultArmConfig();
  teleop::ArmController plain(cfg), guarded(cfg);
  const k::CollisionGuard guard(model, k::GuardConfig(), {"waist", "shoulder", "elbow", "neck", "flippers"});
  guarded.setMotionGuard(
      [&guard](const std::array<teleop::GuardSample, teleop::kNumJoints>& s)
      {
        std::vector<k::GuardJoint> j(s.size());
        for (std::size_t i = 0; i < s.size(); ++i)
          j[i] = {s[i].position, s[i].velocity, s[i].age, s[i].interval};
        const k::GuardVerdict v = guard.check(j);
        return teleop::GuardResult{v.scale, v.reason};
      });
  const protocol::ControlPacket zero =
      protocol::makeDrivePacket(protocol::toDriveUnits(0, 0, protocol::SpeedScaling{}), protocol::DriveMapping{});
  std::vector<double> with_us, without_us;
  std::uniform_real_distribution<double> speed(-0.4, 0.4);
  double t = 0.0;
  int slowed = 0;
  for (const auto& q : qs)
  {
    t += 0.02;
    for (teleop::ArmController* a : {&plain, &guarded})
      for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
      {
        const auto& range = cfg.joints[j].range;
        const double rad = j < 4 ? q[model.jointIndex(names[j])] : 0.0;
        // Counts for the angle (the ranges are linear).
        const double counts = range.count_min + (rad * 180.0 / M_PI - range.deg_at_min) /
                                                    (range.deg_at_max - range.deg_at_min) *
                                                    (range.count_max - range.count_min);
        a->setPosition(static_cast<teleop::Joint>(j), counts, t - 0.05);
      }
    const double v[3] = {speed(rng), speed(rng), speed(rng)};
    for (teleop::ArmController* a : {&plain, &guarded})
    {
      a->setJointVelocity("shoulder", v[0], t);
      a->setJointVelocity("elbow", v[1], t);
      a->setJointVelocity("waist", v[2], t);
    }
    auto t0 = Clock::now();
    const protocol::ControlPacket p1 = plain.compose(zero, t);
    auto t1 = Clock::now();
    const protocol::ControlPacket p2 = guarded.compose(zero, t);
    auto t2 = Clock::now();
    sink += p1.axes[1] + p2.axes[1];
    slowed += guarded.status(zero, t).guard.scale < 1.0 ? 1 : 0;
    without_us.push_back(1e6 * seconds(t0, t1));
    with_us.push_back(1e6 * seconds(t1, t2));
  }
  std::vector<double> added(with_us.size());
  for (std::size_t i = 0; i < added.size(); ++i)
    added[i] = with_us[i] - without_us[i];
  std::printf(
      "a joint command's compose(): %.1f us without the guard, %.1f us with it (p50); added p50 %.1f us, "
      "p99 %.1f us, max %.1f us; %d of %d commands slowed or stopped\n",
      median(without_us), median(with_us), percentile(added, 0.5), percentile(added, 0.99), percentile(added, 1.0),
      slowed, postures);
  return sink == 12345.678 ? 2 : 0;
}
