// Golden vectors, round trips and the decoder's bounds. No roscore.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "servosila_engineer/protocol/packets.h"

using namespace servosila_engineer::protocol;

namespace
{
std::vector<std::uint8_t> readGolden(const std::string& name)
{
  std::ifstream f(std::string(SERVOSILA_TEST_DATA) + "/" + name, std::ios::binary);
  EXPECT_TRUE(f.good()) << "cannot open test/data/" << name;
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// The same formulas as test/data/make_golden.py.
TelemetryPacket goldenTelemetry(std::uint8_t count)
{
  TelemetryPacket t;
  t.frame_type = 2;
  t.tick = 0x0102030405060708ULL;
  t.motor_count = count;
  for (int i = 0; i < 10; ++i)
  {
    MotorState& m = t.motors[static_cast<std::size_t>(i)];
    m.device_id = static_cast<std::uint8_t>(i + 1);
    m.state = static_cast<std::uint8_t>(0x10 + i);
    m.mode = static_cast<std::uint8_t>(0x20 + i);
    m.position = static_cast<std::uint32_t>(0x01020304ULL * static_cast<unsigned>(i + 1));
    m.speed = static_cast<std::int16_t>(-1000 * (i + 1));
    m.amps = static_cast<std::int16_t>(100 * i - 300);
    m.status_bits = static_cast<std::uint16_t>(0x8000 | i);
    m.position_command = 0xF0000000u + static_cast<unsigned>(i);
    m.speed_command = static_cast<std::int16_t>(32767 - i);
    m.amps_command = static_cast<std::int16_t>(-32768 + i);
    m.fault_detected = static_cast<std::uint8_t>(i % 2);
    m.faults_counter = static_cast<std::uint16_t>(0xFF00 + i);
  }
  return t;
}

template <std::size_t N>
std::vector<std::uint8_t> toVector(const std::array<std::uint8_t, N>& a)
{
  return std::vector<std::uint8_t>(a.begin(), a.end());
}

}  // namespace

TEST(Protocol, Sizes)
{
  EXPECT_EQ(encodeControl(ControlPacket{}).size(), 57u);
  EXPECT_EQ(encodeTelemetry(TelemetryPacket{}).size(), 275u);
  EXPECT_EQ(kTelemetryUnusedOffset, 250u);
}

TEST(Protocol, GoldenControlForward)
{
  ControlPacket p;
  p.axes[1] = -21607;
  EXPECT_EQ(toVector(encodeControl(p)), readGolden("control_forward_0.3.bin"));
  const auto bytes = readGolden("control_forward_0.3.bin");
  // Little-endian: -21607 = 0xAB99 at bytes 3..4.
  ASSERT_EQ(bytes.size(), 57u);
  EXPECT_EQ(bytes[3], 0x99);
  EXPECT_EQ(bytes[4], 0xAB);
}

TEST(Protocol, GoldenControlLeft)
{
  ControlPacket p;
  p.axes[0] = -12000;
  EXPECT_EQ(toVector(encodeControl(p)), readGolden("control_left_0.5.bin"));
}

TEST(Protocol, GoldenControlAllFields)
{
  ControlPacket p;
  p.frame_type = 7;
  for (int i = 0; i < 16; ++i)
  {
    p.axes[static_cast<std::size_t>(i)] = static_cast<std::int16_t>((i - 8) * 4095);
    p.buttons[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i % 3);
  }
  p.video_bitrate = 1.5;
  const auto golden = readGolden("control_all_fields.bin");
  EXPECT_EQ(toVector(encodeControl(p)), golden);
  const auto d = decodeControl(golden.data(), golden.size(), 7);
  ASSERT_TRUE(d.ok()) << d.reason;
  EXPECT_EQ(d.value, p);
  EXPECT_EQ(d.value.axes[0], -32760);
  EXPECT_EQ(d.value.buttons[2], 2);
  EXPECT_DOUBLE_EQ(d.value.video_bitrate, 1.5);
}

TEST(Protocol, GoldenTelemetry)
{
  for (std::uint8_t count : {std::uint8_t(10), std::uint8_t(3)})
  {
    const auto golden = readGolden(count == 10 ? "telemetry_full.bin" : "telemetry_three_motors.bin");
    const TelemetryPacket expected = goldenTelemetry(count);
    EXPECT_EQ(toVector(encodeTelemetry(expected)), golden);
    const auto d = decodeTelemetry(golden.data(), golden.size());
    ASSERT_TRUE(d.ok()) << d.reason;
    EXPECT_EQ(d.value, expected);
    EXPECT_EQ(d.value.tick, 0x0102030405060708ULL);
    EXPECT_EQ(d.value.motors[9].device_id, 10);
    EXPECT_EQ(d.value.motors[9].faults_counter, 0xFF09);
    EXPECT_EQ(d.value.motors[1].fault_detected, 1);
    EXPECT_EQ(d.value.motors[0].amps_command, -32768);
  }
}

TEST(Protocol, ControlRoundTripRandom)
{
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> i16(-32768, 32767), u8(0, 255);
  std::uniform_real_distribution<double> dbl(-1e6, 1e6);
  for (int n = 0; n < 1000; ++n)
  {
    ControlPacket p;
    p.frame_type = static_cast<std::uint8_t>(u8(rng));
    for (auto& a : p.axes)
      a = static_cast<std::int16_t>(i16(rng));
    for (auto& b : p.buttons)
      b = static_cast<std::uint8_t>(u8(rng));
    p.video_bitrate = dbl(rng);
    const auto bytes = encodeControl(p);
    const auto d = decodeControl(bytes.data(), bytes.size(), p.frame_type);
    ASSERT_TRUE(d.ok()) << d.reason;
    ASSERT_EQ(d.value, p);
  }
}

TEST(Protocol, TelemetryRoundTripRandom)
{
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::uint32_t> u32;
  for (int n = 0; n < 1000; ++n)
  {
    TelemetryPacket t;
    t.frame_type = static_cast<std::uint8_t>(u32(rng));
    t.tick = (static_cast<std::uint64_t>(u32(rng)) << 32) | u32(rng);
    t.motor_count = static_cast<std::uint8_t>(u32(rng) % 11);
    for (auto& m : t.motors)
    {
      m.device_id = static_cast<std::uint8_t>(u32(rng));
      m.state = static_cast<std::uint8_t>(u32(rng));
      m.mode = static_cast<std::uint8_t>(u32(rng));
      m.position = u32(rng);
      m.speed = static_cast<std::int16_t>(u32(rng));
      m.amps = static_cast<std::int16_t>(u32(rng));
      m.status_bits = static_cast<std::uint16_t>(u32(rng));
      m.position_command = u32(rng);
      m.speed_command = static_cast<std::int16_t>(u32(rng));
      m.amps_command = static_cast<std::int16_t>(u32(rng));
      m.fault_detected = static_cast<std::uint8_t>(u32(rng));
      m.faults_counter = static_cast<std::uint16_t>(u32(rng));
    }
    const auto bytes = encodeTelemetry(t);
    const auto d = decodeTelemetry(bytes.data(), bytes.size(), t.frame_type);
    ASSERT_TRUE(d.ok()) << d.reason;
    ASSERT_EQ(d.value, t);
  }
}

TEST(Protocol, DecoderEveryLength)
{
  // A buffer exactly as long as the claimed length, so ASan would see any overread.
  const auto golden_t = readGolden("telemetry_full.bin");
  const auto golden_c = readGolden("control_all_fields.bin");
  for (std::size_t len = 0; len <= 400; ++len)
  {
    std::vector<std::uint8_t> buf(len, 0);
    for (std::size_t i = 0; i < len; ++i)
    {
      buf[i] = i < golden_t.size() ? golden_t[i] : 0xAA;
    }
    const auto t = decodeTelemetry(len ? buf.data() : nullptr, len);
    if (len == 275)
    {
      EXPECT_TRUE(t.ok()) << t.reason;
    }
    else
    {
      EXPECT_EQ(t.error, DecodeError::kWrongLength) << "len " << len;
      EXPECT_NE(t.reason.find(std::to_string(len)), std::string::npos) << t.reason;
      EXPECT_NE(t.reason.find("275"), std::string::npos) << t.reason;
    }
    for (std::size_t i = 0; i < len; ++i)
    {
      buf[i] = i < golden_c.size() ? golden_c[i] : 0x55;
    }
    const auto c = decodeControl(len ? buf.data() : nullptr, len, 7);
    if (len == 57)
    {
      EXPECT_TRUE(c.ok()) << c.reason;
    }
    else
    {
      EXPECT_EQ(c.error, DecodeError::kWrongLength) << "len " << len;
      EXPECT_NE(c.reason.find("57"), std::string::npos) << c.reason;
    }
  }
}

TEST(Protocol, NullBuffer)
{
  EXPECT_EQ(decodeTelemetry(nullptr, 275).error, DecodeError::kWrongLength);
  EXPECT_EQ(decodeControl(nullptr, 57).error, DecodeError::kWrongLength);
}

TEST(Protocol, WrongFrameType)
{
  auto golden = readGolden("telemetry_full.bin");
  for (int ft = 0; ft < 256; ++ft)
  {
    golden[0] = static_cast<std::uint8_t>(ft);
    const auto d = decodeTelemetry(golden.data(), golden.size(), 2);
    if (ft == 2)
    {
      EXPECT_TRUE(d.ok());
    }
    else
    {
      EXPECT_EQ(d.error, DecodeError::kWrongFrameType);
      EXPECT_NE(d.reason.find("frame type id " + std::to_string(ft)), std::string::npos) << d.reason;
    }
  }
  // Configurable: the same bytes decode with the matching expected id.
  golden[0] = 9;
  EXPECT_TRUE(decodeTelemetry(golden.data(), golden.size(), 9).ok());
  auto control = readGolden("control_forward_0.3.bin");
  EXPECT_EQ(decodeControl(control.data(), control.size(), 2).error, DecodeError::kWrongFrameType);
  EXPECT_TRUE(decodeControl(control.data(), control.size(), 1).ok());
}

TEST(Protocol, MotorCount)
{
  auto golden = readGolden("telemetry_full.bin");
  for (int n = 0; n < 256; ++n)
  {
    golden[9] = static_cast<std::uint8_t>(n);
    const auto d = decodeTelemetry(golden.data(), golden.size());
    if (n <= 10)
    {
      ASSERT_TRUE(d.ok()) << d.reason;
      EXPECT_EQ(d.value.motor_count, n);
    }
    else
    {
      EXPECT_EQ(d.error, DecodeError::kTooManyMotors);
      EXPECT_NE(d.reason.find("motor count " + std::to_string(n)), std::string::npos) << d.reason;
    }
  }
}

TEST(Protocol, UnusedBytesIgnoredAndZeroOnEncode)
{
  auto golden = readGolden("telemetry_full.bin");
  for (std::size_t i = kTelemetryUnusedOffset; i < kTelemetryPacketSize; ++i)
  {
    EXPECT_EQ(golden[i], 0);
    golden[i] = 0xEE;
  }
  const auto d = decodeTelemetry(golden.data(), golden.size());
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.value, goldenTelemetry(10));
}

TEST(Protocol, DeviceNames)
{
  EXPECT_EQ(deviceName(2), "gripper");
  EXPECT_EQ(deviceName(3), "gripper_rotation");
  EXPECT_EQ(deviceName(4), "elbow");
  EXPECT_EQ(deviceName(5), "neck");
  EXPECT_EQ(deviceName(6), "shoulder");
  EXPECT_EQ(deviceName(7), "waist");
  EXPECT_EQ(deviceName(8), "right_track");
  EXPECT_EQ(deviceName(9), "left_track");
  EXPECT_EQ(deviceName(10), "flippers");
  EXPECT_EQ(deviceName(1), "");
  EXPECT_EQ(deviceName(11), "");
  EXPECT_EQ(knownDeviceIds().size(), 9u);
}

TEST(Protocol, ErrorNames)
{
  EXPECT_STREQ(toString(DecodeError::kWrongLength), "wrong length");
  EXPECT_STREQ(toString(DecodeError::kWrongFrameType), "wrong frame type");
  EXPECT_STREQ(toString(DecodeError::kTooManyMotors), "too many motors");
}
