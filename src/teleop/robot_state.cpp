#include "servosila_engineer/teleop/robot_state.h"

#include <cmath>
#include <sstream>

namespace servosila_engineer
{
namespace teleop
{
std::string validate(const TrackConfig& c)
{
  std::ostringstream s;
  if (c.right_id == c.left_id)
    s << "left_track_id = " << int(c.left_id) << ": must differ from right_track_id";
  else if (!(std::isfinite(c.sprocket_radius) && c.sprocket_radius > 0.0))
    s << "sprocket_radius = " << c.sprocket_radius << ": must be > 0";
  else if (!(std::isfinite(c.travel_per_count) && c.travel_per_count > 0.0))
    s << "track_travel_per_count = " << c.travel_per_count << ": must be > 0";
  else if (!(std::isfinite(c.linear_scale) && c.linear_scale > 0.0))
    s << "linear_scale = " << c.linear_scale << ": must be > 0";
  return s.str();
}

JointSample JointStateTracker::update(const protocol::TelemetryPacket& tel, std::vector<JointReading>* readings)
{
  JointSample out;
  const double dt = have_last_ && tel.tick > last_tick_ ? 1e-3 * static_cast<double>(tel.tick - last_tick_) : 0.0;
  for (std::size_t j = 0; j < kNumJoints; ++j)
  {
    const JointRange& range = arm_.joints[j].range;
    for (std::size_t i = 0; i < tel.motor_count; ++i)
    {
      const protocol::MotorState& m = tel.motors[i];
      if (m.device_id != range.device_id)
        continue;
      if (readings)
        readings->push_back({static_cast<Joint>(j), static_cast<double>(m.position)});
      const double rad = radOf(range, m.position);
      out.name.push_back(jointName(static_cast<Joint>(j)));
      out.position.push_back(rad);
      out.velocity.push_back(dt > 0.0 ? (rad - last_rad_[j]) / dt : 0.0);
      last_rad_[j] = rad;
      break;
    }
  }
  addTracks(tel, &out);
  have_last_ = true;
  last_tick_ = tel.tick;
  return out;
}

void JointStateTracker::addTracks(const protocol::TelemetryPacket& tel, JointSample* out)
{
  for (std::size_t i = 0; i < tel.motor_count; ++i)
  {
    const protocol::MotorState& m = tel.motors[i];
    const bool right = m.device_id == tracks_.right_id;
    if (!right && m.device_id != tracks_.left_id)
      continue;
    Track& t = right ? right_ : left_;
    if (t.have)
      t.travel += static_cast<std::int32_t>(m.position - t.last) * tracks_.travel_per_count;
    t.have = true;
    t.last = m.position;
    out->name.push_back(right ? kRightTrack : kLeftTrack);
    out->position.push_back(t.travel / tracks_.sprocket_radius);
    out->velocity.push_back(m.speed / tracks_.linear_scale / tracks_.sprocket_radius);
  }
}

void SendSchedule::sentOnSchedule(double now)
{
  next_ += period_;
  if (next_ <= now)
    next_ = now + period_;
}

TelemetryOrder::Verdict TelemetryOrder::offer(std::uint64_t tick)
{
  Verdict v = Verdict::kTaken;
  if (have_ && tick <= last_)
  {
    if (last_ - tick <= restart_step_)
    {
      ++refused_;
      return Verdict::kRefused;
    }
    ++restarts_;
    v = Verdict::kRestart;
  }
  have_ = true;
  last_ = tick;
  return v;
}

}  // namespace teleop
}  // namespace servosila_engineer
