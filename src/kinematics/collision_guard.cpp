#include "servosila_engineer/kinematics/collision_guard.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace servosila_engineer
{
namespace kinematics
{
std::string validate(const GuardConfig& c)
{
  if (!(std::isfinite(c.stop_distance) && c.stop_distance >= 0.0))
    return "collision_stop_distance = " + std::to_string(c.stop_distance) + ": must be >= 0 (m)";
  if (!(std::isfinite(c.slowdown_distance) && c.slowdown_distance > c.stop_distance))
    return "collision_slowdown_distance = " + std::to_string(c.slowdown_distance) +
           ": must be greater than collision_stop_distance (" + std::to_string(c.stop_distance) + " m)";
  return "";
}

CollisionGuard::CollisionGuard(const CollisionModel& model, const GuardConfig& config,
                               const std::vector<std::string>& joints)
    : model_(model), config_(config)
{
  for (const std::string& j : joints)
    index_.push_back(model_.jointIndex(j));
}

Eigen::VectorXd CollisionGuard::at(const std::vector<GuardJoint>& joints, double s) const
{
  Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model_.jointNames().size()));
  for (std::size_t i = 0; i < joints.size() && i < index_.size(); ++i)
  {
    if (index_[i] < 0)
      continue;
    const GuardJoint& j = joints[i];
    // Where it is now (the reading plus the speed over its age), then s of the way
    // through one more interval at s times the speed.
    const double now = j.position + j.velocity * std::max(0.0, j.age);
    q[index_[i]] = s < 0.0 ? now : now + s * j.velocity * std::max(0.0, j.interval);
  }
  return q;
}

void CollisionGuard::thresholds(std::size_t pair, double* slowdown, double* stop) const
{
  const bool support = model_.pairs()[pair].support;
  const Workspace::Support& s = model_.workspace().support;
  *slowdown = support ? std::min(s.slowdown_distance, config_.slowdown_distance) : config_.slowdown_distance;
  *stop = support ? std::min(s.clearance, config_.stop_distance) : config_.stop_distance;
}

void CollisionGuard::distancesAt(const Eigen::VectorXd& q, std::vector<Distance>* d) const
{
  thread_local std::vector<Eigen::Isometry3d> poses;
  model_.poses(q, &poses);
  model_.distances(poses, config_.slowdown_distance, d);
}

GuardVerdict CollisionGuard::check(const std::vector<GuardJoint>& joints) const
{
  GuardVerdict v;
  bool moving = false;
  for (const GuardJoint& j : joints)
    moving = moving || j.velocity != 0.0;
  if (!moving)
    return v;
  std::vector<Distance> now, ahead;
  distancesAt(at(joints, -1.0), &now);
  distancesAt(at(joints, 1.0), &ahead);
  // The pairs this motion brings closer; the scale that MoveIt Servo's rule gives the
  // nearest of them now.
  std::vector<std::size_t> approaching;
  int limiting = -1;
  for (std::size_t i = 0; i < now.size(); ++i)
  {
    double slow = 0.0, stop = 0.0;
    thresholds(i, &slow, &stop);
    if (!(ahead[i].distance < now[i].distance - 1e-9) || ahead[i].distance > slow)
      continue;
    approaching.push_back(i);
    const double s = std::clamp((now[i].distance - stop) / (slow - stop), 0.0, 1.0);
    if (s < v.scale || limiting < 0)
    {
      v.scale = std::min(v.scale, s);
      limiting = static_cast<int>(i);
      v.distance = now[i].distance;
    }
  }
  if (approaching.empty())
    return v;
  // Then no approaching pair may pass under the stop distance within the look-ahead
  // at that scale: bisect it down if one would.
  auto passesStop = [&](double s, int* pair)
  {
    std::vector<Distance> d;
    distancesAt(at(joints, s), &d);
    for (std::size_t i : approaching)
    {
      double slow = 0.0, stop = 0.0;
      thresholds(i, &slow, &stop);
      if (d[i].distance < stop)
      {
        *pair = static_cast<int>(i);
        return true;
      }
    }
    return false;
  };
  int stopper = -1;
  if (v.scale > 0.0 && passesStop(v.scale, &stopper))
  {
    double lo = 0.0, hi = v.scale;
    for (int it = 0; it < 6; ++it)
    {
      const double mid = 0.5 * (lo + hi);
      int p = -1;
      (passesStop(mid, &p) ? hi : lo) = mid;
    }
    v.scale = lo < 0.02 ? 0.0 : lo;
    limiting = stopper;
    v.distance = now[static_cast<std::size_t>(stopper)].distance;
  }
  if (v.scale >= 1.0)
    return v;
  const CollisionModel::Pair& p = model_.pairs()[static_cast<std::size_t>(limiting)];
  const std::string& a = model_.bodies()[static_cast<std::size_t>(p.a)].name;
  const std::string& b = model_.bodies()[static_cast<std::size_t>(p.b)].name;
  char pct[16];
  std::snprintf(pct, sizeof pct, "%.0f", 100.0 * v.scale);
  v.reason = (v.scale <= 0.0 ? std::string("stopped: ") : "slowed to " + std::string(pct) + " %: ") + a + " " +
             metres(std::max(0.0, v.distance)) + " m from " + b + " and closing";
  return v;
}

}  // namespace kinematics
}  // namespace servosila_engineer
