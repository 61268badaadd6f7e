// The UDP transport on real loopback sockets and the mock robot's simulation.
// No roscore.
#include <gtest/gtest.h>

#include <vector>

#include "servosila_engineer/mock/mock_robot.h"
#include "servosila_engineer/protocol/si_conversion.h"
#include "servosila_engineer/transport/udp_socket.h"

using namespace servosila_engineer;
using transport::Endpoint;
using transport::UdpSocket;

namespace
{
Endpoint loopback(std::uint16_t port)
{
  Endpoint e;
  EXPECT_EQ(transport::resolveIPv4("127.0.0.1", port, &e), "");
  return e;
}

std::vector<std::uint8_t> bytesOf(const protocol::ControlPacket& p)
{
  const auto a = protocol::encodeControl(p);
  return std::vector<std::uint8_t>(a.begin(), a.end());
}

const protocol::MotorState* findMotor(const protocol::TelemetryPacket& t, std::uint8_t id)
{
  for (std::size_t i = 0; i < t.motor_count; ++i)
    if (t.motors[i].device_id == id)
      return &t.motors[i];
  return nullptr;
}

}  // namespace

TEST(UdpSocket, LoopbackExchange)
{
  UdpSocket a, b;
  ASSERT_EQ(a.open(loopback(0)), "");
  ASSERT_EQ(b.open(loopback(0)), "");
  const Endpoint ea = a.localEndpoint(), eb = b.localEndpoint();
  EXPECT_NE(ea.port, 0);
  const std::uint8_t msg[3] = {1, 2, 3};
  ASSERT_EQ(a.sendTo(eb, msg, sizeof(msg)), "");
  std::uint8_t buf[16];
  std::size_t len = 0;
  Endpoint from;
  std::string err;
  ASSERT_EQ(b.receive(buf, sizeof(buf), &len, &from, 1000, &err), UdpSocket::RecvStatus::kData) << err;
  EXPECT_EQ(len, 3u);
  EXPECT_EQ(from, ea);
  EXPECT_EQ(buf[2], 3);
}

TEST(UdpSocket, TimeoutAndTruncation)
{
  UdpSocket a, b;
  ASSERT_EQ(a.open(loopback(0)), "");
  ASSERT_EQ(b.open(loopback(0)), "");
  std::uint8_t buf[8];
  std::size_t len = 0;
  Endpoint from;
  std::string err;
  EXPECT_EQ(b.receive(buf, sizeof(buf), &len, &from, 20, &err), UdpSocket::RecvStatus::kTimeout);
  std::vector<std::uint8_t> big(300, 7);
  ASSERT_EQ(a.sendTo(b.localEndpoint(), big.data(), big.size()), "");
  ASSERT_EQ(b.receive(buf, sizeof(buf), &len, &from, 1000, &err), UdpSocket::RecvStatus::kData);
  EXPECT_EQ(len, 300u);  // the real length, though only 8 bytes were stored
}

TEST(UdpSocket, ErrorsNameTheEndpoint)
{
  UdpSocket a, b;
  ASSERT_EQ(a.open(loopback(0)), "");
  const std::string e = b.open(a.localEndpoint());
  EXPECT_NE(e.find("bind(127.0.0.1:" + std::to_string(a.localEndpoint().port) + ")"), std::string::npos) << e;
  EXPECT_FALSE(b.isOpen());
  Endpoint x;
  EXPECT_NE(transport::resolveIPv4("no.such.host.invalid", 1, &x), "");
  UdpSocket closed;
  EXPECT_NE(closed.sendTo(loopback(1), nullptr, 0).find("not open"), std::string::npos);
}

TEST(MockRobot, DriveForwardAndTurn)
{
  mock::MockRobot robot{mock::MockConfig{}};
  robot.step(0.0);
  protocol::DriveUnits u = protocol::toDriveUnits(0.3, 0.0, protocol::SpeedScaling{});
  auto bytes = bytesOf(protocol::makeDrivePacket(u, protocol::DriveMapping{}));
  std::string err;
  ASSERT_TRUE(robot.handleDatagram(bytes.data(), bytes.size(), 0.0, &err)) << err;
  EXPECT_EQ(robot.rightTrackCommand(), 21607);
  EXPECT_EQ(robot.leftTrackCommand(), 21607);
  for (int i = 1; i <= 100; ++i)
  {
    robot.step(0.01 * i);
    if (i % 50 == 0)
    {
      ASSERT_TRUE(robot.handleDatagram(bytes.data(), bytes.size(), 0.01 * i, &err));
    }
  }
  // ~0.3 m in 1 s less the acceleration ramp; straight ahead.
  EXPECT_GT(robot.x(), 0.25);
  EXPECT_LT(robot.x(), 0.31);
  EXPECT_NEAR(robot.y(), 0.0, 1e-9);
  const auto t = robot.telemetry();
  ASSERT_EQ(t.motor_count, 10);
  const auto* right = findMotor(t, 8);
  ASSERT_NE(right, nullptr);
  EXPECT_EQ(right->speed, 21607);
  EXPECT_GT(right->position, 250u);  // mm of track travel
  // Left turn in place: the right track forward, the left back.
  u = protocol::toDriveUnits(0.0, 0.5, protocol::SpeedScaling{});
  bytes = bytesOf(protocol::makeDrivePacket(u, protocol::DriveMapping{}));
  ASSERT_TRUE(robot.handleDatagram(bytes.data(), bytes.size(), 1.0, &err));
  EXPECT_EQ(robot.rightTrackCommand(), 12000);
  EXPECT_EQ(robot.leftTrackCommand(), -12000);
  const double yaw0 = robot.yaw();
  for (int i = 1; i <= 50; ++i)
    robot.step(1.0 + 0.01 * i);
  EXPECT_GT(robot.yaw(), yaw0 + 0.1);  // counter-clockwise
}

