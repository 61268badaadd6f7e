#include "servosila_engineer/mock/mock_server.h"
#include "servosila_engineer/common/clock.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace servosila_engineer
{
namespace mock
{
namespace
{
bool parseNumber(const std::string& name, const char* text, double* out, std::string* error)
{
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0')
  {
    *error = name + " '" + text + "' is not a number";
    return false;
  }
  *out = v;
  return true;
}

bool parseInteger(const std::string& name, const char* text, double lo, double hi, double* out, std::string* error)
{
  if (!parseNumber(name, text, out, error))
    return false;
  if (!(*out >= lo && *out <= hi) || *out != std::floor(*out))
  {
    char range[64];
    std::snprintf(range, sizeof range, "%.0f..%.0f", lo, hi);
    *error = name + " " + text + " must be an integer in " + range;
    return false;
  }
  return true;
}

// One value-taking option; false with *error if the value is bad or the name unknown.
bool setOption(const std::string& a, const char* v, ServerOptions* o, bool* width_given, std::string* error)
{
  double x = 0.0;
  MockConfig& c = o->robot;
  if (a == "--address")
    o->address = v;
  else if (a == "--record")
    o->record_path = v;
  else if (a == "--record-motors")
    o->motors_path = v;
  else if (a == "--port")
  {
    if (!parseInteger(a, v, 1, 65535, &x, error))
      return false;
    o->port = static_cast<int>(x);
  }
  else if (a == "--telemetry-period")
    return parseNumber(a, v, &o->telemetry_period, error);
  else if (a == "--watchdog")
    return parseNumber(a, v, &c.watchdog, error);
  else if (a == "--duration")
    return parseNumber(a, v, &o->duration, error);
  else if (a == "--linear-scale")
    return parseNumber(a, v, &c.linear_scale, error);
  else if (a == "--angular-scale")
    return parseNumber(a, v, &c.angular_scale, error);
  else if (a == "--track-width")
    return (*width_given = parseNumber(a, v, &c.track_width, error));
  else if (a == "--control-frame-type" || a == "--telemetry-frame-type")
  {
    if (!parseInteger(a, v, 0, 255, &x, error))
      return false;
    (a == "--control-frame-type" ? c.control_frame_type : c.telemetry_frame_type) = static_cast<std::uint8_t>(x);
  }
  else
  {
    *error = "unknown option " + a;
    return false;
  }
  return true;
}

}  // namespace

const char* usage()
{
  return "usage: mock_robot [options]\n"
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
         "                            (wall-clock receive time, frame type, axis0..15, button0..15, double)\n"
         "  --record-motors FILE      write what the motors do to FILE as CSV every 20 ms (wall-clock time,\n"
         "                            then speed and position of device ids 1..10; speeds as in the telemetry)\n"
         "Signals: SIGUSR1 mutes the telemetry (a lost downlink), SIGUSR2 resumes it.\n";
}

ParseResult parseOptions(int argc, const char* const* argv, ServerOptions* o, std::string* error)
{
  *o = ServerOptions();
  bool width_given = false;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a.find(":=") != std::string::npos)
      continue;  // ROS remapping arguments from roslaunch / rosrun
    if (a == "--help" || a == "-h")
      return ParseResult::kHelp;
    if (a == "--log")
    {
      o->log = true;
      continue;
    }
    if (i + 1 >= argc)
    {
      *error = "unknown option or missing value: " + a;
      return ParseResult::kError;
    }
    if (!setOption(a, argv[++i], o, &width_given, error))
      return ParseResult::kError;
  }
  if (!width_given)
    o->robot.track_width = 2.0 * o->robot.angular_scale / o->robot.linear_scale;
  if (!(o->telemetry_period > 0.0 && o->telemetry_period <= 60.0))
    *error = "--telemetry-period " + std::to_string(o->telemetry_period) + " must be in (0, 60] s";
  else if (!(o->duration >= 0.0))
    *error = "--duration " + std::to_string(o->duration) + " must be >= 0";
  else
    *error = validate(o->robot);
  return error->empty() ? ParseResult::kRun : ParseResult::kError;
}

