// The stop rules without ROS: command arbitration (twist_mux semantics), the latched
// e-stop with its optional heartbeat, the link rule, and the arm's need for fresh
// position readings, the last checked against mock_robot's joints.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <unistd.h>

#include "servosila_engineer/mock/mock_robot.h"
#include "servosila_engineer/protocol/si_conversion.h"
#include "servosila_engineer/teleop/arm_controller.h"
#include "servosila_engineer/teleop/command_mux.h"
#include "servosila_engineer/teleop/estop_latch_file.h"
#include "servosila_engineer/teleop/safety.h"

using namespace servosila_engineer;
using teleop::CommandMux;
using teleop::Joint;
using Verdict = teleop::CommandMux::Verdict;
using teleop::Channel;

namespace
{
// The shipped sources (config/teleop.yaml).
teleop::MuxConfig shipped()
{
  teleop::MuxConfig c;
  c.sources = {{"gamepad", "joy_vel", 0.5, 100, "joy_joint_velocity_cmd", "joy_gripper_cmd"},
               {"gui", "gui_vel", 0.5, 90, "gui_joint_velocity_cmd", "gui_gripper_cmd"},
               {"autonomy", "cmd_vel", 0.5, 10, "joint_velocity_cmd", "gripper_cmd"}};
  return c;
}

protocol::ControlPacket stopped()
{
  return protocol::makeDrivePacket(protocol::DriveUnits{}, protocol::DriveMapping{});
}

}  // namespace

TEST(CommandMux, TheHighestActiveSourceOwnsAndTheRestAreDropped)
{
  CommandMux mux(shipped());
  EXPECT_EQ(mux.owner(0.0), -1);
  EXPECT_EQ(mux.ownerName(0.0), "none");
  EXPECT_EQ(mux.offer(2, 0.0), Verdict::kAccepted) << "autonomy alone drives";
  EXPECT_EQ(mux.offer(1, 0.1), Verdict::kAccepted) << "the GUI takes over at once";
  EXPECT_EQ(mux.offer(2, 0.2), Verdict::kLowerPriority) << "autonomy is dropped while the GUI is active";
  EXPECT_EQ(mux.offer(0, 0.3), Verdict::kAccepted) << "the pad above both";
  EXPECT_EQ(mux.offer(1, 0.35), Verdict::kLowerPriority);
  EXPECT_EQ(mux.ownerName(0.4), "gamepad");
  // The pad goes silent: 0.5 s after its last message the GUI owns again.
  EXPECT_EQ(mux.ownerName(0.8), "gamepad");
  EXPECT_EQ(mux.ownerName(0.81), "gui");
  EXPECT_EQ(mux.offer(1, 0.85), Verdict::kAccepted);
  EXPECT_EQ(mux.dropped(2), 1u);
  EXPECT_EQ(mux.dropped(1), 1u);
  EXPECT_EQ(mux.accepted(1), 2u);
  // Everything silent: nobody.
  EXPECT_EQ(mux.owner(2.0), -1);
  EXPECT_NEAR(mux.nextChange(0.9), 1.35, 1e-9) << "the GUI's timeout";
}

// The pad's dead-man zeros (a zero Twist at 10 Hz) own the robot: with the GUI's keys
// or move_base at the same time cmd_vel no longer alternates between go and stop.
TEST(CommandMux, AHeldDeadmanStopsLowerSourcesInsteadOfAlternating)
{
  CommandMux mux(shipped());
  int autonomy_accepted = 0;
  for (int i = 0; i < 50; ++i)
  {
    const double t = 0.1 * i;
    EXPECT_EQ(mux.offer(0, t), Verdict::kAccepted);  // the pad's zero
    if (mux.offer(2, t + 0.05) == Verdict::kAccepted)
      ++autonomy_accepted;
  }
  EXPECT_EQ(autonomy_accepted, 0);
}