TEST(MockRobot, WatchdogStopsEverything)
{
  mock::MockConfig cfg;
  cfg.watchdog = 1.0;
  mock::MockRobot robot(cfg);
  robot.step(0.0);
  EXPECT_TRUE(robot.watchdogStopped());
  protocol::ControlPacket p;
  p.axes[1] = -20000;
  p.axes[4] = -10000;
  const auto bytes = bytesOf(p);
  std::string err;
  ASSERT_TRUE(robot.handleDatagram(bytes.data(), bytes.size(), 0.0, &err));
  robot.step(0.9);
  EXPECT_FALSE(robot.watchdogStopped());
  EXPECT_EQ(robot.rightTrackCommand(), 20000);
  robot.step(1.01);
  EXPECT_TRUE(robot.watchdogStopped());
  EXPECT_EQ(robot.rightTrackCommand(), 0);
  for (const auto& m : robot.telemetry().motors)
    EXPECT_EQ(m.speed_command, 0) << "device " << int(m.device_id);
}

TEST(MockRobot, ArmModeMovesJointsNotTracks)
{
  mock::MockRobot robot{mock::MockConfig{}};
  robot.step(0.0);
  const auto before = robot.telemetry();
  protocol::ControlPacket p;
  p.buttons[9] = 1;  // arm mode
  p.axes[0] = 32767;
  p.axes[1] = -32767;
  p.buttons[3] = 1;  // close gripper
  const auto bytes = bytesOf(p);
  std::string err;
  ASSERT_TRUE(robot.handleDatagram(bytes.data(), bytes.size(), 0.0, &err));
  EXPECT_EQ(robot.rightTrackCommand(), 0);
  robot.step(0.5);
  const auto after = robot.telemetry();
  EXPECT_LT(findMotor(after, 7)->position, findMotor(before, 7)->position);  // waist
  EXPECT_GT(findMotor(after, 6)->position, findMotor(before, 6)->position);  // shoulder
  EXPECT_LT(findMotor(after, 2)->position, findMotor(before, 2)->position);  // gripper closing
  EXPECT_EQ(findMotor(after, 8)->position, findMotor(before, 8)->position);  // tracks still
}

TEST(MockRobot, JointsStayInRange)
{
  mock::MockRobot robot{mock::MockConfig{}};
  protocol::ControlPacket p;
  p.axes[4] = 32767;  // elbow and neck down, for a long time
  const auto bytes = bytesOf(p);
  std::string err;
  for (int i = 0; i < 200; ++i)
  {
    ASSERT_TRUE(robot.handleDatagram(bytes.data(), bytes.size(), 0.1 * i, &err));
    robot.step(0.1 * i);
  }
  const auto t = robot.telemetry();
  EXPECT_EQ(findMotor(t, 4)->position, 23500u);  // elbow at its lower bound
  EXPECT_EQ(findMotor(t, 5)->position, 7900u);   // neck
}

TEST(MockRobot, MalformedCounted)
{
  mock::MockRobot robot{mock::MockConfig{}};
  std::string err;
  const std::uint8_t junk[5] = {1, 2, 3, 4, 5};
  EXPECT_FALSE(robot.handleDatagram(junk, sizeof(junk), 0.0, &err));
  EXPECT_NE(err.find("length 5"), std::string::npos) << err;
  auto bytes = bytesOf(protocol::ControlPacket{});
  bytes[0] = 2;
  EXPECT_FALSE(robot.handleDatagram(bytes.data(), bytes.size(), 0.0, &err));
  EXPECT_NE(err.find("frame type"), std::string::npos) << err;
  EXPECT_EQ(robot.malformedPackets(), 2u);
  EXPECT_EQ(robot.controlPackets(), 0u);
  EXPECT_TRUE(robot.watchdogStopped());
}

TEST(MockRobot, TelemetryRoundTripsThroughDecoder)
{
  mock::MockRobot robot{mock::MockConfig{}};
  robot.step(0.0);
  robot.step(1.234);
  const auto t = robot.telemetry();
  EXPECT_EQ(t.tick, 1234u);
  const auto bytes = protocol::encodeTelemetry(t);
  const auto d = protocol::decodeTelemetry(bytes.data(), bytes.size());
  ASSERT_TRUE(d.ok()) << d.reason;
  EXPECT_EQ(d.value, t);
}

