// rostest: teleop_bridge (as node or as nodelet) against mock_robot over real UDP
// on loopback. The mock writes every control packet it decodes to a CSV file
// (--record) with its wall-clock receive time, which is what these tests read.
//
// Private parameters: mode ("node" | "nodelet"), bridge (the bridge's node name),
// manager (nodelet manager, nodelet mode), record_file, bridge_port (the bridge's
// ~local_port), sigint_ports (two free ports for the SIGINT test, node mode).
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int8.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include "servosila_engineer/Telemetry.h"
#include "servosila_engineer/protocol/packets.h"
#include "servosila_engineer/teleop/arm_controller.h"
#include "servosila_engineer/transport/udp_socket.h"
#include "servosila_test/startup_failure.h"
#include "servosila_test/wait_for.h"

extern char** environ;

using namespace servosila_engineer;

using servosila_test::runProcess;
using servosila_test::waitFor;

namespace
{
struct Record
{
  double t = 0.0;  // wall clock, s
  int axes[16] = {};
  int buttons[16] = {};

  bool isZero() const
  {
    return std::all_of(std::begin(axes), std::end(axes), [](int a) { return a == 0; }) &&
           std::all_of(std::begin(buttons), std::end(buttons), [](int b) { return b == 0; });
  }
};

class BridgeTest : public ::testing::Test
{
protected:
  static void SetUpTestCase()
  {
    ros::NodeHandle pnh("~");
    pnh.param<std::string>("mode", mode_, "node");
    pnh.param<std::string>("bridge", bridge_, "/teleop_bridge");
    pnh.param<std::string>("manager", manager_, "/teleop_manager");
    pnh.getParam("record_file", record_file_);
    pnh.param("bridge_port", bridge_port_, 15001);
    pnh.param("sigint_port", sigint_port_, 15010);
  }

  void SetUp() override
  {
    ros::NodeHandle nh;
    // One cmd_vel publisher for the whole process, as a teleop node has: the bridge
    // prefers UDPROS, and a UDPROS link has no connection whose loss would tell the
    // bridge that this node shut its publisher down and advertised it again.
    static ros::Publisher shared_pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
    static ros::Publisher joint_pub = nh.advertise<sensor_msgs::JointState>("joint_velocity_cmd", 10);
    static ros::Publisher gripper_pub = nh.advertise<std_msgs::Int8>("gripper_cmd", 10);
    static ros::Publisher light_pub = nh.advertise<std_msgs::Bool>("headlight", 10);
    static ros::Publisher estop_pub = nh.advertise<std_msgs::Bool>("e_stop", 10);
    cmd_pub_ = shared_pub;
    joint_pub_ = joint_pub;
    gripper_pub_ = gripper_pub;
    light_pub_ = light_pub;
    estop_pub_ = estop_pub;
    estop_state_sub_ = nh.subscribe("e_stop_state", 10, &BridgeTest::onEStopState, this);
    light_state_sub_ = nh.subscribe("headlight_state", 10, &BridgeTest::onLightState, this);
    tel_sub_ = nh.subscribe("telemetry", 50, &BridgeTest::onTelemetry, this);
    js_sub_ = nh.subscribe("joint_states", 50, &BridgeTest::onJointState, this);
    diag_sub_ = nh.subscribe("/diagnostics", 50, &BridgeTest::onDiagnostics, this);
    spinner_.reset(new ros::AsyncSpinner(2));
    spinner_->start();
    ASSERT_TRUE(waitFor([&] { return cmd_pub_.getNumSubscribers() > 0; }, 15.0)) << "the bridge never subscribed";
    ASSERT_TRUE(waitFor(
        [&]
        {
          return joint_pub_.getNumSubscribers() > 0 && gripper_pub_.getNumSubscribers() > 0 &&
                 light_pub_.getNumSubscribers() > 0 && estop_pub_.getNumSubscribers() > 0;
        },
        15.0))
        << "the bridge never subscribed to joint_velocity_cmd, gripper_cmd, headlight and e_stop";
    ASSERT_TRUE(waitFor([&] { return !readRecords().empty(); }, 10.0))
        << "mock_robot recorded no packet in " << record_file_;
  }

  void TearDown() override { spinner_->stop(); }

  // The mock's records so far. Reads only what was appended since the last call.
  const std::vector<Record>& readRecords() const
  {
    std::ifstream f(record_file_);
    f.seekg(record_offset_);
    std::string line;
    while (std::getline(f, line))
    {
      if (f.eof())
        break;  // no newline yet: a line being written, read it next time
      record_offset_ += static_cast<std::streamoff>(line.size()) + 1;
      std::istringstream s(line);
      std::string field;
      std::vector<double> v;
      while (std::getline(s, field, ','))
        v.push_back(std::atof(field.c_str()));
      if (v.size() != 35)
        continue;
      Record r;
      r.t = v[0];
      for (int i = 0; i < 16; ++i)
      {
        r.axes[i] = static_cast<int>(v[2 + i]);
        r.buttons[i] = static_cast<int>(v[18 + i]);
      }
      records_.push_back(r);
    }
    return records_;
  }

  // Waits for the first record after t0 with these drive axes; returns its time
  // (or a negative value on timeout).
  double waitForAxes(double t0, int axis0, int axis1, double timeout, Record* found = nullptr) const
  {
    double when = -1.0;
    waitFor(
        [&]
        {
          for (const Record& r : readRecords())
            if (r.t >= t0 && r.axes[0] == axis0 && r.axes[1] == axis1)
            {
              when = r.t;
              if (found)
                *found = r;
              return true;
            }
          return false;
        },
        timeout);
    return when;
  }

  void publish(double v, double w)
  {
    geometry_msgs::Twist t;
    t.linear.x = v;
    t.angular.z = w;
    cmd_pub_.publish(t);
  }

  void publishJoints(const std::vector<std::pair<std::string, double>>& v)
  {
    sensor_msgs::JointState js;
    for (const auto& kv : v)
    {
      js.name.push_back(kv.first);
      js.velocity.push_back(kv.second);
    }
    joint_pub_.publish(js);
  }