TEST(CommandMux, LocksSilenceTheSourcesBelowThem)
{
  auto c = shipped();
  c.locks = {{"pause", "pause_navigation", 0.0, 50}, {"heartbeat", "gui_alive", 1.0, 95}};
  CommandMux mux(c);
  // A lock with a timeout that was never heard is engaged (twist_mux): all but the pad.
  EXPECT_TRUE(mux.lockEngaged(1, 0.0));
  EXPECT_EQ(mux.lockPriority(0.0), 95);
  EXPECT_EQ(mux.offer(1, 0.0), Verdict::kLocked);
  EXPECT_EQ(mux.offer(0, 0.0), Verdict::kAccepted) << "the pad is above every lock";
  mux.setLock(1, false, 1.0);
  EXPECT_EQ(mux.lockPriority(1.0), -1);
  EXPECT_EQ(mux.offer(1, 1.1), Verdict::kAccepted) << "the pad timed out, the lock is free";
  // Pause (50): autonomy (priority 10) is silenced; the GUI (90) is not.
  mux.setLock(0, true, 1.2);
  EXPECT_EQ(mux.offer(2, 1.7), Verdict::kLocked);
  EXPECT_EQ(mux.offer(1, 1.7), Verdict::kAccepted);
  mux.setLock(0, false, 1.8);
  EXPECT_EQ(mux.ownerName(2.5), "none") << "the heartbeat lock timed out at 2.0 s: the GUI is silenced too";
  EXPECT_TRUE(mux.lockEngaged(1, 2.5));
  mux.setLock(1, false, 2.6);
  EXPECT_EQ(mux.offer(2, 2.7), Verdict::kAccepted);
}

TEST(CommandMux, ALockOfTheSamePrioritySilencesNothing)
{
  auto c = shipped();
  c.locks = {{"same", "lock_gui", 0.0, 90}};
  CommandMux mux(c);
  mux.setLock(0, true, 0.0);
  EXPECT_EQ(mux.offer(1, 0.0), Verdict::kAccepted) << "twist_mux: only lower priorities are stopped";
  EXPECT_EQ(mux.offer(2, 0.0), Verdict::kLocked);
}

// After a release (holdAll) a source that kept streaming a command is held until it
// stops or goes quiet; the owner is the source that was really active.
TEST(CommandMux, AReleaseHoldsASourceThatKeptStreamingUntilItStops)
{
  CommandMux mux(shipped());
  for (double t = 0.0; t < 1.0; t += 0.1)
  {
    mux.offer(0, t, true);   // the pad's dead-man zeros
    mux.offer(2, t, false);  // autonomy's forward
  }
  mux.holdAll();
  EXPECT_EQ(mux.offer(2, 1.0, false), Verdict::kLowerPriority) << "the pad still owns the robot";
  EXPECT_EQ(mux.offer(0, 1.0, true), Verdict::kAccepted) << "a stop lets the pad go at once";
  EXPECT_EQ(mux.offer(0, 1.05, false), Verdict::kAccepted);
  // The pad goes quiet; autonomy streams on: it owns the robot, but held.
  for (double t = 1.1; t < 1.55; t += 0.1)
    EXPECT_EQ(mux.offer(2, t, false), Verdict::kLowerPriority);
  EXPECT_EQ(mux.offer(2, 1.6, false), Verdict::kHeld);
  EXPECT_EQ(mux.heldBack(2), 1u);
  EXPECT_EQ(mux.offer(2, 1.7, false), Verdict::kHeld);
  EXPECT_EQ(mux.offer(2, 1.8, true), Verdict::kAccepted) << "its stop";
  EXPECT_EQ(mux.offer(2, 1.9, false), Verdict::kAccepted) << "then it drives";
  // A source quiet for its timeout is not held: its next command is a new one.
  mux.holdAll();
  EXPECT_EQ(mux.offer(1, 3.0, false), Verdict::kAccepted) << "the GUI was never heard before";
  mux.holdAll();
  EXPECT_EQ(mux.offer(1, 3.2, false), Verdict::kHeld) << "0.2 s after its last message";
  EXPECT_EQ(mux.offer(1, 3.8, false), Verdict::kAccepted) << "after 0.6 s of silence (timeout 0.5 s)";
  // A source whose last message was a stop (the GUI's zero when its key went up) is
  // not held: it has nothing to restart.
  EXPECT_EQ(mux.offer(1, 3.9, true), Verdict::kAccepted);
  mux.holdAll();
  EXPECT_FALSE(mux.held(1));
  EXPECT_EQ(mux.offer(1, 4.0, false), Verdict::kAccepted);
}

