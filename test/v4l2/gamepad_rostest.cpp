// rostest in the V4L2 test machine: a virtual pad (uinput) -> gamepad_teleop ->
// teleop_bridge -> mock_robot over UDP, end to end. What the robot does is read back
// from the bridge's telemetry (the mock's track speeds) and joint_states (the mock's
// joint encoders), so every check is of the whole chain on the wire and back.
// gamepad_teleop publishes on its own topics (joy_vel, joy_joint_velocity_cmd,
// joy_gripper_cmd), which the bridge takes as its source "gamepad" from
// config/teleop.yaml's ~topics: the shipped defaults of both must meet.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <ros/master.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include <linux/input.h>

#include <cmath>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_srvs/Trigger.h>

#include "servosila_engineer/Telemetry.h"
#include "servosila_test/uinput_pad.h"
#include "servosila_test/wait_for.h"

using servosila_test::UinputPad;
using servosila_test::waitFor;

namespace
{
/// Whether the master has node subscribed to topic (both resolved names).
bool subscribes(const std::string& node, const std::string& topic)
{
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", args, result, payload, false) || payload.size() < 2)
    return false;
  XmlRpc::XmlRpcValue& subscribers = payload[1];  // [[topic, [node...]]...]
  for (int i = 0; i < subscribers.size(); ++i)
    if (static_cast<std::string>(subscribers[i][0]) == topic)
      for (int j = 0; j < subscribers[i][1].size(); ++j)
        if (static_cast<std::string>(subscribers[i][1][j]) == node)
          return true;
  return false;
}

class GamepadTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    ros::NodeHandle nh;
    cmd_sub_ = nh.subscribe("joy_vel", 100, &GamepadTest::onTwist, this);
    autonomy_sub_ = nh.subscribe("cmd_vel", 10, &GamepadTest::onAutonomyTwist, this);
    tel_sub_ = nh.subscribe("telemetry", 50, &GamepadTest::onTelemetry, this);
    js_sub_ = nh.subscribe("joint_states", 50, &GamepadTest::onJoints, this);
    light_sub_ = nh.subscribe("headlight_state", 10, &GamepadTest::onLight, this);
    diag_sub_ = nh.subscribe("/diagnostics", 50, &GamepadTest::onDiagnostics, this);
    e_stop_sub_ = nh.subscribe("e_stop_state", 1, &GamepadTest::onEStop, this);
    spinner_.reset(new ros::AsyncSpinner(2));
    spinner_->start();
    ASSERT_TRUE(waitFor([&] { return cmd_sub_.getNumPublishers() > 0; }, 20.0))
        << "gamepad_teleop never advertised joy_vel";
    ASSERT_TRUE(waitFor(
        [&]
        {
          return subscribes("/teleop_bridge", "/joy_vel") && subscribes("/teleop_bridge", "/joy_joint_velocity_cmd") &&
                 subscribes("/teleop_bridge", "/joy_gripper_cmd");
        },
        20.0))
        << "teleop_bridge does not listen to the pad's joy_vel, joy_joint_velocity_cmd and joy_gripper_cmd: "
           "config/teleop.yaml's ~topics should have them as the source gamepad";
    ASSERT_TRUE(waitFor([&] { return trackSpeedKnown(); }, 20.0)) << "no telemetry from the bridge";
    ASSERT_NO_FATAL_FAILURE(releaseEStop());
    ASSERT_EQ(pad_.plug(), "");
    ASSERT_TRUE(waitFor([&] { return padConnected() == 1; }, 20.0)) << "gamepad_teleop never reported the pad";
  }

  /// A fresh bridge comes up released; one that kept an engaged e-stop is released by
  /// its ~release service, the deliberate reset (a false on e_stop no longer is one).
  void releaseEStop()
  {
    ASSERT_TRUE(waitFor([&] { return eStop() >= 0; }, 10.0)) << "no e_stop_state from the bridge";
    if (eStop() == 0)
      return;
    std_srvs::Trigger t;
    ASSERT_TRUE(ros::service::waitForService("/teleop_bridge/release", 10000)) << "no ~release service";
    ASSERT_TRUE(ros::service::call("/teleop_bridge/release", t) && t.response.success) << t.response.message;
    ASSERT_TRUE(waitFor([&] { return eStop() == 0; }, 10.0)) << "the e-stop stayed engaged after ~release";
  }

  void TearDown() override
  {
    pad_.unplug();
    waitFor([&] { return padConnected() == 0; }, 10.0);
    spinner_->stop();
  }

  void onTwist(const geometry_msgs::Twist::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    twists_.push_back({ros::WallTime::now().toSec(), m->linear.x, m->angular.z});
  }
  void onAutonomyTwist(const geometry_msgs::Twist::ConstPtr&)
  {
    std::lock_guard<std::mutex> l(mutex_);
    ++autonomy_twists_;
  }
  void onTelemetry(const servosila_engineer::Telemetry::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& motor : m->motors)
      if (motor.device_id == 8 || motor.device_id == 9)  // the tracks
      {
        track_speed_[motor.device_id - 8] = motor.speed;
        tracks_turned_ = tracks_turned_ || motor.speed != 0;
      }
    have_tracks_ = true;
  }
  void onEStop(const std_msgs::Bool::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    e_stop_ = m->data ? 1 : 0;
  }
  void onJoints(const sensor_msgs::JointState::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (std::size_t i = 0; i < m->name.size() && i < m->position.size(); ++i)
      if (m->name[i] == "waist")
        waist_ = m->position[i];
  }
  void onLight(const std_msgs::Bool::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    light_ = m->data ? 1 : 0;
  }
  void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& s : m->status)
    {
      if (s.name.find("gamepad") == std::string::npos)
        continue;
      for (const auto& kv : s.values)
      {
        const int v = kv.value == "True" ? 1 : 0;
        if (kv.key == "connected")
          connected_ = v;
        else if (kv.key == "arm mode")
          arm_mode_ = v;
        else if (kv.key == "waiting for a stick to be centred")
          held_back_ = v;
      }
    }
  }

  bool trackSpeedKnown()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return have_tracks_;
  }
  bool tracksMoving()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return track_speed_[0] != 0 || track_speed_[1] != 0;
  }
  /// Whether a track turned since the last call (so a short turn is not missed).
  bool tracksTurned()
  {
    std::lock_guard<std::mutex> l(mutex_);
    const bool r = tracks_turned_;
    tracks_turned_ = track_speed_[0] != 0 || track_speed_[1] != 0;
    return r;
  }
  int padConnected()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return connected_;
  }
  /// gamepad_teleop's diagnostics: 1 true, 0 false, -1 not seen yet.
  int armMode()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return arm_mode_;
  }
  int heldBack()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return held_back_;
  }
  int eStop()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return e_stop_;
  }
  int autonomyTwists()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return autonomy_twists_;
  }
  double waist()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return waist_;
  }
  int light()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return light_;
  }
  struct Twist
  {
    double t, linear, angular;
  };
  std::vector<Twist> twistsSince(double t0)
  {
    std::lock_guard<std::mutex> l(mutex_);
    std::vector<Twist> out;
    for (const Twist& x : twists_)
      if (x.t >= t0)
        out.push_back(x);
    return out;
  }
  bool zeroSince(double t0)
  {
    for (const Twist& x : twistsSince(t0))
      if (x.linear == 0.0 && x.angular == 0.0)
        return true;
    return false;
  }
  bool allZeroSince(double t0)
  {
    for (const Twist& x : twistsSince(t0))
      if (x.linear != 0.0 || x.angular != 0.0)
        return false;
    return true;
  }

  /// Holds the dead-man with the sticks centred and waits until gamepad_teleop has
  /// seen it (its first, zero, joy_vel): a stick pushed in the same poll as the press
  /// would be held back until centred (teleop/gamepad.h).
  void holdDeadman()
  {
    const double t0 = ros::WallTime::now().toSec();
    pad_.button(BTN_TL, true);
    ASSERT_TRUE(waitFor([&] { return !twistsSince(t0).empty(); }, 10.0)) << "no joy_vel after the dead-man press";
  }

  /// Holds the dead-man, pushes the left stick forward, and waits for the robot's
  /// tracks to turn.
  void driveForward()
  {
    ASSERT_NO_FATAL_FAILURE(holdDeadman());
    const double t0 = ros::WallTime::now().toSec();
    pad_.axis(ABS_Y, -1.0);
    ASSERT_TRUE(waitFor(
        [&]
        {
          for (const Twist& x : twistsSince(t0))
            if (x.linear > 0.0)
              return true;
          return false;
        },
        10.0))
        << "no forward joy_vel";
    ASSERT_TRUE(waitFor([&] { return tracksMoving(); }, 10.0)) << "the mock robot's tracks never turned";
  }

  UinputPad pad_;
  ros::Subscriber cmd_sub_, autonomy_sub_, tel_sub_, js_sub_, light_sub_, diag_sub_, e_stop_sub_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::mutex mutex_;
  std::vector<Twist> twists_;
  int track_speed_[2] = {0, 0};
  bool have_tracks_ = false, tracks_turned_ = false;
  int connected_ = -1, light_ = -1, arm_mode_ = -1, held_back_ = -1, e_stop_ = -1, autonomy_twists_ = 0;
  double waist_ = std::nan("");
};