  // The bridge's latest joint_states position or velocity of a joint (NaN if none yet).
  double jointField(const std::string& name, bool velocity)
  {
    std::lock_guard<std::mutex> l(mutex_);
    const auto& v = velocity ? joint_state_.velocity : joint_state_.position;
    for (std::size_t i = 0; i < joint_state_.name.size() && i < v.size(); ++i)
      if (joint_state_.name[i] == name)
        return v[i];
    return std::nan("");
  }
  double jointPosition(const std::string& name) { return jointField(name, false); }
  double jointVelocity(const std::string& name) { return jointField(name, true); }
  std::string diagString(const std::string& key)
  {
    std::lock_guard<std::mutex> l(mutex_);
    auto it = diag_.find(key);
    return it == diag_.end() ? std::string() : it->second;
  }

  // Publishes fn() at 10 Hz for seconds.
  template <typename Fn>
  void keepPublishing(double seconds, Fn fn)
  {
    for (double t = 0.0; t < seconds; t += 0.1)
    {
      fn();
      ros::WallDuration(0.1).sleep();
    }
  }

  std::vector<Record> recordsSince(double t0) const
  {
    std::vector<Record> out;
    for (const auto& r : readRecords())
      if (r.t >= t0)
        out.push_back(r);
    return out;
  }

  // No two consecutive packets the mock received mix drive and arm modes.
  void expectNoMixing(const std::vector<Record>& recs)
  {
    for (std::size_t i = 1; i < recs.size(); ++i)
    {
      protocol::ControlPacket a, b;
      for (int k = 0; k < 16; ++k)
      {
        a.axes[k] = static_cast<std::int16_t>(recs[i - 1].axes[k]);
        a.buttons[k] = static_cast<std::uint8_t>(recs[i - 1].buttons[k]);
        b.axes[k] = static_cast<std::int16_t>(recs[i].axes[k]);
        b.buttons[k] = static_cast<std::uint8_t>(recs[i].buttons[k]);
      }
      EXPECT_FALSE(teleop::mixesModes(a, b)) << "packets at " << std::fixed << recs[i - 1].t << " and " << recs[i].t;
    }
  }

  bool callService(const std::string& name)
  {
    std_srvs::Trigger srv;
    return ros::service::waitForService(bridge_ + "/" + name, 5000) && ros::service::call(bridge_ + "/" + name, srv) &&
           srv.response.success;
  }

  void onEStopState(const std_msgs::Bool::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    estop_state_ = m->data ? 1 : 0;
  }
  void onLightState(const std_msgs::Bool::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    light_state_ = m->data ? 1 : 0;
  }
  int estopState()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return estop_state_;
  }
  int lightState()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return light_state_;
  }

  void onTelemetry(const servosila_engineer::Telemetry::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    telemetry_.push_back(*m);
  }
  void onJointState(const sensor_msgs::JointState::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    joint_state_ = *m;
    ++joint_states_;
  }
  void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& s : m->status)
    {
      if (s.name.size() >= 6 && s.name.compare(s.name.size() - 6, 6, ": link") == 0)
      {
        diag_.clear();
        for (const auto& kv : s.values)
          diag_[kv.key] = kv.value;
        diag_level_ = static_cast<unsigned char>(s.level);
        ++diag_count_;
      }
    }
  }
  long diagValue(const std::string& key)
  {
    std::lock_guard<std::mutex> l(mutex_);
    auto it = diag_.find(key);
    return it == diag_.end() ? -1 : std::atol(it->second.c_str());
  }

  mutable std::vector<Record> records_;
  mutable std::streamoff record_offset_ = 0;
  static std::string mode_, bridge_, manager_, record_file_;
  static int bridge_port_, sigint_port_;

  ros::Publisher cmd_pub_, joint_pub_, gripper_pub_, light_pub_, estop_pub_;
  ros::Subscriber tel_sub_, js_sub_, diag_sub_, estop_state_sub_, light_state_sub_;
  int estop_state_ = -1, light_state_ = -1;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::mutex mutex_;
  std::vector<servosila_engineer::Telemetry> telemetry_;
  sensor_msgs::JointState joint_state_;
  int joint_states_ = 0;
  std::map<std::string, std::string> diag_;
  int diag_level_ = -1;
  int diag_count_ = 0;
};

std::string BridgeTest::mode_, BridgeTest::bridge_, BridgeTest::manager_, BridgeTest::record_file_;
int BridgeTest::bridge_port_ = 0, BridgeTest::sigint_port_ = 0;

transport::Endpoint loopback(const char* address, std::uint16_t port)
{
  transport::Endpoint e;
  EXPECT_EQ(transport::resolveIPv4(address, port, &e), "");
  return e;
}

}  // namespace

TEST_F(BridgeTest, IdleRateIsFiveHertz)
{
  // No cmd_vel has been published yet: the bridge sends zero packets at ~rate.
  ros::WallDuration(3.2).sleep();
  const std::vector<Record> recs = readRecords();
  ASSERT_GE(recs.size(), 10u);
  const double t_end = recs.back().t;
  std::vector<double> ts;
  for (const auto& r : recs)
    if (r.t > t_end - 3.0)
    {
      EXPECT_TRUE(r.isZero());
      ts.push_back(r.t);
    }
  ASSERT_GE(ts.size(), 10u);
  const double rate = (ts.size() - 1) / (ts.back() - ts.front());
  EXPECT_NEAR(rate, 5.0, 0.5) << ts.size() << " packets";
}

TEST_F(BridgeTest, TwistBecomesAxisValues)
{
  const double t0 = ros::WallTime::now().toSec();
  Record r;
  publish(0.3, 0.5);  // forward and left: both axes negative
  ASSERT_GT(waitForAxes(t0, -12000, -21607, 2.0, &r), 0.0);
  for (int i = 2; i < 16; ++i)
    EXPECT_EQ(r.axes[i], 0) << "axis " << i;
  for (int i = 0; i < 16; ++i)
    EXPECT_EQ(r.buttons[i], 0) << "button " << i;
  publish(-0.05, 0.0);  // below the 0.2 m/s floor: raised, sign kept
  EXPECT_GT(waitForAxes(t0, 0, 14404, 2.0), 0.0);
  publish(0.0, -0.1);  // right turn below the floor
  EXPECT_GT(waitForAxes(t0, 4800, 0, 2.0), 0.0);
  publish(2.0, 0.0);  // saturates
  EXPECT_GT(waitForAxes(t0, 0, -32767, 2.0), 0.0);
  const double t1 = ros::WallTime::now().toSec();
  publish(std::nan(""), 0.3);  // non-finite: stop, at once (the watchdog would take 0.5 s)
  const double t_stop = waitForAxes(t1, 0, 0, 2.0);
  ASSERT_GT(t_stop, 0.0);
  EXPECT_LT(t_stop - t1, 0.05);
  EXPECT_TRUE(waitFor([&] { return diagValue("non-finite commands") >= 1; }, 3.0));
  publish(0.25, 0.0);  // and it keeps working
  EXPECT_GT(waitForAxes(t1, 0, -18005, 2.0), 0.0);
}

