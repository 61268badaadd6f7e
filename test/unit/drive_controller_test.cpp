// The command path without ROS: watchdog, stop, dead reckoning. No roscore.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "servosila_engineer/teleop/drive_controller.h"

using namespace servosila_engineer;
using namespace servosila_engineer::teleop;

TEST(DriveController, StoppedBeforeFirstCommand)
{
  DriveController c(DriveConfig{});
  EXPECT_TRUE(c.timedOut());
  EXPECT_TRUE(c.units().isStop());
  EXPECT_FALSE(c.checkTimeout(100.0));  // already stopped: nothing to announce
}

TEST(DriveController, CommandThenWatchdog)
{
  DriveConfig cfg;
  cfg.cmd_timeout = 0.5;
  DriveController c(cfg);
  c.setCommand(0.3, 0.0, 10.0);
  EXPECT_EQ(c.packet().axes[1], -21607);
  EXPECT_FALSE(c.checkTimeout(10.49));
  EXPECT_DOUBLE_EQ(c.timeoutDeadline(), 10.5);
  EXPECT_TRUE(c.checkTimeout(10.5));
  EXPECT_FALSE(c.checkTimeout(10.6));  // once
  EXPECT_EQ(c.packet().axes[1], 0);
  EXPECT_NEAR(c.sentLinear(), 0.0, 1e-12);
  // A new command revives it.
  c.setCommand(-0.3, 0.0, 11.0);
  EXPECT_EQ(c.packet().axes[1], 21607);
  EXPECT_FALSE(c.timedOut());
}

TEST(DriveController, NonFiniteStopsAndReports)
{
  DriveController c(DriveConfig{});
  c.setCommand(0.3, 0.0, 1.0);
  const CommandOutcome o = c.setCommand(std::numeric_limits<double>::quiet_NaN(), 0.0, 1.1);
  EXPECT_TRUE(o.rejected);
  EXPECT_TRUE(c.units().isStop());
  EXPECT_EQ(c.packet().axes[1], 0);
}

TEST(DriveController, CommandsAfterNonFiniteKeepWatchdogQuiet)
{
  // A NaN is a command that stops (it refreshes the watchdog); the valid commands
  // after it keep the watchdog quiet, and it fires only once they stop.
  DriveConfig cfg;
  cfg.cmd_timeout = 0.5;
  DriveController c(cfg);
  c.setCommand(std::numeric_limits<double>::quiet_NaN(), 0.0, 1.0);
  for (int i = 1; i <= 20; ++i)
  {
    const double t = 1.0 + 0.1 * i;
    c.setCommand(0.25, 0.0, t);
    EXPECT_FALSE(c.checkTimeout(t + 0.05)) << "at " << t;
    EXPECT_EQ(c.packet().axes[1], -18005);
  }
  EXPECT_FALSE(c.checkTimeout(3.49));
  EXPECT_TRUE(c.checkTimeout(3.5));
}

TEST(DriveController, StopZeroesCommand)
{
  DriveController c(DriveConfig{});
  c.setCommand(0.3, 0.4, 1.0);
  c.stop();
  EXPECT_TRUE(c.units().isStop());
  for (auto a : c.packet().axes)
    EXPECT_EQ(a, 0);
}

TEST(DeadReckoning, StraightAndArc)
{
  DeadReckoning d;
  d.update(0.0, 0.5, 0.0);
  d.update(2.0, 0.0, 0.0);
  EXPECT_NEAR(d.x(), 1.0, 1e-12);
  EXPECT_NEAR(d.y(), 0.0, 1e-12);
  EXPECT_NEAR(d.distance(), 1.0, 1e-12);
  // Quarter circle of radius 1 to the left: (1,0) -> (2,1), yaw pi/2.
  d.update(2.0, 1.0, 1.0);
  d.update(2.0 + M_PI / 2, 0.0, 0.0);
  EXPECT_NEAR(d.x(), 2.0, 1e-9);
  EXPECT_NEAR(d.y(), 1.0, 1e-9);
  EXPECT_NEAR(d.yaw(), M_PI / 2, 1e-9);
  EXPECT_NEAR(d.turned(), M_PI / 2, 1e-9);
}

TEST(DeadReckoning, ArcSplitIntoStepsMatchesOneStep)
{
  DeadReckoning a, b;
  a.update(0.0, 0.3, -0.7);
  a.update(3.0, 0.0, 0.0);
  b.update(0.0, 0.3, -0.7);
  for (int i = 1; i <= 300; ++i)
    b.update(0.01 * i, 0.3, -0.7);
  EXPECT_NEAR(a.x(), b.x(), 1e-9);
  EXPECT_NEAR(a.y(), b.y(), 1e-9);
  EXPECT_NEAR(a.yaw(), b.yaw(), 1e-9);
}

TEST(DeadReckoning, SquareCloses)
{
  DeadReckoning d;
  double t = 0.0;
  for (int leg = 0; leg < 4; ++leg)
  {
    d.update(t, 0.3, 0.0);
    t += 1.0 / 0.3;
    d.update(t, 0.0, 0.6);
    t += (M_PI / 2) / 0.6;
  }
  d.update(t, 0.0, 0.0);
  EXPECT_NEAR(d.x(), 0.0, 1e-9);
  EXPECT_NEAR(d.y(), 0.0, 1e-9);
  EXPECT_NEAR(std::fabs(d.yaw()), 0.0, 1e-9);
}

TEST(DeadReckoning, TimeGoingBackwardsIsIgnored)
{
  DeadReckoning d;
  d.update(5.0, 1.0, 0.0);
  d.update(4.0, 1.0, 0.0);  // ignored for integration
  d.update(6.0, 0.0, 0.0);
  EXPECT_NEAR(d.x(), 1.0, 1e-12);
}