TEST_F(GamepadTest, NothingMovesWithoutTheDeadman)
{
  const double t0 = ros::WallTime::now().toSec();
  pad_.axis(ABS_Y, -1.0);
  pad_.axis(ABS_RY, -1.0);
  pad_.button(BTN_SOUTH, true);
  ros::WallDuration(2.0).sleep();
  EXPECT_TRUE(twistsSince(t0).empty()) << twistsSince(t0).size() << " joy_vel without the dead-man";
  EXPECT_FALSE(tracksMoving());
}

TEST_F(GamepadTest, ThePadPublishesOnItsOwnTopicNotOnAutonomysCmdVel)
{
  driveForward();
  pad_.button(BTN_TL, false);
  EXPECT_TRUE(waitFor([&] { return !tracksMoving(); }, 10.0));
  EXPECT_EQ(autonomy_sub_.getNumPublishers(), 0u) << "something advertises cmd_vel, autonomy's source";
  EXPECT_EQ(autonomyTwists(), 0);
}

TEST_F(GamepadTest, ReleasingTheDeadmanStopsTheRobot)
{
  driveForward();
  const double t1 = ros::WallTime::now().toSec();
  pad_.button(BTN_TL, false);  // the stick still pushed
  EXPECT_TRUE(waitFor([&] { return zeroSince(t1); }, 5.0)) << "no zero joy_vel after the release";
  EXPECT_TRUE(waitFor([&] { return !tracksMoving(); }, 10.0)) << "the tracks kept turning";
  // And nothing more from the pad while the dead-man is up.
  const double t2 = ros::WallTime::now().toSec();
  ros::WallDuration(1.0).sleep();
  EXPECT_TRUE(twistsSince(t2).empty());
}

