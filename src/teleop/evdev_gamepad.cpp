#include "servosila_engineer/teleop/evdev_gamepad.h"

#include <dirent.h>
#include <fcntl.h>
#include <linux/input.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

namespace servosila_engineer
{
namespace teleop
{
namespace
{
// evdev codes in the joystick API's order (gamepad.h).
constexpr int kAxisCodes[kNumPadAxes] = {ABS_X, ABS_Y, ABS_Z, ABS_RX, ABS_RY, ABS_RZ};
constexpr int kButtonCodes[kNumPadButtons] = {BTN_SOUTH,  BTN_EAST,  BTN_NORTH, BTN_WEST,   BTN_TL,    BTN_TR,
                                              BTN_SELECT, BTN_START, BTN_MODE,  BTN_THUMBL, BTN_THUMBR};

constexpr std::size_t kLongBits = sizeof(unsigned long) * 8;
bool testBit(const std::vector<unsigned long>& bits, int bit)
{
  const auto b = static_cast<std::size_t>(bit);
  return b / kLongBits < bits.size() && ((bits[b / kLongBits] >> (b % kLongBits)) & 1UL) != 0;
}

std::vector<unsigned long> bitsOf(int fd, int type, int max)
{
  std::vector<unsigned long> bits(static_cast<std::size_t>(max) / kLongBits + 1, 0UL);
  if (::ioctl(fd, EVIOCGBIT(type, bits.size() * sizeof(unsigned long)), bits.data()) < 0)
    std::fill(bits.begin(), bits.end(), 0UL);
  return bits;
}

bool isTrigger(std::size_t axis)
{
  return axis == kPadLeftTrigger || axis == kPadRightTrigger;
}

}  // namespace

EvdevGamepad::EvdevGamepad(const std::string& device, double rescan_period)
    : device_(device), rescan_period_(rescan_period)
{
}

EvdevGamepad::~EvdevGamepad()
{
  close();
}

void EvdevGamepad::close()
{
  if (fd_ >= 0)
    ::close(fd_);
  fd_ = -1;
  dropping_ = false;
  path_.clear();
  name_.clear();
  state_ = PadState();  // the press counts start again at the next connection
}

std::string EvdevGamepad::probe(const std::string& path, std::string* why)
{
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0)
  {
    *why = path + ": cannot open (" + std::strerror(errno) + ")";
    return "";
  }
  char name[256] = {0};
  if (::ioctl(fd, EVIOCGNAME(sizeof(name) - 1), name) < 0)
  {
    *why = path + ": not an evdev device (EVIOCGNAME: " + std::strerror(errno) + ")";
    ::close(fd);
    return "";
  }
  const auto keys = bitsOf(fd, EV_KEY, KEY_MAX);
  const auto abs = bitsOf(fd, EV_ABS, ABS_MAX);
  ::close(fd);
  if (!testBit(abs, ABS_X) || !testBit(abs, ABS_Y) || !testBit(keys, BTN_SOUTH))
  {
    *why = path + " (" + name + "): not a game pad (no ABS_X/ABS_Y sticks or no BTN_SOUTH button)";
    return "";
  }
  return name[0] ? std::string(name) : std::string("unnamed pad");
}

bool EvdevGamepad::tryOpen(const std::string& path)
{
  std::string why;
  const std::string name = probe(path, &why);
  if (name.empty())
  {
    error_ = why;
    return false;
  }
  fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0)
  {
    error_ = path + ": cannot open (" + std::strerror(errno) + ")";
    return false;
  }
  path_ = path;
  name_ = name;
  error_.clear();
  for (std::size_t a = 0; a < kNumPadAxes; ++a)
  {
    input_absinfo info{};
    ranges_[a] = AxisRange();
    if (::ioctl(fd_, EVIOCGABS(kAxisCodes[a]), &info) == 0 && info.maximum > info.minimum)
    {
      ranges_[a].min = info.minimum;
      ranges_[a].max = info.maximum;
    }
    else if (isTrigger(a))
    {
      ranges_[a].min = 0;
      ranges_[a].max = 255;
    }
  }
  readAll();
  return true;
}

bool EvdevGamepad::openAny()
{
  if (!device_.empty())
    return tryOpen(device_);
  DIR* dir = ::opendir("/dev/input");
  if (!dir)
  {
    error_ = std::string("/dev/input: cannot list (") + std::strerror(errno) + ")";
    return false;
  }
  std::vector<std::string> paths;
  while (const dirent* e = ::readdir(dir))
    if (std::strncmp(e->d_name, "event", 5) == 0)
      paths.push_back(std::string("/dev/input/") + e->d_name);
  ::closedir(dir);
  // event2 before event10.
  std::sort(paths.begin(), paths.end(),
            [](const std::string& a, const std::string& b)
            { return a.size() != b.size() ? a.size() < b.size() : a < b; });
  std::string last_why = paths.empty() ? "no /dev/input/event* devices" : "";
  for (const std::string& p : paths)
  {
    if (tryOpen(p))
      return true;
    last_why = error_;
  }
  error_ = "no game pad found (last: " + last_why + ")";
  return false;
}

