// mock_robot's program without its main: the command line, and the server loop that
// puts a MockRobot behind a UDP socket (telemetry to whoever sent the last valid
// control packet, the optional CSV record and log). ROS-free; tests drive it on a
// free port with a stop flag.
#pragma once

#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <string>

#include "servosila_engineer/mock/mock_robot.h"
#include "servosila_engineer/transport/udp_socket.h"

namespace servosila_engineer
{
namespace mock
{
struct ServerOptions
{
  std::string address = "127.0.0.1";
  int port = 10000;               ///< 0: any free port (tests)
  double telemetry_period = 1.0;  ///< s, in (0, 60]
  double duration = 0.0;          ///< s; 0 runs until stopped
  bool log = false;               ///< print every decoded control packet
  std::string record_path;        ///< CSV of every decoded control packet ("" none)
  std::string motors_path;        ///< CSV of the motors' speeds and positions every 20 ms ("" none)
  MockConfig robot;
};

enum class ParseResult
{
  kRun,
  kHelp,   ///< --help: print usage() and exit 0
  kError,  ///< *error says what; exit 2
};

/// The command line (arguments with ":=", from roslaunch and rosrun, are ignored).
ParseResult parseOptions(int argc, const char* const* argv, ServerOptions* options, std::string* error);
const char* usage();

class MockServer
{
public:
  explicit MockServer(const ServerOptions& options);
  ~MockServer();
  MockServer(const MockServer&) = delete;
  MockServer& operator=(const MockServer&) = delete;

  /// Binds the socket and opens the record file: "" or why, naming the option.
  std::string open();
  /// Serves until *stop is set or the duration ends; log lines go to out, errors to err.
  /// The first telemetry packet goes out at once to a new operator, then every period.
  void run(const volatile std::sig_atomic_t* stop, std::FILE* out, std::FILE* err);
  /// As run(); no telemetry goes out while *mute is set (a lost downlink, for tests).
  void run(const volatile std::sig_atomic_t* stop, const volatile std::sig_atomic_t* mute, std::FILE* out,
           std::FILE* err);
  /// As run(), with an atomic flag (tests, from another thread).
  void run(const std::atomic<bool>& stop, std::FILE* out, std::FILE* err);

  transport::Endpoint localEndpoint() const { return socket_.localEndpoint(); }
  const MockRobot& robot() const { return robot_; }
  std::uint64_t telemetrySent() const { return telemetry_sent_; }
  /// The closing line: packets, malformed, telemetry sent, the pose.
  std::string summary() const;

private:
  template <typename Stop, typename Mute>
  void serve(const Stop& stopped, const Mute& muted, std::FILE* out, std::FILE* err);
  void recordMotors(double wall);
  void onControl(const transport::Endpoint& from, double wall, std::FILE* out, std::FILE* err);

  ServerOptions options_;
  MockRobot robot_;
  transport::UdpSocket socket_;
  std::FILE* record_ = nullptr;
  std::FILE* motors_ = nullptr;
  bool have_operator_ = false;
  transport::Endpoint operator_;
  std::uint64_t telemetry_sent_ = 0, headlight_toggles_ = 0;
};

}  // namespace mock
}  // namespace servosila_engineer
