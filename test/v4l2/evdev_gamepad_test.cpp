// EvdevGamepad on a real kernel input device: a virtual pad made through uinput in the
// V4L2 test machine (scripts/v4l2-guest loads uinput and evdev). Elsewhere, without a
// writable /dev/uinput, the tests fail with the reason (scripts/test runs them only in
// the guest).
#include <gtest/gtest.h>

#include <linux/input.h>

#include <chrono>
#include <cmath>
#include <functional>

#include "servosila_engineer/teleop/evdev_gamepad.h"
#include "servosila_test/uinput_pad.h"

namespace t = servosila_engineer::teleop;
using servosila_test::UinputPad;

namespace
{
double now()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// Polls the reader until cond holds or seconds pass.
bool pollUntil(t::EvdevGamepad& pad, const std::function<bool()>& cond, double seconds)
{
  const double end = now() + seconds;
  while (now() < end)
  {
    pad.poll(20, now());
    if (cond())
      return true;
  }
  return cond();
}
}  // namespace

TEST(EvdevGamepad, FindsAPluggedPadAndReadsItsSticksAndButtons)
{
  UinputPad vpad;
  ASSERT_EQ(vpad.plug(), "");
  t::EvdevGamepad pad("", 0.1);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.connected(); }, 10.0))
      << pad.lastError();
  EXPECT_EQ(pad.name(), "Servosila test pad (uinput)");
  EXPECT_EQ(pad.path().rfind("/dev/input/event", 0), 0u) << pad.path();
  // At rest: sticks centred (within one count of 65536), triggers released.
  EXPECT_NEAR(pad.state().axes[t::kPadLeftX], 0.0, 1e-4);
  EXPECT_EQ(pad.state().axes[t::kPadRightTrigger], 0.0);

  vpad.button(BTN_TL, true);
  vpad.axis(ABS_Y, -1.0);
  vpad.axis(ABS_RX, 0.5);
  vpad.axis(ABS_RZ, 1.0);
  vpad.button(BTN_THUMBR, true);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.state().buttons[t::kPadRightStick]; }, 5.0));
  const t::PadState s = pad.state();
  EXPECT_TRUE(s.connected);
  EXPECT_TRUE(s.buttons[t::kPadLB]);
  EXPECT_FALSE(s.buttons[t::kPadRB]);
  EXPECT_DOUBLE_EQ(s.axes[t::kPadLeftY], -1.0);
  EXPECT_NEAR(s.axes[t::kPadRightX], 0.5, 1e-4);
  EXPECT_DOUBLE_EQ(s.axes[t::kPadRightTrigger], 1.0);

  vpad.button(BTN_TL, false);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return !pad.state().buttons[t::kPadLB]; }, 5.0));
}

TEST(EvdevGamepad, UnpluggingGoesNeutralAndAReplugIsFoundAgain)
{
  UinputPad vpad;
  ASSERT_EQ(vpad.plug(), "");
  t::EvdevGamepad pad("", 0.1);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.connected(); }, 10.0))
      << pad.lastError();
  vpad.button(BTN_TL, true);
  vpad.axis(ABS_Y, -1.0);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.state().buttons[t::kPadLB]; }, 5.0));

  vpad.unplug();  // while "moving"
  ASSERT_TRUE(pollUntil(
      pad, [&] { return !pad.connected(); }, 5.0));
  EXPECT_FALSE(pad.state().connected);
  EXPECT_FALSE(pad.state().buttons[t::kPadLB]);
  EXPECT_EQ(pad.state().axes[t::kPadLeftY], 0.0);
  EXPECT_NE(pad.lastError(), "");

  // Plugged in again (a new event node): found by the rescan, its state read at once.
  ASSERT_EQ(vpad.plug(), "");
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.connected(); }, 10.0))
      << pad.lastError();
  EXPECT_FALSE(pad.state().buttons[t::kPadLB]);
  vpad.button(BTN_SOUTH, true);
  EXPECT_TRUE(pollUntil(
      pad, [&] { return pad.state().buttons[t::kPadA]; }, 5.0));
}

TEST(EvdevGamepad, ButtonsHeldBeforeOpeningAreSeen)
{
  // A pad whose dead-man is already down when the reader opens it (SYN-less start):
  // the state is read from the device, not assumed released.
  UinputPad vpad;
  ASSERT_EQ(vpad.plug(), "");
  vpad.button(BTN_TL, true);
  vpad.axis(ABS_X, 1.0);
  t::EvdevGamepad pad("", 0.1);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.connected(); }, 10.0))
      << pad.lastError();
  EXPECT_TRUE(pad.state().buttons[t::kPadLB]);
  EXPECT_DOUBLE_EQ(pad.state().axes[t::kPadLeftX], 1.0);
}

TEST(EvdevGamepad, WrongPathsAndNonPadsAreRefusedWithTheReason)
{
  std::string why;
  EXPECT_EQ(t::EvdevGamepad::probe("/dev/input/does_not_exist", &why), "");
  EXPECT_NE(why.find("cannot open"), std::string::npos) << why;
  EXPECT_EQ(t::EvdevGamepad::probe("/dev/null", &why), "");
  EXPECT_NE(why.find("not an evdev device"), std::string::npos) << why;

  t::EvdevGamepad pad("/dev/input/does_not_exist", 0.1);
  EXPECT_FALSE(pad.poll(0, now()));
  EXPECT_FALSE(pad.connected());
  EXPECT_NE(pad.lastError().find("/dev/input/does_not_exist"), std::string::npos) << pad.lastError();
}

TEST(EvdevGamepad, AClickBetweenTwoPollsIsCounted)
{
  UinputPad vpad;
  ASSERT_EQ(vpad.plug(), "");
  t::EvdevGamepad pad("", 0.1);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.connected(); }, 10.0))
      << pad.lastError();
  const std::uint32_t before = pad.state().presses[t::kPadB];
  vpad.button(BTN_EAST, true);
  vpad.button(BTN_EAST, false);
  ASSERT_TRUE(pollUntil(
      pad, [&] { return pad.state().presses[t::kPadB] == before + 1; }, 5.0))
      << pad.state().presses[t::kPadB];
  EXPECT_FALSE(pad.state().buttons[t::kPadB]);
}