MockServer::MockServer(const ServerOptions& options) : options_(options), robot_(options.robot) {}

MockServer::~MockServer()
{
  if (record_ != nullptr)
    std::fclose(record_);
  if (motors_ != nullptr)
    std::fclose(motors_);
}

std::string MockServer::open()
{
  transport::Endpoint local;
  std::string err = transport::resolveIPv4(options_.address, static_cast<std::uint16_t>(options_.port), &local);
  if (err.empty())
    err = socket_.open(local);
  if (!err.empty())
    return "--address " + options_.address + " --port " + std::to_string(options_.port) + ": " + err;
  if (!options_.record_path.empty())
  {
    record_ = std::fopen(options_.record_path.c_str(), "w");
    if (record_ == nullptr)
      return "--record " + options_.record_path + ": " + std::strerror(errno);
  }
  if (!options_.motors_path.empty())
  {
    motors_ = std::fopen(options_.motors_path.c_str(), "w");
    if (motors_ == nullptr)
      return "--record-motors " + options_.motors_path + ": " + std::strerror(errno);
  }
  return "";
}

void MockServer::run(const volatile std::sig_atomic_t* stop, std::FILE* out, std::FILE* err)
{
  serve([stop] { return *stop != 0; }, [] { return false; }, out, err);
}

void MockServer::run(const volatile std::sig_atomic_t* stop, const volatile std::sig_atomic_t* mute, std::FILE* out,
                     std::FILE* err)
{
  serve([stop] { return *stop != 0; }, [mute] { return *mute != 0; }, out, err);
}

void MockServer::recordMotors(double wall)
{
  const protocol::TelemetryPacket t = robot_.telemetry();
  std::fprintf(motors_, "%.6f", wall);
  for (std::uint8_t id = 1; id <= 10; ++id)
  {
    int speed = 0;
    std::uint32_t position = 0;
    for (std::size_t i = 0; i < t.motor_count; ++i)
      if (t.motors[i].device_id == id)
      {
        speed = t.motors[i].speed;
        position = t.motors[i].position;
      }
    std::fprintf(motors_, ",%d,%u", speed, position);
  }
  std::fprintf(motors_, "\n");
  std::fflush(motors_);
}

void MockServer::run(const std::atomic<bool>& stop, std::FILE* out, std::FILE* err)
{
  serve([&stop] { return stop.load(); }, [] { return false; }, out, err);
}

template <typename Stop, typename Mute>
void MockServer::serve(const Stop& stopped, const Mute& muted, std::FILE* out, std::FILE* err)
{
  const double period = options_.telemetry_period;
  std::fprintf(out, "mock_robot: listening on %s, telemetry every %.3f s, watchdog %.3f s\n",
               socket_.localEndpoint().toString().c_str(), period, options_.robot.watchdog);
  std::fflush(out);
  const double start = monotonicSeconds();
  double next_telemetry = start + period;
  bool was_stopped = true;
  std::uint8_t buffer[2048];
  std::string error;
  robot_.step(start);
  double next_motors = start;
  bool was_muted = false;
  while (!stopped())
  {
    double now = monotonicSeconds();
    if (options_.duration > 0.0 && now - start >= options_.duration)
      break;
    // Wake for the next telemetry packet, and at least every 20 ms for the physics.
    const int timeout_ms = static_cast<int>(std::max(0.0, std::min(0.02, next_telemetry - now)) * 1000.0) + 1;
    std::size_t len = 0;
    transport::Endpoint from;
    const auto status = socket_.receive(buffer, sizeof(buffer), &len, &from, timeout_ms, &error);
    now = monotonicSeconds();
    robot_.step(now);
    if (status == transport::UdpSocket::RecvStatus::kData)
    {
      const double wall = realtimeSeconds();
      const bool new_operator = !have_operator_ || from != operator_;
      if (robot_.handleDatagram(buffer, std::min(len, sizeof(buffer)), now, &error))
      {
        onControl(from, wall, out, err);
        if (new_operator)
          next_telemetry = now;  // the first telemetry at once: the operator's link comes up
      }
      else
        std::fprintf(err, "mock_robot: malformed datagram #%llu from %s: %s\n",
                     static_cast<unsigned long long>(robot_.malformedPackets()), from.toString().c_str(),
                     error.c_str());
    }
    else if (status == transport::UdpSocket::RecvStatus::kError)
    {
      std::fprintf(err, "mock_robot: %s\n", error.c_str());
    }
    if (robot_.watchdogStopped() != was_stopped)
    {
      was_stopped = robot_.watchdogStopped();
      if (was_stopped)
        std::fprintf(out, "mock_robot: no control packet for %.3f s: all motors stopped\n", options_.robot.watchdog);
      else
        std::fprintf(out, "mock_robot: control packets from %s\n", operator_.toString().c_str());
      std::fflush(out);
    }
    if (motors_ != nullptr && now >= next_motors)
    {
      recordMotors(realtimeSeconds());
      next_motors = now + 0.02;
    }
    if (muted() != was_muted)
    {
      was_muted = muted();
      std::fprintf(out, "mock_robot: telemetry %s\n", was_muted ? "muted (SIGUSR1)" : "resumed (SIGUSR2)");
      std::fflush(out);
    }
    if (now < next_telemetry)
      continue;
    next_telemetry += period * std::max(1.0, std::floor((now - next_telemetry) / period) + 1.0);
    if (!have_operator_ || was_muted)
      continue;
    const auto bytes = protocol::encodeTelemetry(robot_.telemetry());
    error = socket_.sendTo(operator_, bytes.data(), bytes.size());
    if (error.empty())
      ++telemetry_sent_;
    else
      std::fprintf(err, "mock_robot: telemetry: %s\n", error.c_str());
  }
}

