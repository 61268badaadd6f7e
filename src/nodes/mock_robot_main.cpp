// mock_robot: a simulated Servosila Engineer on a UDP socket (ROS-free).
// Run with --help for the options. Arguments containing ":=" (added by roslaunch
// and rosrun) are ignored.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iostream>
#include <string>

#include "servosila_engineer/mock/mock_robot.h"
#include "servosila_engineer/transport/udp_socket.h"

namespace
{
volatile std::sig_atomic_t g_stop = 0;

void onSignal(int)
{
  g_stop = 1;
}

double clockSeconds(clockid_t id)
{
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

const char* kUsage =
    "usage: mock_robot [options]\n"
    "  --address A               bind address (default 127.0.0.1)\n"
    "  --port P                  bind port, 1..65535 (default 10000)\n"
    "  --telemetry-period S      seconds between telemetry packets (default 1.0)\n"
    "  --watchdog S              stop all motors after S s without a control packet (default 1.0)\n"
    "  --control-frame-type N    expected control frame type id (default 1)\n"
    "  --telemetry-frame-type N  telemetry frame type id sent (default 2)\n"
    "  --linear-scale U          API units per m/s (default 72021.73913)\n"
    "  --angular-scale U         API units per rad/s (default 24000)\n"
    "  --track-width M           track separation in m (default 2*angular/linear scale)\n"
    "  --duration S              exit after S s (default 0 = run until SIGINT/SIGTERM)\n"
    "  --log                     print every decoded control packet\n"
    "  --record FILE             write every decoded control packet to FILE as CSV\n"
    "                            (wall-clock receive time, frame type, axis0..15, button0..15, double)\n";

bool parseNumber(const std::string& name, const char* text, double* out)
{
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0')
  {
    std::cerr << "mock_robot: " << name << " '" << text << "' is not a number\n";
    return false;
  }
  *out = v;
  return true;
}

bool parseFrameType(const std::string& name, const char* text, std::uint8_t* out)
{
  double v = 0;
  if (!parseNumber(name, text, &v) || !(v >= 0 && v <= 255) || v != std::floor(v))
  {
    std::cerr << "mock_robot: " << name << " must be an integer in 0..255\n";
    return false;
  }
  *out = static_cast<std::uint8_t>(v);
  return true;
}

}  // namespace

int main(int argc, char** argv)
{
  using servosila_engineer::mock::MockConfig;
  using servosila_engineer::mock::MockRobot;
  using servosila_engineer::transport::Endpoint;
  using servosila_engineer::transport::UdpSocket;

  std::string address = "127.0.0.1", record_path;
  double port = 10000, period = 1.0, duration = 0.0;
  bool log = false, track_width_given = false;
  MockConfig config;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a.find(":=") != std::string::npos)
    {
      continue;  // ROS remapping arguments from roslaunch / rosrun
    }
    if (a == "--help" || a == "-h")
    {
      std::cout << kUsage;
      return 0;
    }
    if (a == "--log")
    {
      log = true;
      continue;
    }
    if (i + 1 >= argc)
    {
      std::cerr << "mock_robot: unknown option or missing value: " << a << "\n" << kUsage;
      return 2;
    }
    const char* v = argv[++i];
    bool ok = true;
    if (a == "--address")
      address = v;
    else if (a == "--record")
      record_path = v;
    else if (a == "--port")
      ok = parseNumber(a, v, &port);
    else if (a == "--telemetry-period")
      ok = parseNumber(a, v, &period);
    else if (a == "--watchdog")
      ok = parseNumber(a, v, &config.watchdog);
    else if (a == "--duration")
      ok = parseNumber(a, v, &duration);
    else if (a == "--linear-scale")
      ok = parseNumber(a, v, &config.linear_scale);
    else if (a == "--angular-scale")
      ok = parseNumber(a, v, &config.angular_scale);
    else if (a == "--track-width")
      ok = track_width_given = parseNumber(a, v, &config.track_width);
    else if (a == "--control-frame-type")
      ok = parseFrameType(a, v, &config.control_frame_type);
    else if (a == "--telemetry-frame-type")
      ok = parseFrameType(a, v, &config.telemetry_frame_type);
    else
    {
      std::cerr << "mock_robot: unknown option " << a << "\n" << kUsage;
      return 2;
    }
    if (!ok)
    {
      return 2;
    }
  }
  if (!track_width_given)
  {
    config.track_width = 2.0 * config.angular_scale / config.linear_scale;
  }
  if (!(port >= 1 && port <= 65535) || port != std::floor(port))
  {
    std::cerr << "mock_robot: --port " << port << " must be an integer in 1..65535\n";
    return 2;
  }
  if (!(period > 0.0 && period <= 60.0))
  {
    std::cerr << "mock_robot: --telemetry-period " << period << " must be in (0, 60] s\n";
    return 2;
  }
  if (!(duration >= 0.0))
  {
    std::cerr << "mock_robot: --duration " << duration << " must be >= 0\n";
    return 2;
  }
  const std::string config_error = servosila_engineer::mock::validate(config);
  if (!config_error.empty())
  {
    std::cerr << "mock_robot: " << config_error << "\n";
    return 2;
  }

  Endpoint local;
  std::string err = servosila_engineer::transport::resolveIPv4(address, static_cast<std::uint16_t>(port), &local);
  UdpSocket socket;
  if (err.empty())
  {
    err = socket.open(local);
  }
  if (!err.empty())
  {
    std::cerr << "mock_robot: --address " << address << " --port " << port << ": " << err << "\n";
    return 1;
  }
  FILE* record = nullptr;
  if (!record_path.empty())
  {
    record = std::fopen(record_path.c_str(), "w");
    if (record == nullptr)
    {
      std::cerr << "mock_robot: --record " << record_path << ": " << std::strerror(errno) << "\n";
      return 1;
    }
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::printf("mock_robot: listening on %s, telemetry every %.3f s, watchdog %.3f s\n", local.toString().c_str(),
              period, config.watchdog);
  std::fflush(stdout);

  MockRobot robot(config);
  const double start = clockSeconds(CLOCK_MONOTONIC);
  double next_telemetry = start + period;
  bool have_operator = false, was_stopped = true;
  Endpoint operator_endpoint;
  std::uint64_t telemetry_sent = 0, headlight_toggles = 0;
  std::uint8_t buffer[2048];
  robot.step(start);
  while (!g_stop)
  {
    double now = clockSeconds(CLOCK_MONOTONIC);
    if (duration > 0.0 && now - start >= duration)
    {
      break;
    }
    // Wake for the next telemetry packet, and at least every 20 ms for the physics.
    const int timeout_ms = static_cast<int>(std::max(0.0, std::min(0.02, next_telemetry - now)) * 1000.0) + 1;
    std::size_t len = 0;
    Endpoint from;
    const auto status = socket.receive(buffer, sizeof(buffer), &len, &from, timeout_ms, &err);
    now = clockSeconds(CLOCK_MONOTONIC);
    robot.step(now);
    if (status == UdpSocket::RecvStatus::kData)
    {
      const double wall = clockSeconds(CLOCK_REALTIME);
      if (robot.handleDatagram(buffer, std::min(len, sizeof(buffer)), now, &err))
      {
        operator_endpoint = from;
        have_operator = true;
        const auto& c = robot.lastCommand();
        if (robot.lastPacketMixed())
          std::fprintf(stderr, "mock_robot: error: packet #%llu from %s mixes drive and arm modes (%llu so far)\n",
                       static_cast<unsigned long long>(robot.controlPackets()), from.toString().c_str(),
                       static_cast<unsigned long long>(robot.mixedPackets()));
        if (c.buttons[1] != 0 && robot.headlightToggles() != headlight_toggles)
        {
          headlight_toggles = robot.headlightToggles();
          std::printf("mock_robot: headlight %s\n", robot.headlight() ? "on" : "off");
          std::fflush(stdout);
        }
        if (record != nullptr)
        {
          std::fprintf(record, "%.6f,%d", wall, c.frame_type);
          for (auto x : c.axes)
            std::fprintf(record, ",%d", x);
          for (auto x : c.buttons)
            std::fprintf(record, ",%d", x);
          std::fprintf(record, ",%g\n", c.video_bitrate);
          std::fflush(record);
        }
        if (log)
        {
          std::printf("control from %s: axis0=%d axis1=%d -> tracks right=%d left=%d", from.toString().c_str(),
                      c.axes[0], c.axes[1], robot.rightTrackCommand(), robot.leftTrackCommand());
          for (std::size_t i = 2; i < c.axes.size(); ++i)
            if (c.axes[i] != 0)
              std::printf(" axis%zu=%d", i, c.axes[i]);
          for (std::size_t i = 0; i < c.buttons.size(); ++i)
            if (c.buttons[i] != 0)
              std::printf(" button%zu=%d", i, c.buttons[i]);
          std::printf("\n");
          std::fflush(stdout);
        }
      }
      else
      {
        std::fprintf(stderr, "mock_robot: malformed datagram #%llu from %s: %s\n",
                     static_cast<unsigned long long>(robot.malformedPackets()), from.toString().c_str(), err.c_str());
      }
    }
    else if (status == UdpSocket::RecvStatus::kError)
    {
      std::fprintf(stderr, "mock_robot: %s\n", err.c_str());
    }
    if (robot.watchdogStopped() != was_stopped)
    {
      was_stopped = robot.watchdogStopped();
      if (was_stopped)
        std::printf("mock_robot: no control packet for %.3f s: all motors stopped\n", config.watchdog);
      else
        std::printf("mock_robot: control packets from %s\n", operator_endpoint.toString().c_str());
      std::fflush(stdout);
    }
    if (now >= next_telemetry)
    {
      next_telemetry += period * std::max(1.0, std::floor((now - next_telemetry) / period) + 1.0);
      if (have_operator)
      {
        const auto bytes = servosila_engineer::protocol::encodeTelemetry(robot.telemetry());
        err = socket.sendTo(operator_endpoint, bytes.data(), bytes.size());
        if (err.empty())
          ++telemetry_sent;
        else
          std::fprintf(stderr, "mock_robot: telemetry: %s\n", err.c_str());
      }
    }
  }
  if (record != nullptr)
  {
    std::fclose(record);
  }
  std::printf(
      "mock_robot: %llu control packets, %llu malformed, %llu telemetry packets sent; pose x=%.3f m "
      "y=%.3f m yaw=%.1f deg\n",
      static_cast<unsigned long long>(robot.controlPackets()),
      static_cast<unsigned long long>(robot.malformedPackets()), static_cast<unsigned long long>(telemetry_sent),
      robot.x(), robot.y(), robot.yaw() * 180.0 / M_PI);
  return 0;
}