TEST_F(BridgeTest, NewCommandReachesRobotWithin20ms)
{
  std::vector<double> latencies;
  for (int i = 0; i < 10; ++i)
  {
    const double v = 0.21 + 0.01 * i;  // distinct values, above the floor
    const int units = static_cast<int>(std::lround(v * 72021.73913));
    ros::WallDuration(0.07).sleep();  // land at different phases of the 5 Hz schedule
    const double t0 = ros::WallTime::now().toSec();
    publish(v, 0.0);
    const double t = waitForAxes(t0, 0, -units, 2.0);
    ASSERT_GT(t, 0.0) << "command " << v << " never arrived";
    latencies.push_back(t - t0);
  }
  // Each sample crosses three processes on a 2-core machine that may be busy, so
  // the median is held to 20 ms and 8 of 10 to 60 ms (bench/run measures p99 over
  // thousands). Without the immediate send the latencies would spread evenly over
  // the 5 Hz period, 0-200 ms: a median near 100 ms.
  std::sort(latencies.begin(), latencies.end());
  EXPECT_LT(latencies[5], 0.020) << "median latency " << latencies[5] * 1000 << " ms";
  EXPECT_LT(latencies[7], 0.060) << "8th of 10 " << latencies[7] * 1000 << " ms";
  std::printf("command-to-mock latency: median %.2f ms, max %.2f ms\n", latencies[5] * 1000, latencies.back() * 1000);
}

TEST_F(BridgeTest, WatchdogStopsAfterCmdTimeout)
{
  const double t0 = ros::WallTime::now().toSec();
  publish(0.27, 0.0);  // a value no earlier test left behind, so it is sent at once
  const double t_cmd = waitForAxes(t0, 0, -19446, 2.0);
  ASSERT_GT(t_cmd, 0.0);
  // cmd_timeout is 0.5 s: the first zero packet must come right after it, not at
  // the next 5 Hz tick.
  const double t_zero = waitForAxes(t_cmd + 0.001, 0, 0, 2.0);
  ASSERT_GT(t_zero, 0.0);
  // Both times are the mock's receive times.
  EXPECT_GT(t_zero - t_cmd, 0.45);
  EXPECT_LT(t_zero - t_cmd, 0.65);
  EXPECT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(mutex_);
        return diag_["watchdog"] == "stopped (no recent cmd_vel)";
      },
      3.0));
}

TEST_F(BridgeTest, CommandsAfterNaNKeepWatchdogQuiet)
{
  // A NaN stops the robot; the commands that follow it drive again, and the watchdog
  // stays quiet while they keep coming (3 cmd_timeouts of them), then fires once.
  auto stops = [&] { return diagValue("watchdog stops"); };
  // Whatever an earlier test left has timed out and been reported (1 Hz) by now.
  ros::WallDuration(1.5).sleep();
  const long stops0 = stops();
  ASSERT_GE(stops0, 0) << "no 'watchdog stops' in the bridge's diagnostics";
  const double t0 = ros::WallTime::now().toSec();
  publish(std::nan(""), 0.0);
  for (int i = 0; i < 30; ++i)  // 1.5 s at 20 Hz, the first 20 ms after the NaN
  {
    ros::WallDuration(i == 0 ? 0.02 : 0.05).sleep();
    publish(0.26, 0.0);
  }
  const double t_end = ros::WallTime::now().toSec();
  const double t_drive = waitForAxes(t0, 0, -18726, 2.0);
  ASSERT_GT(t_drive, 0.0);
  int zeros = 0;
  for (const auto& r : recordsSince(t_drive))
    zeros += (r.t < t_end && r.isZero()) ? 1 : 0;
  EXPECT_EQ(zeros, 0) << "a stop while commands were arriving";
  ASSERT_TRUE(waitFor([&] { return stops() >= stops0 + 1; }, 3.0)) << "no watchdog stop after the last command";
  ros::WallDuration(1.2).sleep();
  EXPECT_EQ(stops(), stops0 + 1) << "the watchdog fired more than once: also while commands were arriving";
}

TEST_F(BridgeTest, TelemetryAndJointStates)
{
  publish(0.3, 0.0);
  // The mock's telemetry reports the track speeds it was commanded (end to end).
  const bool got = waitFor(
      [&]
      {
        publish(0.3, 0.0);
        std::lock_guard<std::mutex> l(mutex_);
        for (const auto& t : telemetry_)
          for (const auto& m : t.motors)
            if (m.device_id == 8 && m.speed_command == 21607)
              return true;
        return false;
      },
      5.0);
  EXPECT_TRUE(got) << "no telemetry with right_track speed_command 21607";
  // Driving forward at 0.3 m/s: both wheels turn forward, at up to 3 rad/s (0.1 m
  // sprocket) once the mock's tracks have reached the speed.
  double vr = 0.0, vl = 0.0;
  EXPECT_TRUE(waitFor(
      [&]
      {
        publish(0.3, 0.0);
        vr = jointVelocity("right_track_wheel");
        vl = jointVelocity("left_track_wheel");
        return vr > 2.9 && vl > 2.9;
      },
      3.0))
      << "wheel velocities " << vr << ", " << vl << " rad/s";
  EXPECT_LT(vr, 3.01);
  EXPECT_LT(vl, 3.01);
  publish(0.0, 0.0);
  EXPECT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(mutex_);
        return diag_count_ > 0;
      },
      5.0))
      << "no diagnostics from the bridge";
  // joint_states and telemetry of one packet share a stamp; either may arrive first.
  EXPECT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(mutex_);
        return joint_states_ > 0 && std::any_of(telemetry_.begin(), telemetry_.end(),
                                                [&](const servosila_engineer::Telemetry& x)
                                                { return x.header.stamp == joint_state_.header.stamp; });
      },
      3.0));
  std::lock_guard<std::mutex> l(mutex_);
  ASSERT_FALSE(telemetry_.empty());
  const auto& t = telemetry_.back();
  EXPECT_EQ(t.frame_type, 2);
  EXPECT_EQ(t.motors.size(), 10u);
  EXPECT_GT(t.tick, 0u);
  ASSERT_GT(joint_states_, 0);
  const std::vector<std::string> expected{"waist",    "shoulder",          "elbow",           "neck",
                                          "flippers", "right_track_wheel", "left_track_wheel"};
  EXPECT_EQ(joint_state_.name, expected);
  ASSERT_EQ(joint_state_.position.size(), expected.size());
  ASSERT_EQ(joint_state_.velocity.size(), expected.size());
  // Radians from the very telemetry packet it came from (the same stamp), by the
  // lab's ranges.
  const auto cfg = teleop::defaultArmConfig();
  const auto tel =
      std::find_if(telemetry_.rbegin(), telemetry_.rend(),
                   [&](const servosila_engineer::Telemetry& x) { return x.header.stamp == joint_state_.header.stamp; });
  ASSERT_NE(tel, telemetry_.rend()) << "no telemetry with the joint_states' stamp";
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    const auto& range = cfg.joints[j].range;
    const auto m =
        std::find_if(tel->motors.begin(), tel->motors.end(),
                     [&](const servosila_engineer::MotorState& x) { return x.device_id == range.device_id; });
    ASSERT_NE(m, tel->motors.end());
    EXPECT_NEAR(joint_state_.position[j], teleop::radOf(range, m->position), 1e-9) << expected[j];
    EXPECT_GE(joint_state_.position[j], teleop::radLo(range) - 1e-9) << expected[j];
    EXPECT_LE(joint_state_.position[j], teleop::radHi(range) + 1e-9) << expected[j];
  }
  EXPECT_EQ(diag_level_, 0) << "link should be up";
  EXPECT_EQ(diag_["link"], "up");
}

