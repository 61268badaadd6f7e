// One forced diagnostics update per report: the package's nodes publish /diagnostics
// from one wall timer at ~diagnostic_period (1 s by default), not from update()'s
// usual 10 Hz poll, so an idle node's only periodic work is its report.
#pragma once

#include <ros/ros.h>

#include <diagnostic_updater/diagnostic_updater.h>

#include <algorithm>

namespace servosila_engineer
{
/// Forces one update of an Updater per ~diagnostic_period. The period is at least
/// 0.1 s, so that a period of 0 cannot make the timer spin; a changed period takes
/// effect at the next report (force_update re-reads it). Not copyable or movable: the
/// timer's callback refers to it. stop() before the Updater goes.
class DiagnosticsTimer
{
public:
  DiagnosticsTimer() = default;
  DiagnosticsTimer(const DiagnosticsTimer&) = delete;
  DiagnosticsTimer& operator=(const DiagnosticsTimer&) = delete;

  void start(ros::NodeHandle& nh, diagnostic_updater::Updater* updater)
  {
    updater_ = updater;
    period_ = period();
    timer_ = nh.createWallTimer(ros::WallDuration(period_),
                                [this](const ros::WallTimerEvent&)
                                {
                                  updater_->force_update();
                                  const double p = period();
                                  if (p != period_)
                                  {
                                    period_ = p;
                                    timer_.setPeriod(ros::WallDuration(p), false);
                                  }
                                });
  }
  void stop() { timer_.stop(); }

private:
  double period() const { return std::max(0.1, updater_->getPeriod()); }

  diagnostic_updater::Updater* updater_ = nullptr;
  double period_ = 1.0;
  ros::WallTimer timer_;
};

}  // namespace servosila_engineer
