#include "servosila_engineer/mock/mock_robot.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace servosila_engineer
{
namespace mock
{
namespace
{
constexpr double kAxisFull = 32767.0;
constexpr std::uint8_t kGripper = 2, kElbow = 4, kNeck = 5, kShoulder = 6, kWaist = 7, kRightTrack = 8, kLeftTrack = 9,
                       kFlippers = 10;

bool isTrack(std::uint8_t id)
{
  return id == kRightTrack || id == kLeftTrack;
}

std::int16_t clampInt16(double v)
{
  return static_cast<std::int16_t>(std::lround(std::max(-32767.0, std::min(32767.0, v))));
}

std::string checkPositive(const char* name, double v)
{
  if (std::isfinite(v) && v > 0.0)
  {
    return std::string();
  }
  std::ostringstream s;
  s << name << " = " << v << ": must be a finite number > 0";
  return s.str();
}

}  // namespace

std::string validate(const MockConfig& c)
{
  for (const auto& f :
       {std::make_pair("linear_scale", c.linear_scale), std::make_pair("angular_scale", c.angular_scale),
        std::make_pair("track_width", c.track_width), std::make_pair("watchdog", c.watchdog),
        std::make_pair("track_accel", c.track_accel), std::make_pair("joint_speed", c.joint_speed)})
  {
    std::string e = checkPositive(f.first, f.second);
    if (!e.empty())
    {
      return e;
    }
  }
  return std::string();
}

MockRobot::MockRobot(const MockConfig& config) : config_(config)
{
  last_command_.frame_type = config.control_frame_type;
  // device id, position, min, max (counts; min == max: unbounded), speed, command.
  // Joint ranges and the zero-degree positions are the lab code's calibration.
  joints_ = {{{1, 0, 0, 0, 0, 0},
              {kGripper, 10000, 0, 20000, 0, 0},
              {3, 32768, 0, 0, 0, 0},
              {kElbow, 63000, 23500, 63000, 0, 0},
              {kNeck, 42000, 7900, 42000, 0, 0},
              {kShoulder, 43500, 40500, 64400, 0, 0},
              {kWaist, 40000, 1000, 65000, 0, 0},
              {kRightTrack, 0, 0, 0, 0, 0},
              {kLeftTrack, 0, 0, 0, 0, 0},
              {kFlippers, 46100, 1070, 64300, 0, 0}}};
}

MockRobot::Joint& MockRobot::joint(std::uint8_t device_id)
{
  return joints_[static_cast<std::size_t>(device_id - 1)];
}

bool MockRobot::handleDatagram(const std::uint8_t* data, std::size_t len, double now, std::string* error)
{
  const auto d = protocol::decodeControl(data, len, config_.control_frame_type);
  if (!d.ok())
  {
    ++malformed_packets_;
    *error = d.reason;
    return false;
  }
  ++control_packets_;
  const auto& prev = last_command_;
  const auto& cur = d.value;
  const bool prev_drove = prev.buttons[9] == 0 && prev.buttons[10] == 0 && (prev.axes[0] != 0 || prev.axes[1] != 0);
  last_mixed_ = (cur.buttons[10] != 0 && cur.buttons[9] == 0 && (cur.axes[0] != 0 || cur.axes[1] != 0)) ||
                ((cur.buttons[9] != 0 || cur.buttons[10] != 0) && prev_drove);
  mixed_packets_ += last_mixed_ ? 1 : 0;
  if (cur.buttons[1] != 0 && prev.buttons[1] == 0)
  {
    headlight_ = !headlight_;
    ++headlight_toggles_;
  }
  last_command_ = d.value;
  last_packet_time_ = now;
  watchdog_stopped_ = false;
  updateCommands();
  return true;
}

int MockRobot::rightTrackCommand() const
{
  return static_cast<int>(joints_[kRightTrack - 1].command);
}

int MockRobot::leftTrackCommand() const
{
  return static_cast<int>(joints_[kLeftTrack - 1].command);
}

void MockRobot::updateCommands()
{
  for (Joint& j : joints_)
  {
    j.command = 0.0;
  }
  if (watchdog_stopped_)
  {
    return;
  }
  const auto& a = last_command_.axes;
  const auto& b = last_command_.buttons;
  const double js = config_.joint_speed / kAxisFull;
  if (b[9] == 0)
  {
    const double k = 0.5 * config_.track_width * config_.linear_scale / config_.angular_scale;
    joint(kRightTrack).command = clampInt16(-a[1] - k * a[0]);
    joint(kLeftTrack).command = clampInt16(-a[1] + k * a[0]);
  }
  else
  {
    joint(kWaist).command = -a[0] * js;
    joint(kShoulder).command = -a[1] * js;
  }
  joint(kNeck).command = -a[4] * js;
  if (b[10] == 0)
  {
    joint(kElbow).command = -a[4] * js;
  }
  joint(kFlippers).command = (a[5] == 1 ? config_.joint_speed : 0.0) - (b[5] != 0 ? config_.joint_speed : 0.0);
  joint(kGripper).command = (b[0] != 0 ? config_.joint_speed : 0.0) - (b[3] != 0 ? config_.joint_speed : 0.0);
}

void MockRobot::step(double now)
{
  if (!started_)
  {
    started_ = true;
    start_time_ = now_ = now;
  }
  const double dt = std::max(0.0, now - now_);
  now_ = std::max(now_, now);
  if (!watchdog_stopped_ && now - last_packet_time_ > config_.watchdog)
  {
    watchdog_stopped_ = true;
    updateCommands();
  }
  for (Joint& j : joints_)
  {
    if (isTrack(j.device_id))
    {
      const double dv = config_.track_accel * dt;
      j.speed += std::max(-dv, std::min(dv, j.command - j.speed));
      j.position += j.speed / config_.linear_scale * 1000.0 * dt;  // mm of track travel
    }
    else
    {
      j.speed = j.command;
      j.position += j.speed * dt;
      if (j.max > j.min && (j.position <= j.min || j.position >= j.max))
      {
        j.position = std::max(j.min, std::min(j.max, j.position));
        j.speed = 0.0;
      }
    }
  }
  const double vr = joints_[kRightTrack - 1].speed / config_.linear_scale;
  const double vl = joints_[kLeftTrack - 1].speed / config_.linear_scale;
  const double v = 0.5 * (vr + vl);
  const double w = (vr - vl) / config_.track_width;
  x_ += v * dt * std::cos(yaw_ + 0.5 * w * dt);
  y_ += v * dt * std::sin(yaw_ + 0.5 * w * dt);
  yaw_ = std::remainder(yaw_ + w * dt, 2.0 * M_PI);
}

protocol::TelemetryPacket MockRobot::telemetry() const
{
  protocol::TelemetryPacket t;
  t.frame_type = config_.telemetry_frame_type;
  t.tick = static_cast<std::uint64_t>(std::llround(std::max(0.0, now_ - start_time_) * 1000.0));
  t.motor_count = static_cast<std::uint8_t>(protocol::kMaxMotors);
  for (std::size_t i = 0; i < joints_.size(); ++i)
  {
    const Joint& j = joints_[i];
    protocol::MotorState& m = t.motors[i];
    m.device_id = j.device_id;
    m.state = 1;
    m.mode = isTrack(j.device_id) ? 2 : 1;
    // Tracks wrap modulo 2^32 like an encoder; joints are within [min, max].
    m.position = static_cast<std::uint32_t>(static_cast<std::int64_t>(std::llround(j.position)) & 0xFFFFFFFFLL);
    m.speed = clampInt16(j.speed);
    m.speed_command = clampInt16(j.command);
    m.position_command = m.position;
    m.amps = clampInt16(std::fabs(j.speed) / 200.0);
    m.amps_command = m.amps;
  }
  return t;
}

}  // namespace mock
}  // namespace servosila_engineer