// The pad in drive mode, dead-man and stick held, publishes its stick on joy_vel and a
// zero on joy_gripper_cmd every cycle (PadTeleop::update). The zero gripper must not
// release the stick after an e-stop's release (issue 30: the tracks drove at once).
TEST(CommandMux, AZeroOnOneTopicNeverReleasesAnother)
{
  CommandMux mux(shipped());
  double t = 0.0;
  for (; t < 1.0; t += 0.05)
  {
    EXPECT_EQ(mux.offer(0, Channel::kTwist, t, false), Verdict::kAccepted);
    EXPECT_EQ(mux.offer(0, Channel::kGripper, t, true), Verdict::kAccepted);
  }
  mux.holdAll();
  EXPECT_TRUE(mux.held(0, Channel::kTwist));
  EXPECT_FALSE(mux.held(0, Channel::kGripper)) << "its last gripper word was a stop";
  EXPECT_FALSE(mux.held(0, Channel::kJoints)) << "never heard";
  for (; t < 2.0; t += 0.05)
  {
    EXPECT_EQ(mux.offer(0, Channel::kGripper, t, true), Verdict::kAccepted) << t;
    EXPECT_EQ(mux.offer(0, Channel::kTwist, t, false), Verdict::kHeld) << "the stick kept through the e-stop, t " << t;
  }
  EXPECT_TRUE(mux.held(0));
  // The operator lets go of the stick (a zero on joy_vel), then drives again.
  EXPECT_EQ(mux.offer(0, Channel::kTwist, t, true), Verdict::kAccepted);
  EXPECT_EQ(mux.offer(0, Channel::kTwist, t + 0.05, false), Verdict::kAccepted);
  EXPECT_FALSE(mux.held(0));
}

// move_base streams cmd_vel through the e-stop; after the release one zero on
// gripper_cmd (grasp_executor's ~cancel, even idle) must not let cmd_vel through, nor
// must a zero on the joint topic.
TEST(CommandMux, AutonomysGripperZeroDoesNotReleaseItsCmdVel)
{
  CommandMux mux(shipped());
  double t = 0.0;
  for (; t < 1.0; t += 0.1)
    mux.offer(2, Channel::kTwist, t, false);
  mux.holdAll();
  EXPECT_EQ(mux.offer(2, Channel::kTwist, t, false), Verdict::kHeld);
  EXPECT_EQ(mux.offer(2, Channel::kGripper, t + 0.05, true), Verdict::kAccepted);
  EXPECT_EQ(mux.offer(2, Channel::kJoints, t + 0.06, true), Verdict::kAccepted);
  std::uint64_t held = 1;
  for (t += 0.1; t < 2.0; t += 0.1, ++held)
    EXPECT_EQ(mux.offer(2, Channel::kTwist, t, false), Verdict::kHeld) << t;
  EXPECT_EQ(mux.heldBack(2), held) << "every cmd_vel after the release held back";
  // A topic quiet for the source's timeout (0.5 s) is let go: its next command is new.
  EXPECT_EQ(mux.offer(2, Channel::kJoints, t, false), Verdict::kAccepted);
  EXPECT_EQ(mux.offer(2, Channel::kTwist, t + 0.6, false), Verdict::kAccepted) << "cmd_vel silent for 0.7 s";
}