// REP 120: odometry and its tf are odom -> base_footprint, the URDF's root on the
// ground (config/teleop.yaml's base_frame, also the bridge's default).
TEST_F(BridgeTest, OdometryIsOdomToBaseFootprint)
{
  std::mutex m;
  nav_msgs::Odometry odom;
  geometry_msgs::TransformStamped tf;
  bool got_odom = false, got_tf = false;
  ros::NodeHandle nh;
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>("odom", 10,
                                                              [&](const nav_msgs::Odometry::ConstPtr& o)
                                                              {
                                                                std::lock_guard<std::mutex> l(m);
                                                                odom = *o;
                                                                got_odom = true;
                                                              });
  ros::Subscriber tf_sub = nh.subscribe<tf2_msgs::TFMessage>("/tf", 10,
                                                             [&](const tf2_msgs::TFMessage::ConstPtr& msg)
                                                             {
                                                               std::lock_guard<std::mutex> l(m);
                                                               for (const auto& t : msg->transforms)
                                                                 if (t.header.frame_id == "odom")
                                                                 {
                                                                   tf = t;
                                                                   got_tf = true;
                                                                 }
                                                             });
  ASSERT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(m);
        return got_odom && got_tf;
      },
      5.0))
      << "no odom, or no tf with the parent odom, in 5 s";
  odom_sub.shutdown();
  tf_sub.shutdown();
  std::lock_guard<std::mutex> l(m);
  EXPECT_EQ(odom.header.frame_id, "odom");
  EXPECT_EQ(odom.child_frame_id, "base_footprint");
  EXPECT_EQ(tf.child_frame_id, "base_footprint");
  EXPECT_EQ(tf.transform.translation.z, 0.0) << "base_footprint is on the ground";
}

TEST_F(BridgeTest, GarbageAndForeignDatagramsAreCountedAndDropped)
{
  ASSERT_TRUE(waitFor([&] { return diagValue("malformed") >= 0; }, 5.0));
  const long malformed0 = diagValue("malformed");
  const long rejected0 = diagValue("rejected (foreign source)");
  transport::UdpSocket same_host, foreign;
  ASSERT_EQ(same_host.open(loopback("127.0.0.1", 0)), "");
  ASSERT_EQ(foreign.open(loopback("127.0.0.2", 0)), "");
  const auto bridge = loopback("127.0.0.1", static_cast<std::uint16_t>(bridge_port_));

  protocol::TelemetryPacket p;
  p.motor_count = 1;
  p.motors[0].device_id = 4;
  p.tick = 777777777;
  auto good = protocol::encodeTelemetry(p);
  const std::uint8_t junk[5] = {2, 0, 0, 0, 1};
  auto wrong_type = good;
  wrong_type[0] = 1;
  auto too_many = good;
  too_many[9] = 11;
  std::vector<std::uint8_t> too_long(good.begin(), good.end());
  too_long.resize(4000, 0xAB);  // longer than the bridge's receive buffer
  ASSERT_EQ(same_host.sendTo(bridge, junk, sizeof(junk)), "");
  ASSERT_EQ(same_host.sendTo(bridge, wrong_type.data(), wrong_type.size()), "");
  ASSERT_EQ(same_host.sendTo(bridge, too_many.data(), too_many.size()), "");
  ASSERT_EQ(same_host.sendTo(bridge, too_long.data(), too_long.size()), "");
  ASSERT_EQ(same_host.sendTo(bridge, nullptr, 0), "");
  // A valid packet from a foreign address is dropped...
  p.tick = 888888888;
  good = protocol::encodeTelemetry(p);
  ASSERT_EQ(foreign.sendTo(bridge, good.data(), good.size()), "");
  EXPECT_TRUE(waitFor([&] { return diagValue("malformed") >= malformed0 + 5; }, 3.0))
      << "malformed " << diagValue("malformed") << ", was " << malformed0;
  EXPECT_TRUE(waitFor([&] { return diagValue("rejected (foreign source)") >= rejected0 + 1; }, 3.0));
  // ... and one from the robot's address is accepted (the check is by address).
  p.tick = 777777777;
  good = protocol::encodeTelemetry(p);
  ASSERT_EQ(same_host.sendTo(bridge, good.data(), good.size()), "");
  EXPECT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(mutex_);
        return std::any_of(telemetry_.begin(), telemetry_.end(),
                           [](const servosila_engineer::Telemetry& t) { return t.tick == 777777777u; });
      },
      3.0));
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& t : telemetry_)
      EXPECT_NE(t.tick, 888888888u) << "a foreign packet was published";
    EXPECT_NE(diag_["last error"].find("telemetry packet"), std::string::npos) << diag_["last error"];
  }
  // The bridge keeps working: commands still reach the robot, telemetry still flows.
  const double t0 = ros::WallTime::now().toSec();
  publish(0.22, 0.0);
  EXPECT_GT(waitForAxes(t0, 0, -15845, 2.0), 0.0);
  std::size_t n = 0;
  {
    std::lock_guard<std::mutex> l(mutex_);
    n = telemetry_.size();
  }
  EXPECT_TRUE(waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(mutex_);
        return telemetry_.size() > n + 1;
      },
      3.0));
}