void EvdevGamepad::readAll()
{
  // The whole state from the device: after opening, and after SYN_DROPPED.
  const auto keys = [this]
  {
    std::vector<unsigned long> bits(KEY_MAX / kLongBits + 1, 0UL);
    if (::ioctl(fd_, EVIOCGKEY(bits.size() * sizeof(unsigned long)), bits.data()) < 0)
      std::fill(bits.begin(), bits.end(), 0UL);
    return bits;
  }();
  const auto presses = state_.presses;  // kept across a SYN_DROPPED re-read
  state_ = PadState();
  state_.connected = true;
  state_.presses = presses;
  for (std::size_t b = 0; b < kNumPadButtons; ++b)
    state_.buttons[b] = testBit(keys, kButtonCodes[b]);
  for (std::size_t a = 0; a < kNumPadAxes; ++a)
  {
    input_absinfo info{};
    if (::ioctl(fd_, EVIOCGABS(kAxisCodes[a]), &info) == 0)
    {
      input_event e{};
      e.type = EV_ABS;
      e.code = static_cast<__u16>(kAxisCodes[a]);
      e.value = info.value;
      handle(e);
    }
  }
}

void EvdevGamepad::handle(const input_event& e)
{
  if (e.type == EV_KEY)
  {
    for (std::size_t b = 0; b < kNumPadButtons; ++b)
      if (kButtonCodes[b] == e.code)
      {
        if (e.value == 1 && !state_.buttons[b])
          ++state_.presses[b];
        state_.buttons[b] = e.value != 0;  // 2 (auto-repeat) is still down
      }
  }
  else if (e.type == EV_ABS)
  {
    for (std::size_t a = 0; a < kNumPadAxes; ++a)
    {
      if (kAxisCodes[a] != e.code)
        continue;
      const double lo = ranges_[a].min, hi = ranges_[a].max;
      const double unit = (static_cast<double>(e.value) - lo) / (hi - lo);  // 0..1
      state_.axes[a] = std::max(isTrigger(a) ? 0.0 : -1.0, std::min(1.0, isTrigger(a) ? unit : 2.0 * unit - 1.0));
    }
  }
}

bool EvdevGamepad::read(bool* changed)
{
  input_event events[64];
  for (;;)
  {
    const ssize_t n = ::read(fd_, events, sizeof(events));
    if (n < 0)
    {
      if (errno == EINTR)
        continue;
      if (errno == EAGAIN)
        return true;
      error_ = path_ + ": " + std::strerror(errno) + " (unplugged?)";
      return false;
    }
    if (n == 0)
      return true;
    const std::size_t count = static_cast<std::size_t>(n) / sizeof(input_event);
    for (std::size_t i = 0; i < count; ++i)
    {
      const input_event& e = events[i];
      if (e.type == EV_SYN && e.code == SYN_DROPPED)
      {
        // The kernel's queue overflowed: what follows up to the next SYN_REPORT is
        // discarded, then the whole state is read from the device (evdev's rule).
        dropping_ = true;
      }
      else if (dropping_)
      {
        if (e.type == EV_SYN && e.code == SYN_REPORT)
        {
          dropping_ = false;
          readAll();
          *changed = true;
        }
      }
      else if (e.type == EV_KEY || e.type == EV_ABS)
      {
        const PadState before = state_;
        handle(e);
        *changed = *changed || before.axes != state_.axes || before.buttons != state_.buttons ||
                   before.presses != state_.presses;
      }
    }
  }
}

bool EvdevGamepad::poll(int timeout_ms, double now)
{
  bool changed = false;
  if (fd_ < 0)
  {
    if (now - last_scan_ >= rescan_period_)
    {
      last_scan_ = now;
      if (openAny())
        return true;
    }
    if (timeout_ms > 0)
      ::usleep(static_cast<useconds_t>(std::min(timeout_ms, 50)) * 1000U);
    return false;
  }
  pollfd p{fd_, POLLIN, 0};
  const int r = ::poll(&p, 1, std::max(0, timeout_ms));
  if (r > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (p.revents & POLLIN) == 0)
  {
    error_ = path_ + ": the device went away";
    close();
    return true;
  }
  if (r > 0 && !read(&changed))
  {
    const std::string why = error_;
    close();
    error_ = why;
    return true;
  }
  return changed;
}

}  // namespace teleop
}  // namespace servosila_engineer