void MockServer::onControl(const transport::Endpoint& from, double wall, std::FILE* out, std::FILE* err)
{
  operator_ = from;
  have_operator_ = true;
  const auto& c = robot_.lastCommand();
  if (robot_.lastPacketMixed())
    std::fprintf(err, "mock_robot: error: packet #%llu from %s mixes drive and arm modes (%llu so far)\n",
                 static_cast<unsigned long long>(robot_.controlPackets()), from.toString().c_str(),
                 static_cast<unsigned long long>(robot_.mixedPackets()));
  if (c.buttons[1] != 0 && robot_.headlightToggles() != headlight_toggles_)
  {
    headlight_toggles_ = robot_.headlightToggles();
    std::fprintf(out, "mock_robot: headlight %s\n", robot_.headlight() ? "on" : "off");
    std::fflush(out);
  }
  if (record_ != nullptr)
  {
    std::fprintf(record_, "%.6f,%d", wall, c.frame_type);
    for (auto x : c.axes)
      std::fprintf(record_, ",%d", x);
    for (auto x : c.buttons)
      std::fprintf(record_, ",%d", x);
    std::fprintf(record_, ",%g\n", c.video_bitrate);
    std::fflush(record_);
  }
  if (!options_.log)
    return;
  std::fprintf(out, "control from %s: axis0=%d axis1=%d -> tracks right=%d left=%d", from.toString().c_str(), c.axes[0],
               c.axes[1], robot_.rightTrackCommand(), robot_.leftTrackCommand());
  for (std::size_t i = 2; i < c.axes.size(); ++i)
    if (c.axes[i] != 0)
      std::fprintf(out, " axis%zu=%d", i, c.axes[i]);
  for (std::size_t i = 0; i < c.buttons.size(); ++i)
    if (c.buttons[i] != 0)
      std::fprintf(out, " button%zu=%d", i, c.buttons[i]);
  std::fprintf(out, "\n");
  std::fflush(out);
}

std::string MockServer::summary() const
{
  char s[256];
  std::snprintf(s, sizeof s,
                "mock_robot: %llu control packets, %llu malformed, %llu telemetry packets sent; pose x=%.3f m "
                "y=%.3f m yaw=%.1f deg",
                static_cast<unsigned long long>(robot_.controlPackets()),
                static_cast<unsigned long long>(robot_.malformedPackets()),
                static_cast<unsigned long long>(telemetry_sent_), robot_.x(), robot_.y(), robot_.yaw() * 180.0 / M_PI);
  return s;
}

}  // namespace mock
}  // namespace servosila_engineer
