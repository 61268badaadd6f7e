// rostest in the V4L2 test machine: a virtual pad (uinput) -> gamepad_teleop ->
// teleop_bridge -> mock_robot over UDP, end to end. What the robot does is read back
// from the bridge's telemetry (the mock's track speeds) and joint_states (the mock's
// joint encoders), so every check is of the whole chain on the wire and back.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <linux/input.h>

#include <cmath>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>

#include "servosila_engineer/Telemetry.h"
#include "servosila_test/uinput_pad.h"
#include "servosila_test/wait_for.h"

using servosila_test::UinputPad;
using servosila_test::waitFor;

namespace
{
class GamepadTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    ros::NodeHandle nh;
    cmd_sub_ = nh.subscribe("cmd_vel", 100, &GamepadTest::onTwist, this);
    tel_sub_ = nh.subscribe("telemetry", 50, &GamepadTest::onTelemetry, this);
    js_sub_ = nh.subscribe("joint_states", 50, &GamepadTest::onJoints, this);
    light_sub_ = nh.subscribe("headlight_state", 10, &GamepadTest::onLight, this);
    diag_sub_ = nh.subscribe("/diagnostics", 50, &GamepadTest::onDiagnostics, this);
    spinner_.reset(new ros::AsyncSpinner(2));
    spinner_->start();
    ASSERT_TRUE(waitFor([&] { return cmd_sub_.getNumPublishers() > 0; }, 20.0)) << "gamepad_teleop never advertised";
    ASSERT_TRUE(waitFor([&] { return trackSpeedKnown(); }, 20.0)) << "no telemetry from the bridge";
    ASSERT_EQ(pad_.plug(), "");
    ASSERT_TRUE(waitFor([&] { return padConnected() == 1; }, 20.0)) << "gamepad_teleop never reported the pad";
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
  void onTelemetry(const servosila_engineer::Telemetry::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& motor : m->motors)
      if (motor.device_id == 8 || motor.device_id == 9)  // the tracks
        track_speed_[motor.device_id - 8] = motor.speed;
    have_tracks_ = true;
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
      if (s.name.find("gamepad") != std::string::npos)
        for (const auto& kv : s.values)
          if (kv.key == "connected")
            connected_ = kv.value == "True" ? 1 : 0;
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
  int padConnected()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return connected_;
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

  /// Holds the dead-man, pushes the left stick forward, and waits for the robot's
  /// tracks to turn.
  void driveForward()
  {
    const double t0 = ros::WallTime::now().toSec();
    pad_.button(BTN_TL, true);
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
        << "no forward cmd_vel";
    ASSERT_TRUE(waitFor([&] { return tracksMoving(); }, 10.0)) << "the mock robot's tracks never turned";
  }

  UinputPad pad_;
  ros::Subscriber cmd_sub_, tel_sub_, js_sub_, light_sub_, diag_sub_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::mutex mutex_;
  std::vector<Twist> twists_;
  int track_speed_[2] = {0, 0};
  bool have_tracks_ = false;
  int connected_ = -1, light_ = -1;
  double waist_ = std::nan("");
};

TEST_F(GamepadTest, NothingMovesWithoutTheDeadman)
{
  const double t0 = ros::WallTime::now().toSec();
  pad_.axis(ABS_Y, -1.0);
  pad_.axis(ABS_RY, -1.0);
  pad_.button(BTN_SOUTH, true);
  ros::WallDuration(2.0).sleep();
  EXPECT_TRUE(twistsSince(t0).empty()) << twistsSince(t0).size() << " cmd_vel without the dead-man";
  EXPECT_FALSE(tracksMoving());
}

TEST_F(GamepadTest, ReleasingTheDeadmanStopsTheRobot)
{
  driveForward();
  const double t1 = ros::WallTime::now().toSec();
  pad_.button(BTN_TL, false);  // the stick still pushed
  EXPECT_TRUE(waitFor([&] { return zeroSince(t1); }, 5.0)) << "no zero cmd_vel after the release";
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
  EXPECT_TRUE(waitFor([&] { return zeroSince(t1); }, 5.0)) << "no zero cmd_vel after the unplug";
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
  pad_.button(BTN_TL, true);
  pad_.button(BTN_THUMBL, true);  // click: arm mode
  pad_.button(BTN_THUMBL, false);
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

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "gamepad_rostest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
