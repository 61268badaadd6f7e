// The bridge's command path without ROS: the current command, the watchdog, the
// packet to send, and dead reckoning of what was sent. Times are plain seconds on
// a monotonic clock chosen by the caller. Not thread-safe; the ROS adapter holds a
// mutex around it.
#pragma once

#include <string>

#include "servosila_engineer/protocol/packets.h"
#include "servosila_engineer/protocol/si_conversion.h"

namespace servosila_engineer
{
namespace teleop
{
/// Planar pose integrated from piecewise-constant (v, w), exact on arcs.
class DeadReckoning
{
public:
  /// Integrates the speeds in effect since the previous call up to t, then makes
  /// (v, w) the speeds in effect from t on. The first call only sets the time.
  void update(double t, double v, double w);

  double x() const { return x_; }                ///< m, odom frame
  double y() const { return y_; }                ///< m
  double yaw() const { return yaw_; }            ///< rad, wrapped to (-pi, pi]
  double v() const { return v_; }                ///< m/s, in effect now
  double w() const { return w_; }                ///< rad/s
  double distance() const { return distance_; }  ///< m travelled, |ds| summed
  double turned() const { return turned_; }      ///< rad turned, |dyaw| summed

private:
  bool started_ = false;
  double t_ = 0.0, x_ = 0.0, y_ = 0.0, yaw_ = 0.0, v_ = 0.0, w_ = 0.0;
  double distance_ = 0.0, turned_ = 0.0;
};

struct DriveConfig
{
  protocol::SpeedScaling scaling;
  protocol::DriveMapping mapping;
  double cmd_timeout = 0.5;  ///< s without a command before the speeds go to zero, (0, 3600]
};

/// Empty if valid, else the first bad field and why ("cmd_timeout = 0: must be ...").
std::string validate(const DriveConfig& config);

/// What setCommand() made of a Twist, for logging by the caller.
struct CommandOutcome
{
  protocol::DriveUnits units;
  bool rejected = false;  ///< non-finite input: the robot is stopped
};

class DriveController
{
public:
  explicit DriveController(const DriveConfig& config) : config_(config) {}

  /// A new command at time now (v in m/s, w in rad/s, REP-103 signs).
  CommandOutcome setCommand(double v, double w, double now);

  /// Applies the watchdog at time now: returns true exactly once when the last
  /// command has become older than cmd_timeout (the caller sends the stop at once).
  bool checkTimeout(double now);

  /// When the watchdog will fire if no command comes (meaningless when timedOut()).
  double timeoutDeadline() const { return last_command_time_ + config_.cmd_timeout; }
  bool timedOut() const { return timed_out_; }

  /// The packet for the current command (zero speeds after a timeout or before the
  /// first command).
  protocol::ControlPacket packet() const;
  /// The current command in API units (REP-103 signs).
  const protocol::DriveUnits& units() const { return units_; }
  /// The current command as the robot is asked to execute it, SI.
  double sentLinear() const { return protocol::linearSpeedOf(units_.linear, config_.scaling); }
  double sentAngular() const { return protocol::angularSpeedOf(units_.angular, config_.scaling); }

  /// Sets the command to a stop (shutdown).
  void stop() { units_ = protocol::DriveUnits{}; }

  const DriveConfig& config() const { return config_; }

private:
  DriveConfig config_;
  protocol::DriveUnits units_;
  double last_command_time_ = 0.0;
  bool timed_out_ = true;  // no command yet: stopped
};

}  // namespace teleop
}  // namespace servosila_engineer
