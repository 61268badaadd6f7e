// A virtual Xbox 360-style pad made through /dev/uinput (the kernel's uinput module),
// for the gamepad tests in the V4L2 test machine: the kernel creates a real
// /dev/input/eventN for it, so the reader under test sees what a USB pad gives.
// plug() creates the device, unplug() destroys it (as pulling the cable does).
#pragma once

#include <fcntl.h>
#include <linux/uinput.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>

namespace servosila_test
{
class UinputPad
{
public:
  ~UinputPad() { unplug(); }

  /// "" on success, else why.
  std::string plug(const char* name = "Servosila test pad (uinput)")
  {
    if (fd_ >= 0)
      return "";
    fd_ = ::open("/dev/uinput", O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0)
      return std::string("/dev/uinput: ") + std::strerror(errno) + " (modprobe uinput?)";
    bool ok = ::ioctl(fd_, UI_SET_EVBIT, EV_KEY) == 0 && ::ioctl(fd_, UI_SET_EVBIT, EV_ABS) == 0 &&
              ::ioctl(fd_, UI_SET_EVBIT, EV_SYN) == 0;
    const int buttons[] = {BTN_SOUTH,  BTN_EAST,  BTN_NORTH, BTN_WEST,   BTN_TL,    BTN_TR,
                           BTN_SELECT, BTN_START, BTN_MODE,  BTN_THUMBL, BTN_THUMBR};
    for (int b : buttons)
      ok = ok && ::ioctl(fd_, UI_SET_KEYBIT, b) == 0;
    const int sticks[] = {ABS_X, ABS_Y, ABS_RX, ABS_RY};
    const int triggers[] = {ABS_Z, ABS_RZ};
    for (int a : sticks)
      ok = ok && setupAxis(a, -32768, 32767);
    for (int a : triggers)
      ok = ok && setupAxis(a, 0, 255);
    uinput_setup setup{};
    setup.id.bustype = BUS_USB;
    setup.id.vendor = 0x045e;  // as an Xbox 360 pad reports itself
    setup.id.product = 0x028e;
    std::strncpy(setup.name, name, UINPUT_MAX_NAME_SIZE - 1);
    ok = ok && ::ioctl(fd_, UI_DEV_SETUP, &setup) == 0 && ::ioctl(fd_, UI_DEV_CREATE) == 0;
    if (!ok)
    {
      std::string why = std::string("uinput setup: ") + std::strerror(errno);
      ::close(fd_);
      fd_ = -1;
      return why;
    }
    return "";
  }

  void unplug()
  {
    if (fd_ < 0)
      return;
    ::ioctl(fd_, UI_DEV_DESTROY);
    ::close(fd_);
    fd_ = -1;
  }

  bool plugged() const { return fd_ >= 0; }

  /// A stick: -1..1 (ABS_X, ABS_Y, ABS_RX, ABS_RY), or a trigger: 0..1 (ABS_Z, ABS_RZ).
  void axis(int code, double value)
  {
    const bool trigger = code == ABS_Z || code == ABS_RZ;
    const long v = trigger ? std::lround(value * 255.0) : std::lround(value < 0 ? value * 32768.0 : value * 32767.0);
    send(EV_ABS, code, static_cast<int>(v));
    send(EV_SYN, SYN_REPORT, 0);
  }
  void button(int code, bool down)
  {
    send(EV_KEY, code, down ? 1 : 0);
    send(EV_SYN, SYN_REPORT, 0);
  }

private:
  bool setupAxis(int code, int min, int max)
  {
    uinput_abs_setup a{};
    a.code = static_cast<__u16>(code);
    a.absinfo.minimum = min;
    a.absinfo.maximum = max;
    return ::ioctl(fd_, UI_SET_ABSBIT, code) == 0 && ::ioctl(fd_, UI_ABS_SETUP, &a) == 0;
  }
  void send(int type, int code, int value)
  {
    if (fd_ < 0)
      return;
    input_event e{};
    e.type = static_cast<__u16>(type);
    e.code = static_cast<__u16>(code);
    e.value = value;
    if (::write(fd_, &e, sizeof(e)) != static_cast<ssize_t>(sizeof(e)))
    {
      // A full queue loses the event, as a real pad's would be dropped; the tests wait
      // for the state they expect, so a loss shows as a failure, not silently.
    }
  }

  int fd_ = -1;
};

}  // namespace servosila_test