TEST(CommandMux, BadConfigsNameTheEntry)
{
  EXPECT_EQ(teleop::validate(shipped()), "");
  auto c = shipped();
  c.sources[1].timeout = -1;
  EXPECT_EQ(teleop::validate(c), "topics[1] (gui): timeout -1 must be >= 0 s");
  c = shipped();
  c.sources[2].name = "gui";
  EXPECT_EQ(teleop::validate(c), "topics[2] (gui): duplicate name 'gui'");
  c = shipped();
  c.sources[0].priority = -5;
  EXPECT_EQ(teleop::validate(c), "topics[0] (gamepad): priority -5 must be in 0..255");
  c = shipped();
  c.sources[0].topic = "";
  EXPECT_EQ(teleop::validate(c), "topics[0] (gamepad): no topic");
  c = shipped();
  c.sources[1].name = "";
  EXPECT_EQ(teleop::validate(c), "topics[1]: no name");
  c = shipped();
  c.sources[1].topic = "cmd_vel";
  EXPECT_EQ(teleop::validate(c), "topics[2] (autonomy): topic 'cmd_vel' is already another source's");
  c = shipped();
  c.locks = {{"pause", "p", -0.5, 10}};
  EXPECT_EQ(teleop::validate(c), "locks[0] (pause): timeout -0.5 must be >= 0 s");
  c.locks = {{"pause", "p", 0.0, 300}};
  EXPECT_EQ(teleop::validate(c), "locks[0] (pause): priority 300 must be in 0..255");
  c = shipped();
  c.sources[0].name = "none";
  EXPECT_NE(teleop::validate(c).find("reserved"), std::string::npos);
  EXPECT_EQ(teleop::validate(teleop::MuxConfig{}), "topics: no source");
}

// The e-stop's state on disk (issue 30: it must survive a SIGKILL, a master restart and
// a rosparam set).
std::string tempFolder()
{
  char tmpl[] = "/tmp/servosila_latch_XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  return d ? std::string(d) : std::string("/tmp");
}

TEST(EStopLatchFile, NoFileIsReleasedAndWritesReadBack)
{
  const std::string dir = tempFolder();
  teleop::EStopLatchFile f(dir + "/e_stop/bridge.latch");  // the folder does not exist yet
  teleop::LatchState st;
  std::string error;
  st.engaged = true;
  EXPECT_TRUE(f.read(&st, &error));
  EXPECT_FALSE(st.engaged) << "no file: never engaged here";
  EXPECT_EQ(f.write({true, "~e_stop service, called by /gui\nsecond line"}), "");
  EXPECT_TRUE(f.read(&st, &error));
  EXPECT_TRUE(st.engaged);
  EXPECT_EQ(st.reason, "~e_stop service, called by /gui second line") << "one line, whatever the reason holds";
  EXPECT_EQ(f.write({false, ""}), "");
  EXPECT_TRUE(f.read(&st, &error));
  EXPECT_FALSE(st.engaged);
  std::ifstream in(dir + "/e_stop/bridge.latch");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "released");
  EXPECT_FALSE(std::ifstream(dir + "/e_stop/bridge.latch.tmp").good()) << "the temporary file is renamed away";
}

TEST(EStopLatchFile, AnythingElseOnDiskReadsAsEngaged)
{
  const std::string dir = tempFolder();
  for (const char* text : {"", "garbage\n", "engagedX\n", "RELEASED\n", "releasedd\n"})
  {
    const std::string path = dir + "/bad.latch";
    std::ofstream(path) << text;
    teleop::EStopLatchFile f(path);
    teleop::LatchState st;
    std::string error;
    EXPECT_FALSE(f.read(&st, &error)) << "'" << text << "'";
    EXPECT_TRUE(st.engaged) << "'" << text << "' must read as engaged (the safe side)";
    EXPECT_NE(error.find(path), std::string::npos) << error;
  }
  const std::string path = dir + "/plain.latch";
  std::ofstream(path) << "engaged\n";
  teleop::LatchState st;
  std::string error;
  EXPECT_TRUE(teleop::EStopLatchFile(path).read(&st, &error));
  EXPECT_TRUE(st.engaged);
  EXPECT_EQ(st.reason, "unknown");
}