TEST_F(GamepadTest, UnpluggingWhileMovingStopsAndAReplugDrivesAgain)
{
  driveForward();
  const double t1 = ros::WallTime::now().toSec();
  pad_.unplug();
  EXPECT_TRUE(waitFor([&] { return zeroSince(t1); }, 5.0)) << "no zero joy_vel after the unplug";
  EXPECT_TRUE(waitFor([&] { return !tracksMoving(); }, 10.0)) << "the tracks kept turning";
  EXPECT_TRUE(waitFor([&] { return padConnected() == 0; }, 10.0));
  // Hot-plug: the same pad again is found and drives.
  ASSERT_EQ(pad_.plug(), "");
  ASSERT_TRUE(waitFor([&] { return padConnected() == 1; }, 20.0));
  driveForward();
  pad_.button(BTN_TL, false);
  EXPECT_TRUE(waitFor([&] { return !tracksMoving(); }, 10.0));
}

TEST_F(GamepadTest, ArmModeMovesTheWaistAndBTogglesTheHeadlight)
{
  ASSERT_TRUE(waitFor([&] { return std::isfinite(waist()); }, 10.0)) << "no joint_states";
  const double before = waist();
  ASSERT_NO_FATAL_FAILURE(holdDeadman());
  pad_.button(BTN_THUMBL, true);  // click: arm mode
  pad_.button(BTN_THUMBL, false);
  // Pushed only once the click has been seen: pushed within the click's poll, the
  // stick would be held back until centred (the next test).
  ASSERT_TRUE(waitFor([&] { return armMode() == 1; }, 10.0)) << "no arm mode in gamepad_teleop's diagnostics";
  pad_.axis(ABS_X, -1.0);  // left: waist +
  EXPECT_TRUE(waitFor([&] { return waist() > before + 0.05; }, 15.0))
      << "waist " << before << " -> " << waist() << " rad";
  EXPECT_FALSE(tracksMoving()) << "arm mode drove the tracks";
  pad_.axis(ABS_X, 0.0);

  ASSERT_TRUE(waitFor([&] { return light() >= 0; }, 10.0)) << "no headlight_state";
  const int was = light();
  pad_.button(BTN_EAST, true);
  pad_.button(BTN_EAST, false);
  EXPECT_TRUE(waitFor([&] { return light() == 1 - was; }, 10.0)) << "the headlight stayed " << was;
  pad_.button(BTN_TL, false);
}