// Each joint, commanded toward the farther end of its range, moves that way in the
// mock's telemetry (joint_states in radians), with its velocity's sign; no packet
// mixes modes on the way.
TEST_F(BridgeTest, EachJointMovesTheWayItsVelocitySays)
{
  const auto cfg = teleop::defaultArmConfig();
  const double t0 = ros::WallTime::now().toSec();
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    const std::string name = teleop::jointName(static_cast<teleop::Joint>(j));
    const auto& range = cfg.joints[j].range;
    ASSERT_TRUE(waitFor([&] { return std::isfinite(jointPosition(name)); }, 5.0)) << name << " not in joint_states";
    const double p0 = jointPosition(name);
    const double sign = p0 - teleop::radLo(range) > teleop::radHi(range) - p0 ? -1.0 : 1.0;
    double v_seen = 0.0;
    keepPublishing(1.0,
                   [&]
                   {
                     publishJoints({{name, 0.3 * sign}});
                     const double v = jointVelocity(name);
                     if (std::fabs(v) > std::fabs(v_seen))
                       v_seen = v;
                   });
    publishJoints({{name, 0.0}});
    ros::WallDuration(0.5).sleep();
    const double p1 = jointPosition(name);
    EXPECT_GT((p1 - p0) * sign, 0.1) << name << ": " << p0 << " -> " << p1 << " rad, commanded " << 0.3 * sign;
    EXPECT_GT(v_seen * sign, 0.1) << name << ": joint_states velocity " << v_seen;
    const double p2 = jointPosition(name);
    ros::WallDuration(0.4).sleep();
    EXPECT_NEAR(jointPosition(name), p2, 1e-3) << name << " still moving after a zero command";
  }
  const auto recs = recordsSince(t0);
  expectNoMixing(recs);
  int arm_mode = 0, neck_only = 0;
  for (const auto& r : recs)
  {
    arm_mode += r.buttons[9];
    neck_only += r.buttons[10];
  }
  EXPECT_GT(arm_mode, 0) << "waist and shoulder move in arm mode (BUTTON[9])";
  EXPECT_GT(neck_only, 0) << "the neck alone is BUTTON[10]";
}

// Each joint, driven into the nearer end of its range, stops within the margin (3
// deg), one telemetry interval ahead, and says so in diagnostics; it never reaches the
// encoder's end, and it can still move away.
TEST_F(BridgeTest, EachJointStopsAtItsLimit)
{
  const auto cfg = teleop::defaultArmConfig();
  const double deg = M_PI / 180.0, margin = 3.0 * deg;
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    const std::string name = teleop::jointName(static_cast<teleop::Joint>(j));
    SCOPED_TRACE(name);
    const auto& range = cfg.joints[j].range;
    ASSERT_TRUE(waitFor([&] { return std::isfinite(jointPosition(name)); }, 5.0));
    if (name == "elbow")
    {
      // The neck moves with the elbow, and the elbow stops where that would take the
      // neck past its margin: the neck goes to the middle of its range first.
      const auto& n = cfg.joints[static_cast<int>(teleop::Joint::kNeck)].range;
      const double mid = 0.5 * (teleop::radLo(n) + teleop::radHi(n));
      for (double t = 0.0; t < 15.0 && std::fabs(jointPosition("neck") - mid) > 5.0 * deg; t += 0.1)
      {
        publishJoints({{"neck", jointPosition("neck") < mid ? 0.5 : -0.5}});
        ros::WallDuration(0.1).sleep();
      }
      publishJoints({{"neck", 0.0}});
      ros::WallDuration(0.4).sleep();
      ASSERT_NEAR(jointPosition("neck"), mid, 8.0 * deg);
    }
    const double p0 = jointPosition(name);
    const bool to_lo = p0 - teleop::radLo(range) < teleop::radHi(range) - p0;
    const double v = to_lo ? -0.6 : 0.6;
    const double end = to_lo ? teleop::radLo(range) : teleop::radHi(range);
    bool stopped = false;
    for (double t = 0.0; t < 15.0 && !stopped; t += 0.1)
    {
      publishJoints({{name, v}});
      ros::WallDuration(0.1).sleep();
      stopped = diagString("joints at a limit").find(name) != std::string::npos;
    }
    ASSERT_TRUE(stopped) << "no limit stop in diagnostics; at " << jointPosition(name) / deg << " deg";
    keepPublishing(0.6, [&] { publishJoints({{name, v}}); });
    const double at = jointPosition(name);
    keepPublishing(1.0, [&] { publishJoints({{name, v}}); });
    EXPECT_NEAR(jointPosition(name), at, 0.5 * deg) << "it moved on while commanded into the end";
    const double gap = std::fabs(at - end);
    EXPECT_GE(gap, margin - 0.5 * deg) << "inside the margin: " << gap / deg << " deg from the end";
    // At the mock's full stick (about 0.55 rad/s) and 0.2 s telemetry it stops up to
    // 7 deg before the margin.
    EXPECT_LE(gap, margin + 15.0 * deg) << "stopped " << gap / deg << " deg from the end";
    EXPECT_NE(diagString(name).find("at its limit"), std::string::npos) << diagString(name);
    // Away from the end it moves.
    keepPublishing(0.6, [&] { publishJoints({{name, -v / 2}}); });
    publishJoints({{name, 0.0}});
    ros::WallDuration(0.4).sleep();
    EXPECT_GT(std::fabs(jointPosition(name) - end), gap + 2.0 * deg);
  }
}