TEST(EStopLatchFile, AWriteThatCannotHappenSaysWhereAndWhy)
{
  const std::string dir = tempFolder();
  std::ofstream(dir + "/a_file") << "x";
  teleop::EStopLatchFile f(dir + "/a_file/bridge.latch");  // a folder that is a file
  const std::string e = f.write({true, "test"});
  EXPECT_NE(e, "");
  EXPECT_NE(e.find(dir + "/a_file"), std::string::npos) << e;
  teleop::LatchState st;
  std::string error;
  EXPECT_FALSE(f.read(&st, &error)) << "unreadable (not a folder): not 'no file'";
  EXPECT_TRUE(st.engaged);
}

TEST(EStopLatch, OnlyReleaseReleases)
{
  teleop::EStopLatch e(0.0, 0.0);
  EXPECT_FALSE(e.engaged());
  EXPECT_EQ(e.onFalse(0.1), teleop::EStopLatch::FalseMessage::kNoEffect);
  EXPECT_TRUE(e.engage("test"));
  EXPECT_FALSE(e.engage("again")) << "already engaged";
  EXPECT_EQ(e.reason(), "test") << "the first reason stays";
  EXPECT_EQ(e.onFalse(0.2), teleop::EStopLatch::FalseMessage::kRefusedRelease);
  EXPECT_TRUE(e.engaged()) << "a false on e_stop does not release";
  EXPECT_EQ(e.refusedReleases(), 1u);
  EXPECT_EQ(e.release(0.3), "");
  EXPECT_FALSE(e.engaged());
  EXPECT_EQ(e.reason(), "");
  std::string why;
  EXPECT_FALSE(e.checkHeartbeat(100.0, &why)) << "no heartbeat configured";
}

TEST(EStopLatch, HeartbeatSilenceEngagesAndBlocksRelease)
{
  teleop::EStopLatch e(0.5, 10.0);
  std::string why;
  EXPECT_FALSE(e.checkHeartbeat(10.4, &why));
  EXPECT_EQ(e.onFalse(10.4), teleop::EStopLatch::FalseMessage::kHeartbeat);
  EXPECT_NEAR(e.heartbeatDeadline(), 10.9, 1e-9);
  EXPECT_FALSE(e.checkHeartbeat(10.85, &why));
  EXPECT_TRUE(e.checkHeartbeat(10.95, &why)) << "silence longer than the timeout";
  EXPECT_NE(why.find("no heartbeat"), std::string::npos) << why;
  EXPECT_TRUE(e.engage(why)) << "the caller engages";
  EXPECT_TRUE(e.engaged());
  EXPECT_FALSE(e.checkHeartbeat(11.5, &why)) << "once: it is engaged now";
  EXPECT_EQ(e.heartbeatStops(), 1u);
  EXPECT_NE(e.release(11.5).find("heartbeat is missing"), std::string::npos);
  EXPECT_TRUE(e.engaged());
  e.onFalse(11.6);
  EXPECT_TRUE(e.engaged()) << "the heartbeat back does not release by itself";
  EXPECT_EQ(e.release(11.7), "");
  EXPECT_FALSE(e.engaged());
  // Each station on its own: another node's false cannot keep a silent station alive.
  teleop::EStopLatch two(0.5, 0.0);
  for (double t = 0.0; t <= 1.0; t += 0.2)
  {
    two.onFalse(t, "/teleop_gui");
    two.onFalse(t, "/leftover_rostopic_pub");
  }
  for (double t = 1.2; t <= 2.0; t += 0.2)
    two.onFalse(t, "/leftover_rostopic_pub");  // the GUI froze at 1.0 s
  EXPECT_TRUE(two.checkHeartbeat(1.6, &why)) << "the GUI's silence engages though another node goes on";
  EXPECT_NE(why.find("/teleop_gui"), std::string::npos) << why;
  two.engage(why);
  EXPECT_EQ(two.release(2.0), "") << "the release acknowledges the silent station; the other is alive";
  EXPECT_EQ(two.stations().count("/teleop_gui"), 0u);
  EXPECT_NE(two.release(3.0), "") << "no live station left";
  // Never heard at all: silence counts from the start.
  teleop::EStopLatch silent(1.0, 0.0);
  EXPECT_TRUE(silent.checkHeartbeat(1.01, &why));
}

