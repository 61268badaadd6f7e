// The GUI's game pad (GamepadFeed, Qt offscreen, no ROS) on a virtual uinput pad in the
// V4L2 test machine: the window's signals carry what the pad asks for, the stops, and
// no motion from a stick pushed before the dead-man.
#include <gtest/gtest.h>

#include <linux/input.h>

#include <QApplication>
#include <QElapsedTimer>
#include <QTest>

#include <cstdlib>
#include <vector>

#include "servosila_engineer/gui/gamepad_feed.h"
#include "servosila_test/uinput_pad.h"
#include "servosila_test/wait_qt.h"

using servosila_engineer::gui::GamepadFeed;
using servosila_test::UinputPad;

namespace
{
using servosila_test::waitQt;
}  // namespace

TEST(GamepadFeed, DrivesWithTheDeadmanAndStopsOnUnplug)
{
  UinputPad pad;
  ASSERT_EQ(pad.plug(), "");
  servosila_engineer::teleop::PadTeleopConfig c;
  c.max_linear = 0.4;
  GamepadFeed feed("", c);
  std::vector<double> linear;
  std::vector<QVector<double>> joints;
  QObject::connect(&feed, &GamepadFeed::velocityCommanded, [&](double v, double) { linear.push_back(v); });
  QObject::connect(&feed, &GamepadFeed::jointsCommanded, [&](const QVector<double>& j) { joints.push_back(j); });
  feed.start();
  ASSERT_TRUE(waitQt([&] { return feed.status().contains("Servosila test pad"); }, 10.0))
      << feed.status().toStdString();
  pad.axis(ABS_Y, -1.0);
  QTest::qWait(300);
  EXPECT_TRUE(linear.empty()) << "moved without the dead-man";
  // The dead-man pressed with the stick already pushed: a stop, and nothing more until
  // the stick has been centred (teleop/gamepad.h).
  pad.button(BTN_TL, true);
  ASSERT_TRUE(waitQt([&] { return !linear.empty(); }, 5.0)) << "nothing after the dead-man press";
  QTest::qWait(300);
  for (double v : linear)
    EXPECT_EQ(v, 0.0) << "drove with the stick off centre at the dead-man press";
  pad.axis(ABS_Y, 0.0);
  QTest::qWait(200);  // the feed's 20 ms timer runs meanwhile: it sees the centre
  pad.axis(ABS_Y, -1.0);
  ASSERT_TRUE(waitQt([&] { return !linear.empty() && linear.back() > 0.39; }, 5.0));
  EXPECT_TRUE(feed.status().contains("DEAD-MAN HELD")) << feed.status().toStdString();
  ASSERT_FALSE(joints.empty());
  EXPECT_EQ(joints.back().size(), 5);
  pad.unplug();
  EXPECT_TRUE(waitQt([&] { return linear.back() == 0.0; }, 5.0)) << "no zero after the unplug";
  EXPECT_TRUE(waitQt([&] { return feed.status().startsWith("pad: none"); }, 5.0)) << feed.status().toStdString();
  const std::size_t n = linear.size();
  QTest::qWait(300);
  EXPECT_EQ(linear.size(), n) << "silent once stopped";
}

int main(int argc, char** argv)
{
  setenv("QT_QPA_PLATFORM", "offscreen", 0);
  QApplication app(argc, argv);
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
