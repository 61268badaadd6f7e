// mock_robot: a simulated Servosila Engineer on a UDP socket (ROS-free; MockServer).
// Run with --help for the options. Arguments containing ":=" (added by roslaunch
// and rosrun) are ignored.
#include <csignal>
#include <cstdio>
#include <string>

#include "servosila_engineer/mock/mock_server.h"

namespace
{
volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_mute = 0;
}  // namespace

int main(int argc, char** argv)
{
  namespace m = servosila_engineer::mock;
  m::ServerOptions options;
  std::string error;
  switch (m::parseOptions(argc, argv, &options, &error))
  {
    case m::ParseResult::kHelp:
      std::fputs(m::usage(), stdout);
      return 0;
    case m::ParseResult::kError:
      std::fprintf(stderr, "mock_robot: %s\n%s", error.c_str(), m::usage());
      return 2;
    case m::ParseResult::kRun:
      break;
  }
  m::MockServer server(options);
  error = server.open();
  if (!error.empty())
  {
    std::fprintf(stderr, "mock_robot: %s\n", error.c_str());
    return 1;
  }
  std::signal(SIGINT, [](int) { g_stop = 1; });
  std::signal(SIGTERM, [](int) { g_stop = 1; });
  std::signal(SIGUSR1, [](int) { g_mute = 1; });
  std::signal(SIGUSR2, [](int) { g_mute = 0; });
  server.run(&g_stop, &g_mute, stdout, stderr);
  std::printf("%s\n", server.summary().c_str());
  return 0;
}