TEST(LinkMonitor, WaitingUpDown)
{
  teleop::LinkMonitor l(2.5);
  EXPECT_EQ(l.state(0.0), teleop::LinkMonitor::State::kWaiting);
  EXPECT_STREQ(teleop::linkStateText(l.state(0.0)), "waiting for telemetry");
  EXPECT_FALSE(l.checkDown(1.0)) << "never up: no transition";
  l.telemetry(1.0);
  EXPECT_TRUE(l.up(3.5));
  EXPECT_FALSE(l.checkDown(3.5));
  EXPECT_NEAR(l.deadline(3.5), 3.5, 1e-9);
  EXPECT_TRUE(l.checkDown(3.6));
  EXPECT_FALSE(l.checkDown(3.7)) << "once";
  EXPECT_EQ(l.state(3.7), teleop::LinkMonitor::State::kDown);
  l.telemetry(4.0);
  EXPECT_TRUE(l.up(4.0));
}

// A joint with no reading, or an old one, does not move: there is no limit to keep.
TEST(ArmFreshness, NoReadingOrAStaleOneStopsTheJoint)
{
  auto cfg = teleop::defaultArmConfig();
  cfg.position_timeout = 2.5;
  teleop::ArmController arm(cfg);
  ASSERT_EQ(arm.setJointVelocity("waist", 0.2, 0.0), teleop::Refusal::kNone);
  EXPECT_EQ(arm.compose(stopped(), 0.0).buttons[9], 0) << "no reading yet";
  EXPECT_EQ(arm.status(stopped(), 0.0).stopped[0], teleop::JointStop::kNoPosition);
  const auto& w = cfg.joints[0].range;
  arm.setPosition(Joint::kWaist, (w.count_min + w.count_max) / 2, 0.0);
  EXPECT_NE(arm.compose(stopped(), 0.1).axes[0], 0) << "fresh: it moves";
  ASSERT_EQ(arm.setJointVelocity("waist", 0.2, 2.4), teleop::Refusal::kNone);
  EXPECT_NE(arm.compose(stopped(), 2.5).axes[0], 0);
  EXPECT_EQ(arm.compose(stopped(), 2.51).axes[0], 0) << "the reading is older than position_timeout";
  EXPECT_EQ(arm.status(stopped(), 2.51).stopped[0], teleop::JointStop::kStalePosition);
  // The elbow carries the neck: it needs the neck's reading too.
  const auto& e = cfg.joints[2].range;
  arm.setPosition(Joint::kElbow, (e.count_min + e.count_max) / 2, 3.0);
  ASSERT_EQ(arm.setJointVelocity("elbow", 0.2, 3.0), teleop::Refusal::kNone);
  EXPECT_EQ(arm.compose(stopped(), 3.0).axes[4], 0);
  const auto& n = cfg.joints[3].range;
  arm.setPosition(Joint::kNeck, (n.count_min + n.count_max) / 2, 3.0);
  EXPECT_NE(arm.compose(stopped(), 3.0).axes[4], 0);
}

// The look-ahead counts the time since the reading: a reading 1 s old at 11.5 deg/s
// is 11.5 deg behind the joint.
TEST(ArmFreshness, TheLookAheadCountsTheReadingsAge)
{
  const auto cfg = teleop::defaultArmConfig();
  const auto& range = cfg.joints[1].range;  // shoulder
  const double per_deg = (range.count_max - range.count_min) / (range.deg_at_max - range.deg_at_min);
  const double at100 = range.count_min + (100.0 - range.deg_at_min) * per_deg;  // 11.2 deg before the margin
  teleop::ArmController arm(cfg);
  arm.setPosition(Joint::kShoulder, at100 - 1.0, 0.0);
  arm.setPosition(Joint::kShoulder, at100, 0.1);  // readings 0.1 s apart
  ASSERT_EQ(arm.setJointVelocity("shoulder", 0.2, 0.1), teleop::Refusal::kNone);
  EXPECT_NE(arm.compose(stopped(), 0.1).axes[1], 0) << "a new reading: there is time";
  ASSERT_EQ(arm.setJointVelocity("shoulder", 0.2, 1.1), teleop::Refusal::kNone);
  EXPECT_EQ(arm.compose(stopped(), 1.1).axes[1], 0) << "1 s since the reading: it may be at the margin now";
  EXPECT_TRUE(arm.status(stopped(), 1.1).at_limit[1]);
}

