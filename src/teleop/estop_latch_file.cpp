#include "servosila_engineer/teleop/estop_latch_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "servosila_engineer/common/durable_file.h"

namespace servosila_engineer
{
namespace teleop
{
namespace
{
std::string errnoText(const std::string& what, const std::string& path)
{
  return what + " " + path + ": " + std::strerror(errno);
}

}  // namespace

bool EStopLatchFile::read(LatchState* state, std::string* error) const
{
  *state = LatchState();
  const int fd = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  std::string text;
  bool ok = fd >= 0;
  if (!ok && errno == ENOENT)
    return true;  // never engaged here yet
  char buf[512];
  while (ok)
  {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR)
      continue;
    if (n < 0)
      ok = false;
    if (n <= 0 || text.size() > 4096)
      break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  if (!ok)
  {
    *error = errnoText("cannot read the e-stop latch file", path_) + ": read as engaged";
    if (fd >= 0)
      ::close(fd);
    state->engaged = true;
    state->reason = *error;
    return false;
  }
  ::close(fd);
  const std::string line = text.substr(0, text.find('\n'));
  if (line == "released")
    return true;
  if (line.rfind("engaged", 0) == 0 && (line.size() == 7 || line[7] == ' '))
  {
    state->engaged = true;
    state->reason = line.size() > 8 ? line.substr(8) : std::string("unknown");
    return true;
  }
  *error = "the e-stop latch file " + path_ + " holds neither 'engaged ...' nor 'released' ('" + line.substr(0, 60) +
           "'): read as engaged";
  state->engaged = true;
  state->reason = *error;
  return false;
}

std::string EStopLatchFile::write(const LatchState& state) const
{
  std::string reason = state.reason;
  for (char& c : reason)
    if (c == '\n' || c == '\r')
      c = ' ';
  return writeFileDurably(path_, state.engaged ? "engaged " + (reason.empty() ? std::string("unknown") : reason) + "\n"
                                               : std::string("released\n"));
}

}  // namespace teleop
}  // namespace servosila_engineer
