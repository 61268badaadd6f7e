// The inverse kinematics benchmark (issue 22): our analytic ArmIk against KDL's numeric
// solvers on the arm of urdf/servosila_engineer.urdf (base_link -> gripper_tool_frame).
//
//   ik_bench [--urdf FILE] [--n 10000] [--seed 22]
//
// Targets: N joint vectors drawn uniformly within the joint limits (std::mt19937 with
// the printed seed), each taken through forward kinematics; so every target is reachable
// within the limits. Every solver starts from the same seed posture, the middle of the
// limits. Ours is asked the position and the approach pitch; KDL's are asked the full
// 6-D frame of that forward kinematics (they take nothing less), which is consistent
// and reachable. A solve counts as solved when the solver reports success AND our
// forward kinematics of its answer is within 1e-4 m of the target position and 1e-3 rad
// of its approach pitch AND the answer is within the joint limits. Each call is timed
// with std::chrono::steady_clock; the solvers take turns on each target.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>
#include <kdl/jntarray.hpp>

#include "servosila_engineer/kinematics/arm_kinematics.h"

namespace
{
using Clock = std::chrono::steady_clock;
using servosila_engineer::kinematics::approachPitch;
using servosila_engineer::kinematics::ArmChain;
using servosila_engineer::kinematics::ArmIk;
using servosila_engineer::kinematics::ArmTarget;
using servosila_engineer::kinematics::IkResult;
using servosila_engineer::kinematics::IkStatus;

constexpr double kTwoPi = 6.28318530717958647692;
constexpr double kPositionTolerance = 1e-4;  // m
constexpr double kPitchTolerance = 1e-3;     // rad

struct Solver
{
  std::string name;
  /// Solves for target i into q; true if the solver reports success.
  std::function<bool(const ArmTarget&, const KDL::Frame&, Eigen::VectorXd*)> solve;
  int reported = 0, solved = 0, outside = 0, outside_wrappable = 0;
  double max_position_error = 0.0, max_pitch_error = 0.0;
  std::vector<double> micros;
};

KDL::Frame toKdl(const Eigen::Isometry3d& t)
{
  const Eigen::Matrix3d& r = t.linear();
  return KDL::Frame(KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)),
                    KDL::Vector(t.translation().x(), t.translation().y(), t.translation().z()));
}

/// q wrapped joint by joint by 2 pi into the limits, if it can be.
bool wrapInto(const ArmChain& chain, Eigen::VectorXd q)
{
  for (int i = 0; i < q.size(); ++i)
  {
    const auto& l = chain.limits()[i];
    q[i] -= kTwoPi * std::floor((q[i] - l.lower) / kTwoPi);
  }
  return chain.withinLimits(q, 0.0);
}

std::string readFile(const std::string& path)
{
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

double percentile(std::vector<double> v, double p)
{
  if (v.empty())
  {
    return 0.0;
  }
  std::sort(v.begin(), v.end());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(p * v.size())) - 1);
  return v[k];
}
}  // namespace

