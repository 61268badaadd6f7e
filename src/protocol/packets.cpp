#include "servosila_engineer/protocol/packets.h"

#include <cstring>
#include <sstream>

namespace servosila_engineer
{
namespace protocol
{
namespace
{
// Little-endian byte writer over a fixed buffer. Callers size the buffer from the
// layout constants, so every put stays in bounds by construction.
class Writer
{
public:
  explicit Writer(std::uint8_t* out) : out_(out) {}

  template <typename U>
  void putUnsigned(U v)
  {
    for (std::size_t i = 0; i < sizeof(U); ++i)
    {
      out_[pos_++] = static_cast<std::uint8_t>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFFu);
    }
  }
  void put8(std::uint8_t v) { out_[pos_++] = v; }
  void put16(std::int16_t v) { putUnsigned(static_cast<std::uint16_t>(v)); }
  void putDouble(double v)
  {
    std::uint64_t bits = 0;
    static_assert(sizeof(bits) == sizeof(v), "IEEE-754 double expected");
    std::memcpy(&bits, &v, sizeof(bits));
    putUnsigned(bits);
  }

private:
  std::uint8_t* out_;
  std::size_t pos_ = 0;
};

// Little-endian reader; the decoders check the total length before reading, so a
// reader is only ever created over a buffer of the full packet size.
class Reader
{
public:
  explicit Reader(const std::uint8_t* in) : in_(in) {}

  template <typename U>
  U getUnsigned()
  {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(U); ++i)
    {
      v |= static_cast<std::uint64_t>(in_[pos_++]) << (8 * i);
    }
    return static_cast<U>(v);
  }
  std::uint8_t get8() { return in_[pos_++]; }
  std::int16_t get16() { return static_cast<std::int16_t>(getUnsigned<std::uint16_t>()); }
  double getDouble()
  {
    const std::uint64_t bits = getUnsigned<std::uint64_t>();
    double v = 0.0;
    std::memcpy(&v, &bits, sizeof(v));
    return v;
  }

private:
  const std::uint8_t* in_;
  std::size_t pos_ = 0;
};

void putMotor(Writer& w, const MotorState& m)
{
  w.put8(m.device_id);
  w.put8(m.state);
  w.put8(m.mode);
  w.putUnsigned(m.position);
  w.put16(m.speed);
  w.put16(m.amps);
  w.putUnsigned(m.status_bits);
  w.putUnsigned(m.position_command);
  w.put16(m.speed_command);
  w.put16(m.amps_command);
  w.put8(m.fault_detected);
  w.putUnsigned(m.faults_counter);
}

MotorState getMotor(Reader& r)
{
  MotorState m;
  m.device_id = r.get8();
  m.state = r.get8();
  m.mode = r.get8();
  m.position = r.getUnsigned<std::uint32_t>();
  m.speed = r.get16();
  m.amps = r.get16();
  m.status_bits = r.getUnsigned<std::uint16_t>();
  m.position_command = r.getUnsigned<std::uint32_t>();
  m.speed_command = r.get16();
  m.amps_command = r.get16();
  m.fault_detected = r.get8();
  m.faults_counter = r.getUnsigned<std::uint16_t>();
  return m;
}

template <typename T>
Decoded<T> fail(DecodeError error, const std::string& reason)
{
  Decoded<T> d;
  d.error = error;
  d.reason = reason;
  return d;
}

template <typename T>
Decoded<T> checkHeader(const char* what, const std::uint8_t* data, std::size_t len, std::size_t expected_len,
                       std::uint8_t expected_frame_type, bool* ok)
{
  *ok = false;
  if (len != expected_len || data == nullptr)
  {
    std::ostringstream s;
    s << what << " packet: length " << (data == nullptr ? 0 : len) << " bytes, expected " << expected_len;
    return fail<T>(DecodeError::kWrongLength, s.str());
  }
  if (data[0] != expected_frame_type)
  {
    std::ostringstream s;
    s << what << " packet: frame type id " << static_cast<int>(data[0]) << " at byte 0, expected "
      << static_cast<int>(expected_frame_type);
    return fail<T>(DecodeError::kWrongFrameType, s.str());
  }
  *ok = true;
  return Decoded<T>{};
}

}  // namespace

bool ControlPacket::operator==(const ControlPacket& o) const
{
  // Compare the double bit for bit, so that a NaN round-trips as "equal".
  std::uint64_t a = 0, b = 0;
  std::memcpy(&a, &video_bitrate, sizeof a);
  std::memcpy(&b, &o.video_bitrate, sizeof b);
  return frame_type == o.frame_type && axes == o.axes && buttons == o.buttons && a == b;
}

