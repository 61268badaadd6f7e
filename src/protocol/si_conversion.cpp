#include "servosila_engineer/protocol/si_conversion.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace servosila_engineer
{
namespace protocol
{
namespace
{
double applyFloor(double x, double floor, bool* floored)
{
  if (x == 0.0 || floor <= 0.0 || std::fabs(x) >= floor)
  {
    return x;
  }
  *floored = true;
  return std::copysign(floor, x);
}

std::int16_t negateIf(bool invert, std::int16_t v)
{
  // v is within [-kMaxAxisValue, kMaxAxisValue] or -32768 from a decoded packet;
  // negating -32768 in int16 would overflow, so clamp it.
  const int n = invert ? -static_cast<int>(v) : static_cast<int>(v);
  return static_cast<std::int16_t>(std::max(-32768, std::min(32767, n)));
}

}  // namespace

DriveUnits toDriveUnits(double v, double w, const SpeedScaling& scaling)
{
  DriveUnits out;
  if (!std::isfinite(v) || !std::isfinite(w))
  {
    out.non_finite = true;
    return out;
  }
  v = applyFloor(v, scaling.min_linear, &out.floored);
  w = applyFloor(w, scaling.min_angular, &out.floored);
  // long double: a finite v times a finite scale cannot overflow to Inf here
  // (x86-64 and aarch64 long doubles reach 1e4932), so v = 1e300 saturates cleanly.
  long double lu = static_cast<long double>(v) * scaling.linear_scale;
  long double au = static_cast<long double>(w) * scaling.angular_scale;
  const long double peak = std::max(std::fabs(lu), std::fabs(au));
  if (peak > kMaxAxisValue)
  {
    lu = lu * kMaxAxisValue / peak;
    au = au * kMaxAxisValue / peak;
    out.saturated = true;
  }
  out.linear = static_cast<std::int16_t>(std::lround(static_cast<double>(lu)));
  out.angular = static_cast<std::int16_t>(std::lround(static_cast<double>(au)));
  return out;
}

double linearSpeedOf(std::int16_t linear_units, const SpeedScaling& scaling)
{
  return linear_units / scaling.linear_scale;
}

double angularSpeedOf(std::int16_t angular_units, const SpeedScaling& scaling)
{
  return angular_units / scaling.angular_scale;
}

ControlPacket makeDrivePacket(const DriveUnits& units, const DriveMapping& mapping)
{
  ControlPacket p;
  p.frame_type = mapping.frame_type;
  p.axes[static_cast<std::size_t>(mapping.axis_linear)] = negateIf(mapping.invert_linear, units.linear);
  p.axes[static_cast<std::size_t>(mapping.axis_angular)] = negateIf(mapping.invert_angular, units.angular);
  return p;
}

DriveUnits driveUnitsOf(const ControlPacket& packet, const DriveMapping& mapping)
{
  DriveUnits u;
  u.linear = negateIf(mapping.invert_linear, packet.axes[static_cast<std::size_t>(mapping.axis_linear)]);
  u.angular = negateIf(mapping.invert_angular, packet.axes[static_cast<std::size_t>(mapping.axis_angular)]);
  return u;
}

std::string validate(const SpeedScaling& s)
{
  std::ostringstream e;
  // The upper bounds keep a typo from turning every command into full speed (a floor
  // of 100 m/s raises each one to saturation).
  if (!(std::isfinite(s.linear_scale) && s.linear_scale > 0.0 && s.linear_scale <= 1e9))
  {
    e << "linear_scale = " << s.linear_scale << ": must be a number in (0, 1e9] (API units per m/s)";
  }
  else if (!(std::isfinite(s.angular_scale) && s.angular_scale > 0.0 && s.angular_scale <= 1e9))
  {
    e << "angular_scale = " << s.angular_scale << ": must be a number in (0, 1e9] (API units per rad/s)";
  }
  else if (!(std::isfinite(s.min_linear) && s.min_linear >= 0.0 && s.min_linear <= 10.0))
  {
    e << "min_linear = " << s.min_linear << ": must be a number in [0, 10] (m/s; 0 disables the floor)";
  }
  else if (!(std::isfinite(s.min_angular) && s.min_angular >= 0.0 && s.min_angular <= 10.0))
  {
    e << "min_angular = " << s.min_angular << ": must be a number in [0, 10] (rad/s; 0 disables the floor)";
  }
  return e.str();
}

std::string validate(const DriveMapping& m)
{
  std::ostringstream e;
  const int n = static_cast<int>(kNumAxes);
  if (m.axis_linear < 0 || m.axis_linear >= n)
  {
    e << "axis_linear = " << m.axis_linear << ": must be in 0.." << n - 1;
  }
  else if (m.axis_angular < 0 || m.axis_angular >= n)
  {
    e << "axis_angular = " << m.axis_angular << ": must be in 0.." << n - 1;
  }
  else if (m.axis_linear == m.axis_angular)
  {
    e << "axis_angular = " << m.axis_angular << ": must differ from axis_linear";
  }
  return e.str();
}

}  // namespace protocol
}  // namespace servosila_engineer