int main(int argc, char** argv)
{
  std::string urdf_path = SERVOSILA_SOURCE_DIR "/urdf/servosila_engineer.urdf";
  int n = 10000;
  unsigned seed = 22;
  for (int i = 1; i + 1 < argc; i += 2)
  {
    const std::string a = argv[i];
    if (a == "--urdf")
    {
      urdf_path = argv[i + 1];
    }
    else if (a == "--n")
    {
      n = std::max(1, std::atoi(argv[i + 1]));
    }
    else if (a == "--seed")
    {
      seed = static_cast<unsigned>(std::strtoul(argv[i + 1], nullptr, 10));
    }
    else
    {
      std::fprintf(stderr, "usage: ik_bench [--urdf FILE] [--n 10000] [--seed 22]\n");
      return 2;
    }
  }
  const std::string xml = readFile(urdf_path);
  ArmChain chain;
  std::string why =
      ArmChain::fromUrdf(xml, "base_link", "gripper_tool_frame", {"waist", "shoulder", "elbow", "neck"}, &chain);
  ArmIk ik;
  if (why.empty())
  {
    why = ArmIk::create(chain, 0.0, &ik);
  }
  if (!why.empty())
  {
    std::fprintf(stderr, "ik_bench: %s: %s\n", urdf_path.c_str(), why.c_str());
    return 1;
  }

  const unsigned nj = chain.size();
  KDL::JntArray q_min(nj), q_max(nj), q_mid(nj);
  Eigen::VectorXd mid(nj);
  for (unsigned i = 0; i < nj; ++i)
  {
    q_min(i) = chain.limits()[i].lower;
    q_max(i) = chain.limits()[i].upper;
    mid[i] = q_mid(i) = 0.5 * (q_min(i) + q_max(i));
  }
  const KDL::Chain& kdl = chain.kdlChain();
  constexpr unsigned kNrMaxIter = 100;
  constexpr double kNrEps = 1e-5;
  KDL::ChainFkSolverPos_recursive fk(kdl);
  KDL::ChainIkSolverVel_pinv vel(kdl);  // eps 1e-5, 150 iterations (KDL's defaults)
  KDL::ChainIkSolverPos_NR_JL nr(kdl, q_min, q_max, fk, vel, kNrMaxIter, kNrEps);
  KDL::ChainIkSolverPos_LMA lma_default(kdl);  // L = (1,1,1,0.01,0.01,0.01), eps 1e-5, 500 iterations
  Eigen::Matrix<double, 6, 1> l_position;
  l_position << 1, 1, 1, 0.1, 0.1, 0.1;
  KDL::ChainIkSolverPos_LMA lma_position(kdl, l_position);

  std::printf("ik_bench: %d targets from joint angles uniform within the limits, std::mt19937 seed %u\n", n, seed);
  std::printf("  every solver starts from the middle of the limits (%.4f %.4f %.4f %.4f)\n", mid[0], mid[1], mid[2],
              mid[3]);
  std::printf("  solved = reported success, fk within %.0e m and %.0e rad (approach pitch), within the limits\n",
              kPositionTolerance, kPitchTolerance);
  std::printf("  ours: ArmIk (analytic, position + approach pitch), margin 0\n");
  std::printf(
      "  KDL ChainIkSolverPos_NR_JL: 6-D frame, ChainFkSolverPos_recursive + ChainIkSolverVel_pinv"
      " (eps 1e-5, 150 it.), limits from the URDF, maxiter %u, eps %.0e\n",
      kNrMaxIter, kNrEps);
  std::printf(
      "  KDL ChainIkSolverPos_LMA: 6-D frame, eps 1e-5, maxiter 500, eps_joints 1e-15;"
      " L = (1,1,1,0.01,0.01,0.01) (its default) and L = (1,1,1,0.1,0.1,0.1)\n");

  std::vector<Solver> solvers;
  solvers.push_back({"ours (ArmIk)",
                     [&](const ArmTarget& t, const KDL::Frame&, Eigen::VectorXd* q)
                     {
                       IkResult r = ik.solve(t, mid);
                       *q = std::move(r.q);
                       return r.status == IkStatus::kSolved;
                     },
                     0,
                     0,
                     0,
                     0,
                     0.0,
                     0.0,
                     {}});
  KDL::JntArray out(nj);
  auto kdlSolver = [&](KDL::ChainIkSolverPos& s)
  {
    return [&s, &out, &q_mid](const ArmTarget&, const KDL::Frame& f, Eigen::VectorXd* q)
    {
      const int rc = s.CartToJnt(q_mid, f, out);
      *q = out.data;
      return rc >= 0;
    };
  };
  solvers.push_back({"KDL NR_JL", kdlSolver(nr), 0, 0, 0, 0, 0.0, 0.0, {}});
  solvers.push_back({"KDL LMA, default L", kdlSolver(lma_default), 0, 0, 0, 0, 0.0, 0.0, {}});
  solvers.push_back({"KDL LMA, L = 1,1,1,.1,.1,.1", kdlSolver(lma_position), 0, 0, 0, 0, 0.0, 0.0, {}});
  for (auto& s : solvers)
  {
    s.micros.reserve(n);
  }

  std::mt19937 rng(seed);
  std::vector<std::uniform_real_distribution<double>> uniform;
  for (unsigned i = 0; i < nj; ++i)
  {
    uniform.emplace_back(chain.limits()[i].lower, chain.limits()[i].upper);
  }
  const auto start = Clock::now();
  Eigen::VectorXd q_true(nj), q;
  for (int k = 0; k < n; ++k)
  {
    for (unsigned i = 0; i < nj; ++i)
    {
      q_true[i] = uniform[i](rng);
    }
    const Eigen::Isometry3d pose = chain.forward(q_true);
    ArmTarget target;
    target.position = pose.translation();
    target.pitch = approachPitch(pose);
    const KDL::Frame frame = toKdl(pose);
    for (auto& s : solvers)
    {
      const auto t0 = Clock::now();
      const bool ok = s.solve(target, frame, &q);
      const auto t1 = Clock::now();
      s.micros.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (!ok)
      {
        continue;
      }
      ++s.reported;
      const bool inside = chain.withinLimits(q, 0.0);
      if (!inside)
      {
        ++s.outside;
        s.outside_wrappable += wrapInto(chain, q) ? 1 : 0;
      }
      const Eigen::Isometry3d fk_q = chain.forward(q);
      const double pos_err = (fk_q.translation() - target.position).norm();
      const double pitch_err = std::abs(approachPitch(fk_q) - target.pitch);
      if (inside && pos_err <= kPositionTolerance && pitch_err <= kPitchTolerance)
      {
        ++s.solved;
        s.max_position_error = std::max(s.max_position_error, pos_err);
        s.max_pitch_error = std::max(s.max_pitch_error, pitch_err);
      }
    }
    if ((k + 1) % 2000 == 0 || k + 1 == n)
    {
      std::fflush(stdout);
      std::fprintf(stderr, "ik_bench: %d/%d targets, %.1f s\n", k + 1, n,
                   std::chrono::duration<double>(Clock::now() - start).count());
    }
  }
  const double total = std::chrono::duration<double>(Clock::now() - start).count();

  std::printf("\n%-28s %9s %9s %10s %10s %12s %12s %9s %s\n", "solver", "solved", "reported", "mean", "p99",
              "max pos err", "max pitch err", "outside", "(of which 2pi-wrappable)");
  for (const auto& s : solvers)
  {
    double sum = 0.0;
    for (double us : s.micros)
    {
      sum += us;
    }
    std::printf("%-28s %8.2f%% %8.2f%% %7.2f us %7.2f us %9.2e m %9.2e rad %9d (%d)\n", s.name.c_str(),
                100.0 * s.solved / n, 100.0 * s.reported / n, sum / n, percentile(s.micros, 0.99), s.max_position_error,
                s.max_pitch_error, s.outside, s.outside_wrappable);
  }
  // Ours on targets that are mostly not reachable: positions uniform in a box around the
  // robot, pitch uniform: the time of the fallback (the nearest angles within the limits).
  std::uniform_real_distribution<double> box_xy(-1.5, 1.5), box_z(-0.5, 1.5), any_pitch(-kTwoPi / 4, kTwoPi / 4);
  int by_status[4] = {0, 0, 0, 0}, outside_any = 0;
  std::vector<double> any_micros[4];
  for (int k = 0; k < n; ++k)
  {
    ArmTarget target;
    target.position = Eigen::Vector3d(box_xy(rng), box_xy(rng), box_z(rng));
    target.pitch = any_pitch(rng);
    const auto t0 = Clock::now();
    const IkResult r = ik.solve(target, mid);
    const auto t1 = Clock::now();
    const int st = static_cast<int>(r.status);
    ++by_status[st];
    any_micros[st].push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    outside_any += chain.withinLimits(r.q, 0.0) ? 0 : 1;
  }
  std::printf("\nours on %d targets uniform in x, y in -1.5 .. 1.5 m, z in -0.5 .. 1.5 m, pitch in -pi/2 .. pi/2:\n",
              n);
  for (int st = 0; st < 3; ++st)
  {
    double sum = 0.0;
    for (double us : any_micros[st])
    {
      sum += us;
    }
    std::printf("  %-13s %6d  mean %8.2f us  p99 %8.2f us  max %8.2f us\n",
                servosila_engineer::kinematics::ikStatusName(static_cast<IkStatus>(st)), by_status[st],
                by_status[st] > 0 ? sum / by_status[st] : 0.0, percentile(any_micros[st], 0.99),
                percentile(any_micros[st], 1.0));
  }
  std::printf("  answers outside the limits: %d\n", outside_any);

  const Solver& ours = solvers[0];
  double ours_mean = 0.0;
  for (double us : ours.micros)
  {
    ours_mean += us;
  }
  ours_mean /= n;
  const bool target_met = ours.solved >= 0.99 * n && ours_mean <= 1000.0 && ours.outside == 0 && outside_any == 0;
  std::printf("\nsummary: %d targets, seed %u, %.1f s; ours %.2f %% solved, mean %.2f us, %d outside the limits: %s\n",
              n, seed, total, 100.0 * ours.solved / n, ours_mean, ours.outside,
              target_met ? "target met (>= 99 %, <= 1 ms, all within limits)" : "TARGET MISSED");
  return target_met ? 0 : 1;
}