// The tracks come first: while cmd_vel drives, the waist waits (drive-mode packets,
// BUTTON[9] = 0); once cmd_vel is a stop it moves, after one packet with neither.
TEST_F(BridgeTest, TheTracksComeFirstThenTheWaist)
{
  ASSERT_TRUE(waitFor([&] { return std::isfinite(jointPosition("waist")); }, 5.0));
  const double w0 = jointPosition("waist");
  const auto cfg = teleop::defaultArmConfig();
  const auto& range = cfg.joints[static_cast<int>(teleop::Joint::kWaist)].range;
  const double v = w0 - teleop::radLo(range) > teleop::radHi(range) - w0 ? -0.3 : 0.3;
  const double t0 = ros::WallTime::now().toSec();
  keepPublishing(1.0,
                 [&]
                 {
                   publish(0.31, 0.0);
                   publishJoints({{"waist", v}});
                 });
  const double t1 = ros::WallTime::now().toSec();
  EXPECT_NE(diagString("waist").find("held"), std::string::npos) << diagString("waist");
  EXPECT_NEAR(jointPosition("waist"), w0, 0.2 * M_PI / 180.0) << "the waist moved while the tracks drove";
  for (const auto& r : recordsSince(t0))
  {
    EXPECT_EQ(r.buttons[9], 0);
    EXPECT_EQ(r.buttons[10], 0);
  }
  keepPublishing(1.0,
                 [&]
                 {
                   publish(0.0, 0.0);
                   publishJoints({{"waist", v}});
                 });
  publishJoints({{"waist", 0.0}});
  ros::WallDuration(0.5).sleep();
  EXPECT_GT((jointPosition("waist") - w0) * v, 0.05) << "the waist did not move once the tracks stopped";
  const auto recs = recordsSince(t0);
  expectNoMixing(recs);
  const auto first_arm =
      std::find_if(recs.begin(), recs.end(), [&](const Record& r) { return r.t > t1 && r.buttons[9]; });
  ASSERT_NE(first_arm, recs.end()) << "no arm-mode packet after the drive stopped";
  ASSERT_NE(first_arm, recs.begin());
  const Record& before = *(first_arm - 1);
  EXPECT_EQ(before.axes[0], 0);
  EXPECT_EQ(before.axes[1], 0);
  EXPECT_EQ(before.buttons[9], 0);
}

// The e-stop from each source: the ~e_stop service and the e_stop topic. While it is
// engaged every packet is all zero whatever is published, the state is latched on
// e_stop_state and in diagnostics; only the ~release service ends it (a false on
// e_stop is refused and counted), and a release restores no command.
TEST_F(BridgeTest, EStopFromEachSourceAndRelease)
{
  struct Source
  {
    const char* name;
    std::function<void()> engage, release;
  };
  auto topic = [&](bool on)
  {
    std_msgs::Bool b;
    b.data = on;
    estop_pub_.publish(b);
  };
  const std::vector<Source> sources{
      {"~e_stop service", [&] { EXPECT_TRUE(callService("e_stop")); },
       [&]
       {
         // A false on e_stop does not release: refused and counted.
         const long refused0 = diagValue("releases refused (false on e_stop)");
         topic(false);
         EXPECT_TRUE(waitFor([&] { return diagValue("releases refused (false on e_stop)") > refused0; }, 3.0))
             << "the false on e_stop was not counted as a refused release";
         EXPECT_EQ(estopState(), 1) << "a false on e_stop released the e-stop";
         EXPECT_EQ(diagString("last refused release from"), ros::this_node::getName());
         EXPECT_TRUE(callService("release"));
       }},
      {"e_stop topic", [&] { topic(true); }, [&] { EXPECT_TRUE(callService("release")); }}};
  for (const Source& src : sources)
  {
    SCOPED_TRACE(src.name);
    const double t0 = ros::WallTime::now().toSec();
    keepPublishing(0.5,
                   [&]
                   {
                     publish(0.32, 0.0);
                     publishJoints({{"flippers", 0.3}});
                   });
    ASSERT_GT(waitForAxes(t0, 0, -23047, 1.0), 0.0) << "not driving before the e-stop";
    const long ignored0 = diagValue("commands ignored during e-stop");
    // The services are found before the clock starts: the latency below is the
    // bridge's, not the master lookup's.
    ASSERT_TRUE(ros::service::waitForService(bridge_ + "/e_stop", 5000));
    ASSERT_TRUE(ros::service::waitForService(bridge_ + "/release", 5000));
    const double t_engage = ros::WallTime::now().toSec();
    src.engage();
    ASSERT_TRUE(waitFor([&] { return estopState() == 1; }, 3.0)) << "e_stop_state did not become true";
    keepPublishing(1.5,
                   [&]
                   {
                     publish(0.33, 0.2);
                     publishJoints({{"elbow", -0.3}, {"flippers", 0.3}});
                     std_msgs::Int8 g;
                     g.data = 1;
                     gripper_pub_.publish(g);
                   });
    // The robot was driving, so the first zero after t_engage is the e-stop's; from
    // it on every packet must be zero (judged by order, which loopback keeps, not by
    // a time window a slow service call could shift).
    const auto first = recordsSince(t_engage);
    const auto zero = std::find_if(first.begin(), first.end(), [](const Record& r) { return r.isZero(); });
    ASSERT_NE(zero, first.end());
    EXPECT_LT(zero->t - t_engage, 0.1) << "the e-stop's zeros go out at once, not at the next tick";
    ASSERT_GE(first.end() - zero, 5);
    for (auto r = zero; r != first.end(); ++r)
      EXPECT_TRUE(r->isZero()) << "a non-zero packet at " << std::fixed << r->t << " during the e-stop";
    EXPECT_EQ(diagString("e-stop"), "engaged");
    EXPECT_GT(diagValue("commands ignored during e-stop"), ignored0);
    // Nothing but an explicit release ends it: a zero Twist does not.
    publish(0.0, 0.0);
    ros::WallDuration(0.3).sleep();
    EXPECT_EQ(estopState(), 1);
    const double t_release = ros::WallTime::now().toSec();
    src.release();
    ASSERT_TRUE(waitFor([&] { return estopState() == 0; }, 3.0)) << "e_stop_state did not become false";
    ros::WallDuration(0.5).sleep();
    for (const auto& r : recordsSince(t_release))
      EXPECT_TRUE(r.isZero()) << "a command came back by itself after the release";
    EXPECT_EQ(diagString("e-stop"), "released");
    const double t1 = ros::WallTime::now().toSec();
    publish(0.34, 0.0);
    EXPECT_GT(waitForAxes(t1, 0, -24487, 2.0), 0.0) << "no driving after the release";
    publish(0.0, 0.0);
  }
}