TEST(MockRobot, ConfigValidation)
{
  mock::MockConfig c;
  EXPECT_EQ(mock::validate(c), "");
  c.watchdog = 0;
  EXPECT_NE(mock::validate(c).find("watchdog"), std::string::npos);
}

// mock_robot's program (MockServer): the command line, and the server on a real socket.
#include <atomic>
#include <cstdio>
#include <fstream>
#include <thread>

#include "servosila_engineer/mock/mock_server.h"

namespace
{
mock::ParseResult parse(std::vector<const char*> args, mock::ServerOptions* o, std::string* e)
{
  args.insert(args.begin(), "mock_robot");
  return mock::parseOptions(static_cast<int>(args.size()), args.data(), o, e);
}
}  // namespace

TEST(MockServer, TheCommandLine)
{
  mock::ServerOptions o;
  std::string e;
  ASSERT_EQ(
      parse({"--port", "15555", "--telemetry-period", "0.2", "__name:=mock", "--log", "--watchdog", "0.5"}, &o, &e),
      mock::ParseResult::kRun)
      << e;
  EXPECT_EQ(o.port, 15555);
  EXPECT_DOUBLE_EQ(o.telemetry_period, 0.2);
  EXPECT_DOUBLE_EQ(o.robot.watchdog, 0.5);
  EXPECT_TRUE(o.log);
  EXPECT_EQ(parse({"--help"}, &o, &e), mock::ParseResult::kHelp);
  EXPECT_EQ(parse({"--port", "70000"}, &o, &e), mock::ParseResult::kError);
  EXPECT_NE(e.find("--port 70000 must be an integer in 1..65535"), std::string::npos) << e;
  EXPECT_EQ(parse({"--port", "x"}, &o, &e), mock::ParseResult::kError);
  EXPECT_NE(e.find("is not a number"), std::string::npos) << e;
  EXPECT_EQ(parse({"--telemetry-period", "0"}, &o, &e), mock::ParseResult::kError);
  EXPECT_NE(e.find("--telemetry-period"), std::string::npos) << e;
  EXPECT_EQ(parse({"--bogus", "1"}, &o, &e), mock::ParseResult::kError);
  EXPECT_NE(e.find("unknown option --bogus"), std::string::npos) << e;
  EXPECT_EQ(parse({"--record"}, &o, &e), mock::ParseResult::kError);
  EXPECT_NE(e.find("missing value"), std::string::npos) << e;
  EXPECT_EQ(parse({"--control-frame-type", "256"}, &o, &e), mock::ParseResult::kError);
  EXPECT_EQ(parse({"--linear-scale", "-1"}, &o, &e), mock::ParseResult::kError) << "validate(MockConfig)";
}

TEST(MockServer, AnswersAnOperatorWithTelemetryAndRecordsItsPackets)
{
  mock::ServerOptions o;
  o.port = 0;  // any free port
  o.telemetry_period = 0.05;
  o.record_path = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") + "/mock_server_test.csv";
  mock::MockServer server(o);
  ASSERT_EQ(server.open(), "");
  std::atomic<bool> stop{false};
  std::FILE* devnull = std::fopen("/dev/null", "w");
  std::thread t([&] { server.run(stop, devnull, devnull); });

  UdpSocket op;
  ASSERT_EQ(op.open(loopback(0)), "");
  protocol::ControlPacket forward;
  forward.axes[1] = -20000;
  const auto bytes = bytesOf(forward);
  bool moving = false;
  std::uint8_t buf[2048];
  for (int i = 0; i < 100 && !moving; ++i)  // bounded: at most ~2 s
  {
    ASSERT_EQ(op.sendTo(server.localEndpoint(), bytes.data(), bytes.size()), "");
    std::size_t len = 0;
    Endpoint from;
    std::string err;
    if (op.receive(buf, sizeof buf, &len, &from, 20, &err) != UdpSocket::RecvStatus::kData)
      continue;
    const auto tel = protocol::decodeTelemetry(buf, len);
    ASSERT_TRUE(tel.ok()) << tel.reason;
    const protocol::MotorState* right = findMotor(tel.value, 8);
    ASSERT_NE(right, nullptr);
    moving = right->speed > 0;
  }
  stop = true;
  t.join();
  std::fclose(devnull);
  EXPECT_TRUE(moving) << "no telemetry with the right track moving forward";
  EXPECT_GE(server.robot().controlPackets(), 1u);
  EXPECT_GE(server.telemetrySent(), 1u);
  EXPECT_NE(server.summary().find("control packets"), std::string::npos);
  std::ifstream rec(o.record_path);
  std::string line;
  ASSERT_TRUE(static_cast<bool>(std::getline(rec, line))) << "nothing recorded in " << o.record_path;
  EXPECT_NE(line.find(",1,0,-20000,"), std::string::npos) << line;  // frame type 1, axis0 0, axis1 -20000
  std::remove(o.record_path.c_str());

  mock::ServerOptions bad;
  bad.record_path = "/nonexistent/dir/x.csv";
  bad.port = 0;
  EXPECT_NE(mock::MockServer(bad).open().find("--record /nonexistent/dir/x.csv"), std::string::npos);
}
