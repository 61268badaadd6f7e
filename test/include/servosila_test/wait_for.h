// Shared by the rostests: poll a condition on the wall clock.
#pragma once

#include <ros/time.h>

namespace servosila_test
{
/// Polls cond every 5 ms until it holds or `seconds` have passed; returns its last value.
template <typename F>
bool waitFor(F cond, double seconds)
{
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < end)
  {
    if (cond())
      return true;
    ros::WallDuration(0.005).sleep();
  }
  return cond();
}

}  // namespace servosila_test
