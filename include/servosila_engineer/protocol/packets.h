// Servosila Engineer UDP protocol: the 57-byte control packet and the 275-byte
// telemetry packet (paper Tables 1-3, motor slot completed from the lab's public
// client code; see ../shared/spec/servosila.md).
//
// ROS-free. All multi-byte fields are little-endian and the layout is packed;
// encoding and decoding go byte by byte, so the code does not depend on the host's
// byte order or on struct padding. Decoding never reads outside the given buffer
// and never throws: every failure is a DecodeError with a human-readable reason.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace protocol
{
constexpr std::size_t kControlPacketSize = 57;
constexpr std::size_t kTelemetryPacketSize = 275;
constexpr std::size_t kMotorSlotSize = 24;
constexpr std::size_t kNumAxes = 16;
constexpr std::size_t kNumButtons = 16;
constexpr std::size_t kMaxMotors = 10;
/// Offset of the 25 unused trailing bytes of a telemetry packet.
constexpr std::size_t kTelemetryUnusedOffset = 10 + kMaxMotors * kMotorSlotSize;

/// Frame type ids used by the lab's clients; both are configurable everywhere.
constexpr std::uint8_t kDefaultControlFrameType = 1;
constexpr std::uint8_t kDefaultTelemetryFrameType = 2;

/// Operator -> robot, sent every 200 ms by the stock clients.
struct ControlPacket
{
  std::uint8_t frame_type = kDefaultControlFrameType;
  std::array<std::int16_t, kNumAxes> axes{};        ///< game-pad stick values
  std::array<std::uint8_t, kNumButtons> buttons{};  ///< game-pad buttons, 0 or 1
  double video_bitrate = 0.0;                       ///< "video bit rate / telemetry"; the clients send 0.0

  bool operator==(const ControlPacket& o) const;
  bool operator!=(const ControlPacket& o) const { return !(*this == o); }
};

/// One 24-byte motor slot of the telemetry packet. Units are the robot's raw ones.
struct MotorState
{
  std::uint8_t device_id = 0;  ///< 2 gripper .. 10 flippers, see deviceName()
  std::uint8_t state = 0;
  std::uint8_t mode = 0;
  std::uint32_t position = 0;  ///< encoder counts
  std::int16_t speed = 0;
  std::int16_t amps = 0;
  std::uint16_t status_bits = 0;
  std::uint32_t position_command = 0;
  std::int16_t speed_command = 0;
  std::int16_t amps_command = 0;
  std::uint8_t fault_detected = 0;
  std::uint16_t faults_counter = 0;

  bool operator==(const MotorState& o) const;
  bool operator!=(const MotorState& o) const { return !(*this == o); }
};

/// Robot -> operator, about once a second.
struct TelemetryPacket
{
  std::uint8_t frame_type = kDefaultTelemetryFrameType;
  std::uint64_t tick = 0;
  std::uint8_t motor_count = 0;  ///< valid slots, 0..kMaxMotors
  /// All ten slots as they are on the wire; only the first motor_count are valid.
  std::array<MotorState, kMaxMotors> motors{};

  bool operator==(const TelemetryPacket& o) const;
  bool operator!=(const TelemetryPacket& o) const { return !(*this == o); }
};

enum class DecodeError
{
  kNone = 0,
  kWrongLength,
  kWrongFrameType,
  kTooManyMotors,
};

/// Result of a decode: either a value, or an error code with a reason naming the
/// offending field and values.
template <typename T>
struct Decoded
{
  T value{};
  DecodeError error = DecodeError::kNone;
  std::string reason;

  bool ok() const { return error == DecodeError::kNone; }
  explicit operator bool() const { return ok(); }
};

/// Writes exactly kControlPacketSize bytes.
std::array<std::uint8_t, kControlPacketSize> encodeControl(const ControlPacket& packet);

/// Writes exactly kTelemetryPacketSize bytes, the 25 unused bytes zero.
/// motor_count is written as given (the encoder does not judge it).
std::array<std::uint8_t, kTelemetryPacketSize> encodeTelemetry(const TelemetryPacket& packet);

/// Decodes a control packet; len must be kControlPacketSize and the first byte
/// expected_frame_type. data may be null when len is 0.
Decoded<ControlPacket> decodeControl(const std::uint8_t* data, std::size_t len,
                                     std::uint8_t expected_frame_type = kDefaultControlFrameType);

/// Decodes a telemetry packet; len must be kTelemetryPacketSize, the first byte
/// expected_frame_type and the motor count at most kMaxMotors.
Decoded<TelemetryPacket> decodeTelemetry(const std::uint8_t* data, std::size_t len,
                                         std::uint8_t expected_frame_type = kDefaultTelemetryFrameType);

/// Human-readable name of a DecodeError ("wrong length", ...).
const char* toString(DecodeError error);

/// Joint name of a device id as the lab's clients number them: 2 gripper,
/// 3 gripper_rotation, 4 elbow, 5 neck, 6 shoulder, 7 waist, 8 right_track,
/// 9 left_track, 10 flippers. Returns an empty string for any other id.
std::string deviceName(std::uint8_t device_id);

/// Device ids 2..10, in that order.
const std::vector<std::uint8_t>& knownDeviceIds();

}  // namespace protocol
}  // namespace servosila_engineer
