#include "servosila_engineer/kinematics/path_check.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace servosila_engineer
{
namespace kinematics
{
std::vector<PathSegment> stagedMove(const MotionConfig& config, const std::vector<JointLimits>& limits,
                                    const Joints& q_from, const Joints& q_to, const std::string& name,
                                    bool near_support, std::string* error, bool neck_first)
{
  JointMotion motion(config, limits);
  *error = motion.start(q_from, q_to, neck_first);
  std::vector<PathSegment> path;
  if (!error->empty())
    return path;
  const std::vector<JointMotion::Waypoint> w = motion.waypoints(q_from);
  for (std::size_t i = 1; i < w.size(); ++i)
    path.push_back({w[i - 1].q, w[i].q, name + " (" + moveStageName(w[i].stage) + ")", near_support});
  return path;
}

PathVerdict checkPath(const CollisionModel& model, const std::array<int, 4>& arm_index, const Eigen::VectorXd& others,
                      const std::vector<PathSegment>& path, const PathCheckConfig& config, const ArmChain* tool)
{
  PathVerdict v;
  const Workspace::Support& support = model.workspace().support;
  std::vector<Eigen::Isometry3d> poses;
  std::vector<Distance> d;
  std::vector<double> start;  // each pair's distance where the path begins
  Eigen::VectorXd q = others;
  const double cutoff = std::max(config.clearance, support.clearance);
  double worst = std::numeric_limits<double>::infinity();
  for (const PathSegment& seg : path)
  {
    const double swept = (seg.to - seg.from).cwiseAbs().sum() * config.reach;
    const int n = std::max(1, static_cast<int>(std::ceil(swept / config.max_step)));
    for (int i = start.empty() ? 0 : 1; i <= n; ++i)
    {
      const Joints arm = seg.from + (seg.to - seg.from) * (static_cast<double>(i) / n);
      for (int j = 0; j < 4; ++j)
        q[arm_index[static_cast<std::size_t>(j)]] = arm[j];
      model.poses(q, &poses);
      model.distances(poses, cutoff, &d);
      ++v.samples;
      if (tool)
        v.tool_path.push_back(tool->forward(Eigen::VectorXd(arm)).translation());
      if (start.empty())
        for (const Distance& x : d)
          start.push_back(x.distance);
      for (std::size_t p = 0; p < d.size(); ++p)
      {
        if (d[p].distance > cutoff)
          continue;  // a lower bound beyond every clearance, not measured
        CollisionModel::Contact c;
        c.pair = static_cast<int>(p);
        c.d = d[p];
        if (d[p].distance < v.least)
        {
          v.least = d[p].distance;
          v.least_pair = model.describe(c);
        }
        // Nearer than needed, and nearer than where the path began: the nearest such
        // sample of the whole path is the reason.
        const bool supported = seg.near_support && model.pairs()[p].support;
        const double need = supported ? support.clearance : config.clearance;
        if (d[p].distance < need && d[p].distance < start[p] - 1e-4 && d[p].distance < worst)
        {
          worst = d[p].distance;
          v.ok = false;
          v.reason = seg.name + " brings " + model.describe(c);
        }
      }
    }
  }
  return v;
}

namespace
{
/// One leg, staged the usual way or else with the neck first: "" with m's staging set
/// and its tool samples appended to *path, or the usual staging's refusal (its samples
/// appended).
std::string planLeg(const CollisionModel& model, const std::array<int, 4>& arm_index, const Eigen::VectorXd& others,
                    const ArmChain& chain, const MovePlanConfig& config, const Joints& from, MoveRequest* m,
                    std::vector<Eigen::Vector3d>* path)
{
  std::string refused;
  std::vector<Eigen::Vector3d> failed;  // the usual staging's samples, for the markers
  for (const bool neck_first : {false, true})
  {
    std::string e;
    const std::vector<PathSegment> staged =
        stagedMove(config.motion, config.limits, from, m->goal, m->name, m->near_support, &e, neck_first);
    if (!e.empty())
    {
      if (refused.empty())
        refused = "refused: " + m->name + ": " + e;
      continue;
    }
    const PathVerdict v = checkPath(model, arm_index, others, staged, config.path, &chain);
    if (v.ok)
    {
      m->neck_first = neck_first;
      path->insert(path->end(), v.tool_path.begin(), v.tool_path.end());
      return "";
    }
    if (refused.empty())
    {
      refused = "refused: " + v.reason;
      failed = v.tool_path;
    }
  }
  path->insert(path->end(), failed.begin(), failed.end());
  return refused;
}

/// The joints with the tool where q puts it, raised by height at the same approach
/// pitch, nearest q; false if the arm cannot.
bool raisedPose(const ArmIk& ik, const Joints& q, double height, Joints* via)
{
  const Eigen::Isometry3d tool = ik.chain().forward(Eigen::VectorXd(q));
  ArmTarget t;
  t.position = tool.translation() + Eigen::Vector3d(0.0, 0.0, height);
  t.pitch = approachPitch(tool);
  const IkResult r = ik.solve(t, Eigen::VectorXd(q));
  if (r.status != IkStatus::kSolved)
    return false;
  *via = Joints(r.q[0], r.q[1], r.q[2], r.q[3]);
  return true;
}
}  // namespace

std::string planMoves(const CollisionModel& model, const std::array<int, 4>& arm_index, const Eigen::VectorXd& others,
                      const ArmIk& ik, const MovePlanConfig& config, const Joints& q_now,
                      std::vector<MoveRequest>* moves, std::vector<Eigen::Vector3d>* tool_path)
{
  const ArmChain& chain = ik.chain();
  tool_path->clear();
  std::vector<MoveRequest> legs;
  Joints from = q_now;
  for (MoveRequest m : *moves)
  {
    std::vector<Eigen::Vector3d> path;
    std::string direct = planLeg(model, arm_index, others, chain, config, from, &m, &path);
    if (direct.empty())
    {
      legs.push_back(m);
    }
    else
    {
      // Through the lower end raised: up first, or down last.
      const bool goal_lower = chain.forward(Eigen::VectorXd(m.goal)).translation().z() <
                              chain.forward(Eigen::VectorXd(from)).translation().z();
      Joints via;
      MoveRequest up = m, down = m;
      std::vector<Eigen::Vector3d> via_path;
      const bool can = m.via_allowed && raisedPose(ik, goal_lower ? m.goal : from, config.via_height, &via);
      up.goal = via;
      up.name = down.name = m.name + " through the raised pose";
      if (!can || !planLeg(model, arm_index, others, chain, config, from, &up, &via_path).empty() ||
          !planLeg(model, arm_index, others, chain, config, via, &down, &via_path).empty())
      {
        tool_path->insert(tool_path->end(), path.begin(), path.end());
        return direct;
      }
      legs.push_back(up);
      legs.push_back(down);
      path = via_path;
    }
    tool_path->insert(tool_path->end(), path.begin(), path.end());
    from = m.goal;
  }
  *moves = legs;
  return "";
}

}  // namespace kinematics
}  // namespace servosila_engineer
