// A simulated Servosila Engineer that speaks the real UDP protocol. ROS-free; the
// executable mock_robot (src/nodes/mock_robot_main.cpp) puts it behind a socket.
//
// What it simulates, from the lab's client code (../shared/spec/servosila.md):
//  - drive mode: AXIS[1] < 0 forward, AXIS[0] < 0 left; skid steer, the track
//    speeds in API units are right = -AXIS[1] - k*AXIS[0], left = -AXIS[1] + k*AXIS[0]
//    with k = (track_width / 2) * linear_scale / angular_scale (1 by default);
//  - arm mode (BUTTON[9] = 1): AXIS[0] turns the waist, AXIS[1] the shoulder;
//  - AXIS[4] moves elbow and neck together (< 0 up), only the neck with BUTTON[10];
//  - AXIS[5] = 1 raises the flippers, BUTTON[5] lowers them;
//  - BUTTON[0] opens, BUTTON[3] closes the gripper;
//  - BUTTON[1] going from 0 to 1 toggles the headlight (not in the telemetry, as on
//    the robot: headlight() and the executable's log say it);
//  - a packet that mixes modes (the drive axes with BUTTON[10], or BUTTON[9] or
//    BUTTON[10] right after a packet that drove the tracks) is applied as it is and
//    counted as an error (mixedPackets(), and the executable's stderr);
//  - the watchdog: no control packet for `watchdog` seconds stops every motor.
// Ten motor slots, device ids 1..10; id 1 is unassigned in the lab's code and stays
// idle. Tracks report speed in API units and position in millimetres of track
// travel (mod 2^32); joints report encoder counts within the lab's ranges.
// state = 1 (operational) for every motor; mode = 2 (speed) for tracks, 1 for joints:
// the real values are unknown, these are the mock's own.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "servosila_engineer/protocol/packets.h"

namespace servosila_engineer
{
namespace mock
{
struct MockConfig
{
  std::uint8_t control_frame_type = protocol::kDefaultControlFrameType;
  std::uint8_t telemetry_frame_type = protocol::kDefaultTelemetryFrameType;
  double linear_scale = 72021.73913;  ///< API units per m/s of track speed
  double angular_scale = 24000.0;     ///< API units per rad/s when turning in place
  /// m; the default makes a pure turn of angular_scale units move each track at
  /// angular_scale units, i.e. 2 * angular_scale / linear_scale = 0.666 m.
  double track_width = 2.0 * 24000.0 / 72021.73913;
  double watchdog = 1.0;          ///< s
  double track_accel = 150000.0;  ///< API units per s^2 (0 to full in ~0.2 s)
  double joint_speed = 6000.0;    ///< encoder counts per s at full stick (~33 deg/s)
};

/// Returns an empty string if valid, else the first bad field and why.
std::string validate(const MockConfig& config);

class MockRobot
{
public:
  explicit MockRobot(const MockConfig& config);

  /// A datagram from the operator at time now (s). Returns false and sets *error
  /// for a malformed one (counted, otherwise ignored).
  bool handleDatagram(const std::uint8_t* data, std::size_t len, double now, std::string* error);

  /// Advances the simulation to time now (s). Applies the watchdog.
  void step(double now);

  /// The telemetry packet for the current state; tick = milliseconds since the
  /// first step.
  protocol::TelemetryPacket telemetry() const;

  const protocol::ControlPacket& lastCommand() const { return last_command_; }
  bool watchdogStopped() const { return watchdog_stopped_; }
  std::uint64_t controlPackets() const { return control_packets_; }
  std::uint64_t malformedPackets() const { return malformed_packets_; }
  bool headlight() const { return headlight_; }
  std::uint64_t headlightToggles() const { return headlight_toggles_; }
  std::uint64_t mixedPackets() const { return mixed_packets_; }
  bool lastPacketMixed() const { return last_mixed_; }

  /// Commanded track speeds, API units (positive = forward).
  int rightTrackCommand() const;
  int leftTrackCommand() const;

  /// Ground-truth planar pose from the simulated track speeds (m, rad).
  double x() const { return x_; }
  double y() const { return y_; }
  double yaw() const { return yaw_; }

private:
  struct Joint
  {
    std::uint8_t device_id;
    double position;  // counts (joints) or mm (tracks)
    double min, max;  // counts; min == max means unbounded (tracks)
    double speed;     // counts/s (joints) or API units (tracks)
    double command;   // same unit as speed
  };

  void updateCommands();
  Joint& joint(std::uint8_t device_id);

  MockConfig config_;
  protocol::ControlPacket last_command_;
  std::array<Joint, protocol::kMaxMotors> joints_;
  double last_packet_time_ = -1e300;
  double start_time_ = 0.0, now_ = 0.0;
  bool started_ = false;
  bool watchdog_stopped_ = true;
  std::uint64_t control_packets_ = 0;
  std::uint64_t malformed_packets_ = 0;
  bool headlight_ = false, last_mixed_ = false;
  std::uint64_t headlight_toggles_ = 0, mixed_packets_ = 0;
  double x_ = 0.0, y_ = 0.0, yaw_ = 0.0;
};

}  // namespace mock
}  // namespace servosila_engineer