// The flippers move at their own speed whatever rad/s was asked: the look-ahead uses it.
TEST(ArmFreshness, TheFlippersLookAheadUsesTheirRealSpeed)
{
  const auto cfg = teleop::defaultArmConfig();
  const auto& f = cfg.joints[4].range;  // angle falls as counts grow: 230 deg at count_min
  const double per_deg = (f.count_max - f.count_min) / (f.deg_at_max - f.deg_at_min);
  // 10 deg below the upper end (230), outside the 3 deg margin by 7 deg.
  const double counts = f.count_min + (220.0 - f.deg_at_min) * per_deg;
  teleop::ArmController arm(cfg);
  arm.setPosition(Joint::kFlippers, counts, 0.0);
  // 0.02 rad/s for 1 s would be 1.1 deg; the real 0.535 rad/s is 30.7 deg.
  ASSERT_EQ(arm.setJointVelocity("flippers", 0.02, 0.0), teleop::Refusal::kNone);
  const auto p = arm.compose(stopped(), 0.0);
  EXPECT_EQ(p.axes[5] + p.buttons[5], 0) << "at their real speed they would pass the margin before the next reading";
  EXPECT_TRUE(arm.status(stopped(), 0.0).at_limit[4]);
  ASSERT_EQ(arm.setJointVelocity("flippers", -0.02, 0.0), teleop::Refusal::kNone);
  const auto q = arm.compose(stopped(), 0.0);
  EXPECT_EQ(q.axes[5] + q.buttons[5], 1) << "away from the end";
}

// Telemetry stops while the shoulder is commanded toward its end: the mock's joint
// stops within position_timeout of the last reading and never reaches its end.
TEST(ArmFreshness, TelemetryStoppedWhileCommandedStopsTheMocksJoint)
{
  auto cfg = teleop::defaultArmConfig();
  cfg.position_timeout = 1.0;
  mock::MockRobot m{mock::MockConfig{}};
  teleop::ArmController arm(cfg);
  const auto& range = cfg.joints[1].range;
  double t = 0.0;
  double last_counts = 0.0;
  for (int i = 0; i < 1000; ++i, t += 0.02)  // 20 s at 50 Hz
  {
    ASSERT_EQ(arm.setJointVelocity("shoulder", 0.5, t), teleop::Refusal::kNone);
    const auto p = arm.compose(stopped(), t);
    arm.sent(p);
    const auto bytes = protocol::encodeControl(p);
    std::string err;
    ASSERT_TRUE(m.handleDatagram(bytes.data(), bytes.size(), t, &err)) << err;
    m.step(t);
    const auto tel = m.telemetry();
    for (std::size_t k = 0; k < tel.motor_count; ++k)
      if (tel.motors[k].device_id == range.device_id)
        last_counts = tel.motors[k].position;
    if (t < 1.0)  // readings once every 0.2 s until 1 s, then none
    {
      if (i % 10 == 0)
        arm.setPosition(Joint::kShoulder, last_counts, t);
    }
  }
  const double deg = teleop::radOf(range, last_counts) * 180.0 / M_PI;
  EXPECT_LT(deg, 114.2 - 3.0) << "past the margin with no reading";
  // It stopped at most position_timeout (1 s, ~33 deg at full stick) after the last reading.
  const auto tel = m.telemetry();
  for (std::size_t k = 0; k < tel.motor_count; ++k)
  {
    if (tel.motors[k].device_id == range.device_id)
    {
      EXPECT_EQ(tel.motors[k].speed, 0) << "the mock's shoulder still moves";
    }
  }
  EXPECT_EQ(arm.status(stopped(), t).stopped[1], teleop::JointStop::kStalePosition);
}