TEST_F(GamepadTest, AStickOffCentreAtTheDeadmanPressOrAModeSwitchMovesNothingUntilCentred)
{
  ASSERT_TRUE(waitFor([&] { return std::isfinite(waist()); }, 10.0)) << "no joint_states";
  // The dead-man pressed with the left stick pushed forward: the robot stays.
  pad_.axis(ABS_Y, -1.0);
  const double t0 = ros::WallTime::now().toSec();
  pad_.button(BTN_TL, true);
  ASSERT_TRUE(waitFor([&] { return !twistsSince(t0).empty(); }, 10.0)) << "no joy_vel after the dead-man press";
  EXPECT_TRUE(waitFor([&] { return heldBack() == 1; }, 10.0)) << "gamepad_teleop's diagnostics: nothing held back";
  tracksTurned();
  ros::WallDuration(1.5).sleep();
  EXPECT_TRUE(allZeroSince(t0)) << "joy_vel moved with the stick off centre at the dead-man press";
  EXPECT_FALSE(tracksTurned()) << "the mock robot's tracks turned";
  // Centred, then pushed: it drives.
  pad_.axis(ABS_Y, 0.0);
  ASSERT_TRUE(waitFor([&] { return heldBack() == 0; }, 10.0)) << "still held back once centred";
  pad_.axis(ABS_Y, -1.0);
  EXPECT_TRUE(waitFor([&] { return tracksMoving(); }, 10.0)) << "centred and pushed again, the stick does not drive";
  pad_.axis(ABS_Y, 0.0);
  ASSERT_TRUE(waitFor([&] { return !tracksMoving(); }, 10.0));

  // Turning, then the left stick clicked with X still pushed: arm mode, and the waist
  // stays until the stick has been centred.
  pad_.axis(ABS_X, -1.0);
  ASSERT_TRUE(waitFor([&] { return tracksMoving(); }, 10.0)) << "no turn";
  const double before = waist();
  pad_.button(BTN_THUMBL, true);
  pad_.button(BTN_THUMBL, false);
  ASSERT_TRUE(waitFor([&] { return armMode() == 1; }, 10.0)) << "no arm mode in gamepad_teleop's diagnostics";
  EXPECT_TRUE(waitFor([&] { return !tracksMoving(); }, 10.0)) << "arm mode kept turning the tracks";
  EXPECT_TRUE(waitFor([&] { return heldBack() == 1; }, 10.0)) << "gamepad_teleop's diagnostics: nothing held back";
  ros::WallDuration(1.5).sleep();
  EXPECT_NEAR(waist(), before, 0.02) << "the waist moved with the stick deflected at the click (rad)";
  pad_.axis(ABS_X, 0.0);
  ASSERT_TRUE(waitFor([&] { return heldBack() == 0; }, 10.0)) << "still held back once centred";
  pad_.axis(ABS_X, -1.0);
  EXPECT_TRUE(waitFor([&] { return waist() > before + 0.05; }, 15.0))
      << "centred and pushed again, the waist " << before << " -> " << waist() << " rad";
  pad_.axis(ABS_X, 0.0);
  pad_.button(BTN_TL, false);
}

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "gamepad_rostest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