// The headlight: one BUTTON[1] pulse per change, none for a repeat; its state,
// tracked from the pulses, on the latched headlight_state.
TEST_F(BridgeTest, HeadlightPulsesOncePerChange)
{
  auto light = [&](bool on)
  {
    std_msgs::Bool b;
    b.data = on;
    light_pub_.publish(b);
  };
  auto pulses = [&](double t0)
  {
    int n = 0;
    const auto recs = recordsSince(t0);
    for (std::size_t i = 0; i < recs.size(); ++i)
      n += recs[i].buttons[1] != 0 && (i == 0 || recs[i - 1].buttons[1] == 0);
    return n;
  };
  ASSERT_TRUE(waitFor([&] { return lightState() >= 0; }, 5.0)) << "no headlight_state";
  const bool start = lightState() == 1;
  const double t0 = ros::WallTime::now().toSec();
  light(!start);
  ASSERT_TRUE(waitFor([&] { return lightState() == (start ? 0 : 1); }, 3.0));
  ros::WallDuration(0.6).sleep();
  EXPECT_EQ(pulses(t0), 1);
  light(!start);  // the same again: no pulse
  ros::WallDuration(0.6).sleep();
  EXPECT_EQ(pulses(t0), 1);
  light(start);
  ASSERT_TRUE(waitFor([&] { return lightState() == (start ? 1 : 0); }, 3.0));
  ros::WallDuration(0.6).sleep();
  EXPECT_EQ(pulses(t0), 2);
  EXPECT_NE(diagString("headlight").find("tracked from the pulses"), std::string::npos) << diagString("headlight");
}

// The gripper opens and closes on its buttons and has its own watchdog; unknown
// joint names and NaN/Inf velocities are refused, counted, and stop that joint.
TEST_F(BridgeTest, GripperAndBadJointCommands)
{
  auto grip = [&](int d)
  {
    std_msgs::Int8 g;
    g.data = static_cast<std::int8_t>(d);
    gripper_pub_.publish(g);
  };
  // The first packet since t0 with button `on` set and button `off` clear.
  auto seen = [&](double t0, int on, int off)
  {
    return waitFor(
        [&]
        {
          const auto r = recordsSince(t0);
          return std::any_of(r.begin(), r.end(),
                             [&](const Record& x) { return x.buttons[on] == 1 && x.buttons[off] == 0; });
        },
        2.0);
  };
  double t0 = ros::WallTime::now().toSec();
  grip(1);
  ASSERT_TRUE(seen(t0, 0, 3)) << "no BUTTON[0] (open)";
  const double t_open = ros::WallTime::now().toSec();
  ros::WallDuration(1.0).sleep();  // no new gripper_cmd: the watchdog (0.5 s) stops it
  const auto later = recordsSince(t_open + 0.7);
  ASSERT_FALSE(later.empty());
  EXPECT_EQ(later.back().buttons[0], 0) << "the gripper kept opening without commands";
  t0 = ros::WallTime::now().toSec();
  grip(-1);
  ASSERT_TRUE(seen(t0, 3, 0)) << "no BUTTON[3] (close)";
  grip(0);
  const long refused0 = diagValue("joint commands refused (unknown name, NaN/Inf)");
  publishJoints({{"wrist", 0.2}});
  EXPECT_TRUE(
      waitFor([&] { return diagValue("joint commands refused (unknown name, NaN/Inf)") >= refused0 + 1; }, 3.0));
  EXPECT_NE(diagString("last error").find("wrist"), std::string::npos) << diagString("last error");
  // The elbow moves, then a NaN stops it at once.
  t0 = ros::WallTime::now().toSec();
  keepPublishing(0.3, [&] { publishJoints({{"elbow", -0.2}}); });
  const double t_nan = ros::WallTime::now().toSec();
  publishJoints({{"elbow", std::nan("")}});
  EXPECT_TRUE(
      waitFor([&] { return diagValue("joint commands refused (unknown name, NaN/Inf)") >= refused0 + 2; }, 3.0));
  ros::WallDuration(0.3).sleep();
  const auto after = recordsSince(t_nan + 0.05);
  ASSERT_FALSE(after.empty());
  EXPECT_EQ(after.back().axes[4], 0) << "the elbow still moving after a NaN";
  const auto before = recordsSince(t0);
  EXPECT_TRUE(std::any_of(before.begin(), before.end(), [](const Record& r) { return r.axes[4] != 0; }))
      << "the elbow never moved";
}

TEST_F(BridgeTest, BadParameterStopsStartupNamingIt)
{
  struct Case
  {
    std::string param, value;
  };
  const std::vector<Case> cases{{"rate", "500"},
                                {"robot_port", "70000"},
                                {"linear_scale", "-1"},
                                {"axis_angular", "1"},
                                {"cmd_timeout", "'soon'"}};
  for (const Case& c : cases)
  {
    std::string out;
    int rc = 0;
    if (mode_ == "node")
    {
      // A node name per case: private parameters stay on the parameter server.
      rc = runProcess(
          {SERVOSILA_BRIDGE_EXE, "__name:=bad_bridge_" + c.param, "_local_port:=15999", "_" + c.param + ":=" + c.value},
          15.0, &out);
      EXPECT_EQ(rc, 1) << c.param << ": " << out;
      EXPECT_NE(out.find("~" + c.param), std::string::npos) << c.param << ": " << out;
    }
    else
    {
      // The manager refuses to load it, and says why on /rosout.
      const std::string name = "/bad_bridge_" + c.param;
      const std::string e = servosila_test::nodeletLoadFails(
          manager_, name, "servosila_engineer/TeleopBridge",
          [&]
          {
            ros::param::set(name + "/local_port", 15999);
            XmlRpc::XmlRpcValue value;
            if (c.value == "'soon'")
              value = std::string("soon");
            else
              value = std::atoi(c.value.c_str());
            ros::param::set(name + "/" + c.param, value);
          },
          "~" + c.param);
      EXPECT_EQ(e, "") << c.param;
    }
  }
  // The bridge under test was not disturbed.
  const double t0 = ros::WallTime::now().toSec();
  publish(0.23, 0.0);
  EXPECT_GT(waitForAxes(t0, 0, -16565, 2.0), 0.0);
}

