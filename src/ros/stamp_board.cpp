#include "servosila_engineer/ros/stamp_board.h"

#include <cmath>

namespace servosila_engineer
{
StampBoard& StampBoard::instance()
{
  static StampBoard board;
  return board;
}

void StampBoard::post(const std::string& camera, double stamp)
{
  std::lock_guard<std::mutex> l(mutex_);
  Ring& r = rings_[camera];
  r.stamps[r.count % kDepth] = stamp;
  ++r.count;
}

bool StampBoard::nearest(const std::string& camera, double t, double max_distance, double* stamp) const
{
  std::lock_guard<std::mutex> l(mutex_);
  const auto it = rings_.find(camera);
  if (it == rings_.end())
  {
    return false;
  }
  const Ring& r = it->second;
  const std::size_t n = r.count < kDepth ? r.count : kDepth;
  bool found = false;
  double best = 0.0;
  for (std::size_t i = 0; i < n; ++i)
  {
    const double s = r.stamps[i];
    if (std::fabs(s - t) <= max_distance && (!found || std::fabs(s - t) < std::fabs(best - t)))
    {
      best = s;
      found = true;
    }
  }
  if (found)
  {
    *stamp = best;
  }
  return found;
}

void StampBoard::forget(const std::string& camera)
{
  std::lock_guard<std::mutex> l(mutex_);
  rings_.erase(camera);
}

}  // namespace servosila_engineer
