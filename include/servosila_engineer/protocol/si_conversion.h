// SI speeds <-> the robot's int16 "API units", and the drive-mode control packet.
// ROS-free.
//
// The paper measured 72021.73913 API units per m/s (driving straight) and 24000 API
// units per rad/s (turning in place); the lab's public code uses 71553.83671 and
// 25171.21554, so both are parameters.
#pragma once

#include <cstdint>
#include <string>

#include "servosila_engineer/protocol/packets.h"

namespace servosila_engineer
{
namespace protocol
{
struct SpeedScaling
{
  double linear_scale = 72021.73913;  ///< API units per m/s, > 0
  double angular_scale = 24000.0;     ///< API units per rad/s, > 0
  /// A non-zero |v| below this (m/s) is raised to it, keeping the sign; 0 disables.
  double min_linear = 0.2;
  /// A non-zero |w| below this (rad/s) is raised to it, keeping the sign; 0 disables.
  double min_angular = 0.2;
};

/// Largest magnitude sent on an axis. -32768 is never used, so that the range is
/// symmetric and a sign flip cannot overflow.
constexpr std::int16_t kMaxAxisValue = 32767;

/// Speeds in API units, in the REP-103 sense: linear > 0 forward, angular > 0 left
/// (counter-clockwise seen from above). The packet's own sign convention is applied
/// later, by makeDrivePacket().
struct DriveUnits
{
  std::int16_t linear = 0;
  std::int16_t angular = 0;
  bool non_finite = false;  ///< NaN or Inf in the input: the result is a stop
  bool floored = false;     ///< a component was raised to its floor
  bool saturated = false;   ///< both were scaled down together to fit int16

  bool isStop() const { return linear == 0 && angular == 0; }
};

/// v (m/s) and w (rad/s) -> API units:
///  1. non-finite v or w -> stop (0, 0), non_finite set;
///  2. a non-zero component below its floor is raised to the floor with its sign;
///  3. units = v * linear_scale, w * angular_scale;
///  4. if either exceeds kMaxAxisValue, both are multiplied by the same factor so the
///     larger one is exactly kMaxAxisValue: the turn radius v/w is kept (this may
///     bring a floored component below its floor again; the tracks still move,
///     because the other component is at full scale);
///  5. rounded to the nearest integer.
/// scaling must be valid (see validate()).
DriveUnits toDriveUnits(double v, double w, const SpeedScaling& scaling);

/// API units -> SI, the inverse of step 3: what the robot is asked to do.
double linearSpeedOf(std::int16_t linear_units, const SpeedScaling& scaling);
double angularSpeedOf(std::int16_t angular_units, const SpeedScaling& scaling);

/// Which axes carry the drive command, and their signs. Per the lab's code
/// AXIS[1] < 0 is forward and AXIS[0] < 0 is a left turn, hence the defaults.
struct DriveMapping
{
  int axis_linear = 1;  ///< 0..15, different from axis_angular
  int axis_angular = 0;
  bool invert_linear = true;   ///< AXIS[axis_linear] = -linear units
  bool invert_angular = true;  ///< AXIS[axis_angular] = -angular units
  std::uint8_t frame_type = kDefaultControlFrameType;
};

/// The drive-mode control packet: the two drive axes set, every other axis, every
/// button and the double zero (in particular BUTTON[9] and BUTTON[10], which would
/// turn the drive axes into arm axes).
ControlPacket makeDrivePacket(const DriveUnits& units, const DriveMapping& mapping);

/// The inverse of makeDrivePacket() for the two drive axes (REP-103 signs).
DriveUnits driveUnitsOf(const ControlPacket& packet, const DriveMapping& mapping);

/// Empty if valid, else the name of the first invalid field and why.
std::string validate(const SpeedScaling& scaling);
std::string validate(const DriveMapping& mapping);

}  // namespace protocol
}  // namespace servosila_engineer
