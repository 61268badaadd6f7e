// The clocks every part of the project reads, in one place: seconds (double) or
// nanoseconds on CLOCK_MONOTONIC (std::chrono::steady_clock on Linux) and
// CLOCK_REALTIME (std::chrono::system_clock). Header-only, ROS-free.
#pragma once

#include <chrono>
#include <cstdint>

namespace servosila_engineer
{
/// CLOCK_MONOTONIC, s: for intervals, deadlines and watchdogs.
inline double monotonicSeconds()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// CLOCK_MONOTONIC, ns.
inline std::int64_t monotonicNs()
{
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// CLOCK_REALTIME, s since the epoch: for stamps others compare across machines.
inline double realtimeSeconds()
{
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// CLOCK_REALTIME, ns since the epoch.
inline std::int64_t realtimeNs()
{
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace servosila_engineer