bool MotorState::operator==(const MotorState& o) const
{
  return device_id == o.device_id && state == o.state && mode == o.mode && position == o.position && speed == o.speed &&
         amps == o.amps && status_bits == o.status_bits && position_command == o.position_command &&
         speed_command == o.speed_command && amps_command == o.amps_command && fault_detected == o.fault_detected &&
         faults_counter == o.faults_counter;
}

bool TelemetryPacket::operator==(const TelemetryPacket& o) const
{
  return frame_type == o.frame_type && tick == o.tick && motor_count == o.motor_count && motors == o.motors;
}

std::array<std::uint8_t, kControlPacketSize> encodeControl(const ControlPacket& packet)
{
  std::array<std::uint8_t, kControlPacketSize> out{};
  Writer w(out.data());
  w.put8(packet.frame_type);
  for (std::int16_t a : packet.axes)
  {
    w.put16(a);
  }
  for (std::uint8_t b : packet.buttons)
  {
    w.put8(b);
  }
  w.putDouble(packet.video_bitrate);
  return out;
}

std::array<std::uint8_t, kTelemetryPacketSize> encodeTelemetry(const TelemetryPacket& packet)
{
  std::array<std::uint8_t, kTelemetryPacketSize> out{};
  Writer w(out.data());
  w.put8(packet.frame_type);
  w.putUnsigned(packet.tick);
  w.put8(packet.motor_count);
  for (const MotorState& m : packet.motors)
  {
    putMotor(w, m);
  }
  // The remaining 25 bytes stay zero.
  return out;
}

Decoded<ControlPacket> decodeControl(const std::uint8_t* data, std::size_t len, std::uint8_t expected_frame_type)
{
  bool ok = false;
  Decoded<ControlPacket> d =
      checkHeader<ControlPacket>("control", data, len, kControlPacketSize, expected_frame_type, &ok);
  if (!ok)
  {
    return d;
  }
  Reader r(data);
  d.value.frame_type = r.get8();
  for (std::int16_t& a : d.value.axes)
  {
    a = r.get16();
  }
  for (std::uint8_t& b : d.value.buttons)
  {
    b = r.get8();
  }
  d.value.video_bitrate = r.getDouble();
  return d;
}

Decoded<TelemetryPacket> decodeTelemetry(const std::uint8_t* data, std::size_t len, std::uint8_t expected_frame_type)
{
  bool ok = false;
  Decoded<TelemetryPacket> d =
      checkHeader<TelemetryPacket>("telemetry", data, len, kTelemetryPacketSize, expected_frame_type, &ok);
  if (!ok)
  {
    return d;
  }
  Reader r(data);
  d.value.frame_type = r.get8();
  d.value.tick = r.getUnsigned<std::uint64_t>();
  d.value.motor_count = r.get8();
  if (d.value.motor_count > kMaxMotors)
  {
    std::ostringstream s;
    s << "telemetry packet: motor count " << static_cast<int>(d.value.motor_count) << " at byte 9, at most "
      << kMaxMotors;
    return fail<TelemetryPacket>(DecodeError::kTooManyMotors, s.str());
  }
  for (MotorState& m : d.value.motors)
  {
    m = getMotor(r);
  }
  return d;
}

const char* toString(DecodeError error)
{
  switch (error)
  {
    case DecodeError::kNone:
      return "none";
    case DecodeError::kWrongLength:
      return "wrong length";
    case DecodeError::kWrongFrameType:
      return "wrong frame type";
    case DecodeError::kTooManyMotors:
      return "too many motors";
  }
  return "unknown";
}

std::string deviceName(std::uint8_t device_id)
{
  switch (device_id)
  {
    case 2:
      return "gripper";
    case 3:
      return "gripper_rotation";
    case 4:
      return "elbow";
    case 5:
      return "neck";
    case 6:
      return "shoulder";
    case 7:
      return "waist";
    case 8:
      return "right_track";
    case 9:
      return "left_track";
    case 10:
      return "flippers";
    default:
      return std::string();
  }
}

const std::vector<std::uint8_t>& knownDeviceIds()
{
  static const std::vector<std::uint8_t> ids{2, 3, 4, 5, 6, 7, 8, 9, 10};
  return ids;
}

}  // namespace protocol
}  // namespace servosila_engineer