TEST_F(BridgeTest, SigintSendsStopPackets)
{
  if (mode_ != "node")
  {
    GTEST_SKIP() << "SIGINT is a property of the node process; covered in node mode";
  }
  // A second bridge, pointed at a socket of this test instead of the mock.
  transport::UdpSocket robot;
  ASSERT_EQ(robot.open(loopback("127.0.0.1", static_cast<std::uint16_t>(sigint_port_))), "");
  const std::vector<std::string> argv{SERVOSILA_BRIDGE_EXE,
                                      "__name:=sigint_bridge",
                                      "cmd_vel:=sigint_cmd_vel",
                                      "_robot_address:=127.0.0.1",
                                      "_robot_port:=" + std::to_string(sigint_port_),
                                      "_local_port:=" + std::to_string(sigint_port_ + 1),
                                      "_cmd_timeout:=5.0"};
  std::vector<char*> args;
  for (const auto& a : argv)
    args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, args[0], nullptr, nullptr, args.data(), environ), 0);
  bool exited = false;
  int status = 0;
  struct Reaper  // an ASSERT may return early: never leave the bridge running
  {
    pid_t pid;
    bool* exited;
    ~Reaper()
    {
      if (!*exited)
      {
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
      }
    }
  } reaper{pid, &exited};
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<geometry_msgs::Twist>("sigint_cmd_vel", 1);
  ASSERT_TRUE(waitFor([&] { return pub.getNumSubscribers() > 0; }, 15.0));
  geometry_msgs::Twist t;
  t.linear.x = 0.3;
  pub.publish(t);
  std::uint8_t buf[512];
  std::size_t len = 0;
  transport::Endpoint from;
  std::string err;
  bool driving = false;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(5.0);
  const auto telemetry = protocol::encodeTelemetry(protocol::TelemetryPacket{});
  while (!driving && ros::WallTime::now() < end)
  {
    pub.publish(t);  // again until it drives: the first may come before the link is up
    if (robot.receive(buf, sizeof(buf), &len, &from, 100, &err) == transport::UdpSocket::RecvStatus::kData)
    {
      // This robot answers every packet: nothing moves before the first telemetry.
      EXPECT_EQ(robot.sendTo(from, telemetry.data(), telemetry.size()), "");
      const auto d = protocol::decodeControl(buf, len);
      driving = d.ok() && d.value.axes[1] == -21607;
    }
  }
  ASSERT_TRUE(driving);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  int zeros_in_a_row = 0;
  const ros::WallTime end2 = ros::WallTime::now() + ros::WallDuration(10.0);
  while (ros::WallTime::now() < end2)
  {
    const auto st = robot.receive(buf, sizeof(buf), &len, &from, 50, &err);
    if (st == transport::UdpSocket::RecvStatus::kData)
    {
      const auto d = protocol::decodeControl(buf, len);
      ASSERT_TRUE(d.ok()) << d.reason;
      zeros_in_a_row = (d.value.axes[1] == 0 && d.value.axes[0] == 0) ? zeros_in_a_row + 1 : 0;
    }
    else if (exited)
    {
      break;  // exited and nothing more queued
    }
    if (!exited && waitpid(pid, &status, WNOHANG) == pid)
      exited = true;
  }
  EXPECT_TRUE(exited);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_GE(zeros_in_a_row, 3) << "the last packets before exit must be zero-speed";
}

// Kills the bridge under test (rosnode kill in node mode, unload in nodelet mode)
// while it is driving; it runs alone (teleop_bridge_shutdown_{node,nodelet}.test), so
// no other case depends on running before it. The command was sent just before, so the schedule sends
// non-zero packets and the watchdog's zeros would come 0.2 s apart: a burst of zeros
// can only be the shutdown's.
TEST_F(BridgeTest, StopOnShutdown)
{
  const double t0 = ros::WallTime::now().toSec();
  publish(0.3, 0.0);
  ASSERT_GT(waitForAxes(t0, 0, -21607, 2.0), 0.0);
  const double t_kill = ros::WallTime::now().toSec();
  if (mode_ == "node")
  {
    XmlRpc::XmlRpcValue args, result, payload;
    args[0] = ros::this_node::getName();
    args[1] = bridge_;
    ASSERT_TRUE(ros::master::execute("lookupNode", args, result, payload, true));
    const std::string uri = payload;
    const std::size_t a = uri.find("://") + 3, b = uri.rfind(':');
    const std::string host = uri.substr(a, b - a);
    const int port = std::atoi(uri.substr(b + 1).c_str());
    XmlRpc::XmlRpcClient client(host.c_str(), port, "/");
    XmlRpc::XmlRpcValue kargs, kresult;
    kargs[0] = ros::this_node::getName();
    kargs[1] = std::string("rostest: rosnode kill");
    ASSERT_TRUE(client.execute("shutdown", kargs, kresult));
  }
  else
  {
    ros::NodeHandle nh;
    ros::ServiceClient unload = nh.serviceClient<nodelet::NodeletUnload>(manager_ + "/unload_nodelet");
    nodelet::NodeletUnload srv;
    srv.request.name = bridge_;
    ASSERT_TRUE(unload.call(srv));
    EXPECT_TRUE(srv.response.success);
  }
  // Wait until the mock has been silent for a second.
  ASSERT_TRUE(waitFor(
      [&]
      {
        const auto recs = readRecords();
        return ros::WallTime::now().toSec() - recs.back().t > 1.0;
      },
      10.0));
  std::vector<Record> after;
  for (const auto& r : readRecords())
    if (r.t >= t_kill)
      after.push_back(r);
  ASSERT_GE(after.size(), 3u);
  int trailing_zeros = 0;
  for (auto it = after.rbegin(); it != after.rend() && it->isZero(); ++it)
    ++trailing_zeros;
  EXPECT_GE(trailing_zeros, 3) << "the last packets must be zero-speed";
  // The shutdown's zeros are a burst (kShutdownStopPackets, 10 ms apart); the
  // watchdog's and the schedule's are 0.2 s apart. Three zeros within 50 ms of each
  // other can only be the shutdown's, and they must come soon (2 s: the kill's own
  // XML-RPC and the unload service run before them).
  double burst_at = -1.0;
  for (std::size_t i = 0; i + 2 < after.size() && burst_at < 0.0; ++i)
    if (after[i].isZero() && after[i + 1].isZero() && after[i + 2].isZero() && after[i + 2].t - after[i].t < 0.05)
      burst_at = after[i].t;
  ASSERT_GE(burst_at, 0.0) << "no burst of zero-speed packets from the shutdown";
  EXPECT_LT(burst_at - t_kill, 2.0);
  std::printf("shutdown: the zero-speed burst %.0f ms after the kill was asked for\n", (burst_at - t_kill) * 1000);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "teleop_bridge_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
