// A game pad read through the Linux evdev API (/dev/input/event*), hot-pluggable,
// without ROS or Qt. Not thread-safe: one thread polls it.
//  - device "" takes the first game pad found (a device with the stick axes ABS_X and
//    ABS_Y and the button BTN_SOUTH, as xpad and most pads report), looking again at
//    most every rescan period while none is open; a path takes that device only.
//  - Events become a PadState in the joystick API's numbering (gamepad.h): sticks
//    scaled to -1..1 from the device's own ranges, triggers to 0..1.
//  - Unplugging (read() fails with ENODEV) closes the device and the state goes back
//    to neutral and disconnected; a dropped-event report (SYN_DROPPED) re-reads the
//    whole state from the device.
#pragma once

#include <array>
#include <string>

#include "servosila_engineer/teleop/gamepad.h"

struct input_event;

namespace servosila_engineer
{
namespace teleop
{
class EvdevGamepad
{
public:
  explicit EvdevGamepad(const std::string& device = "", double rescan_period = 0.5);
  ~EvdevGamepad();
  EvdevGamepad(const EvdevGamepad&) = delete;
  EvdevGamepad& operator=(const EvdevGamepad&) = delete;

  /// Opens a pad if none is open and a rescan is due (now: s, monotonic), then waits
  /// up to timeout_ms for events and reads all that are pending. True if the state
  /// changed (an event, a plug or an unplug).
  bool poll(int timeout_ms, double now);
  const PadState& state() const { return state_; }
  bool connected() const { return fd_ >= 0; }
  /// The open device's path and name ("" when none).
  const std::string& path() const { return path_; }
  const std::string& name() const { return name_; }
  /// Why the last open or read failed, or why none of the devices is a pad ("" none).
  const std::string& lastError() const { return error_; }
  /// The open device's descriptor (-1 when none), for a caller's own poll loop.
  int fd() const { return fd_; }
  /// Closes the device (the state goes neutral); the next poll looks again.
  void close();

  /// A device's evdev name if it is a game pad, else "" and why in *why.
  static std::string probe(const std::string& path, std::string* why);

private:
  bool tryOpen(const std::string& path);
  bool openAny();
  void readAll();
  void handle(const input_event& e);
  bool read(bool* changed);

  std::string device_;
  double rescan_period_;
  double last_scan_ = -1e9;
  int fd_ = -1;
  std::string path_, name_, error_;
  bool dropping_ = false;  // after SYN_DROPPED, until the next SYN_REPORT
  PadState state_;
  struct AxisRange
  {
    int min = -32768, max = 32767;
  };
  std::array<AxisRange, kNumPadAxes> ranges_{};
};

}  // namespace teleop
}  // namespace servosila_engineer
