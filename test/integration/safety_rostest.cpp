// rostest: the hazard table of docs/safety.md, judged on what mock_robot's motors do.
// The test starts mock_robot itself (so it can mute its telemetry with SIGUSR1 and
// read its --record-motors CSV) and the bridge (as a node it kills and restarts, or
// as a nodelet it unloads and loads again), with config/teleop.yaml's three sources:
// gamepad on joy_vel (100), gui on gui_vel (90), autonomy on cmd_vel (10).
//
// Private parameters: mode ("node" | "nodelet"), manager (nodelet mode), bridge (the
// bridge's name; its private parameters are set by the .test file), robot_port.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int8.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>

#include "servosila_test/free_port.h"
#include "servosila_test/startup_failure.h"
#include "servosila_test/wait_for.h"

extern char** environ;

using servosila_test::waitFor;

namespace
{
double wallNow()
{
  return ros::WallTime::now().toSec();
}

// One line of mock_robot's --record-motors CSV: what its motors did at time t.
struct Motors
{
  double t = 0.0;
  int speed[11] = {};  // by device id 1..10
  double position[11] = {};
  int tracks() const { return std::abs(speed[8]) + std::abs(speed[9]); }
  int forward() const { return speed[8] + speed[9]; }  // > 0 forward
};

pid_t spawn(const std::vector<std::string>& argv, const std::string& log)
{
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> args;
  for (const auto& a : argv)
    args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

void reap(pid_t* pid, int sig)
{
  if (*pid <= 0)
    return;
  kill(*pid, sig);
  waitpid(*pid, nullptr, 0);
  *pid = -1;
}

class SafetyTest : public ::testing::Test
{
protected:
  static void SetUpTestCase()
  {
    ros::NodeHandle pnh("~");
    pnh.param<std::string>("mode", mode_, "node");
    pnh.param<std::string>("manager", manager_, "/safety_manager");
    pnh.param<std::string>("bridge", bridge_, "/safety_bridge");
    pnh.param("robot_port", robot_port_, 15300);
    const std::string dir = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp");
    motors_file_ = dir + "/servosila_safety_motors_" + mode_ + "_" + std::to_string(getpid()) + ".csv";
    log_file_ = dir + "/servosila_safety_" + mode_ + "_" + std::to_string(getpid()) + ".log";
    std::remove(motors_file_.c_str());
    mock_pid_ = spawn({SERVOSILA_MOCK_EXE, "--port", std::to_string(robot_port_), "--telemetry-period", "0.2",
                       "--record-motors", motors_file_},
                      log_file_);
    // A clean e-stop state: an earlier run in this master leaves nothing behind.
    ros::param::set(bridge_ + "/e_stop_latched", false);
  }

  static void TearDownTestCase()
  {
    stopBridge(SIGINT);
    reap(&mock_pid_, SIGINT);
  }

  void SetUp() override
  {
    ASSERT_GT(mock_pid_, 0) << "mock_robot did not start";
    ros::NodeHandle nh;
    static ros::Publisher joy = nh.advertise<geometry_msgs::Twist>("joy_vel", 10);
    static ros::Publisher gui = nh.advertise<geometry_msgs::Twist>("gui_vel", 10);
    static ros::Publisher autonomy = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
    static ros::Publisher gui_joints = nh.advertise<sensor_msgs::JointState>("gui_joint_velocity_cmd", 10);
    static ros::Publisher estop = nh.advertise<std_msgs::Bool>("e_stop", 10);
    joy_ = joy;
    gui_ = gui;
    autonomy_ = autonomy;
    gui_joints_ = gui_joints;
    estop_ = estop;
    estop_sub_ = nh.subscribe("e_stop_state", 10, &SafetyTest::onEStopState, this);
    source_sub_ = nh.subscribe("active_source", 10, &SafetyTest::onActiveSource, this);
    diag_sub_ = nh.subscribe("/diagnostics", 50, &SafetyTest::onDiagnostics, this);
    spinner_.reset(new ros::AsyncSpinner(2));
    spinner_->start();
    if (bridge_pid_ <= 0 && !nodelet_loaded_)
    {
      ASSERT_TRUE(startBridge()) << "the bridge did not start";
    }
    ASSERT_TRUE(waitConnected()) << "the bridge never subscribed to every source";
    ASSERT_TRUE(waitFor([&] { return diag("link") == "up"; }, 10.0)) << "no telemetry reached the bridge";
  }

  void TearDown() override
  {
    kill(mock_pid_, SIGUSR2);  // telemetry on again, whatever the test did
    callRelease();
    spinner_->stop();
  }

  // --- the bridge's life -------------------------------------------------------
  static bool startBridge()
  {
    if (mode_ == "node")
    {
      bridge_pid_ = spawn({SERVOSILA_BRIDGE_EXE, "__name:=" + bridge_.substr(1)}, log_file_);
      return bridge_pid_ > 0;
    }
    ros::NodeHandle nh;
    nodelet::NodeletLoad srv;
    srv.request.name = bridge_;
    srv.request.type = "servosila_engineer/TeleopBridge";
    ros::ServiceClient load = nh.serviceClient<nodelet::NodeletLoad>(manager_ + "/load_nodelet");
    nodelet_loaded_ = load.waitForExistence(ros::Duration(10.0)) && load.call(srv) && srv.response.success;
    return nodelet_loaded_;
  }

  // A crash (SIGKILL) or a clean stop (SIGINT) of the node; an unload of the nodelet.
  static void stopBridge(int sig)
  {
    if (mode_ == "node")
    {
      reap(&bridge_pid_, sig);
      return;
    }
    if (!nodelet_loaded_)
      return;
    ros::NodeHandle nh;
    nodelet::NodeletUnload srv;
    srv.request.name = bridge_;
    ros::service::call(manager_ + "/unload_nodelet", srv);
    nodelet_loaded_ = false;
  }

  bool waitConnected()
  {
    return waitFor(
        [&]
        {
          return joy_.getNumSubscribers() > 0 && gui_.getNumSubscribers() > 0 && autonomy_.getNumSubscribers() > 0 &&
                 gui_joints_.getNumSubscribers() > 0 && estop_.getNumSubscribers() > 0;
        },
        20.0);
  }

  bool restartBridge(int sig)
  {
    stopBridge(sig);
    {
      std::lock_guard<std::mutex> l(mutex_);
      estop_state_ = -1;
      diag_.clear();
    }
    ros::WallDuration(0.5).sleep();
    return startBridge() && waitConnected();
  }

  // --- commands ------------------------------------------------------------------
  static geometry_msgs::Twist twist(double v, double w)
  {
    geometry_msgs::Twist t;
    t.linear.x = v;
    t.angular.z = w;
    return t;
  }

  void setEStop(bool engage)
  {
    std_msgs::Bool b;
    b.data = engage;
    estop_.publish(b);
  }

  bool callService(const std::string& name, std::string* message = nullptr)
  {
    std_srvs::Trigger srv;
    const bool ok = ros::service::waitForService(bridge_ + "/" + name, 5000) &&
                    ros::service::call(bridge_ + "/" + name, srv) && srv.response.success;
    if (message)
      *message = srv.response.message;
    return ok;
  }
  void callRelease() { callService("release"); }

  // Publishes fn() at 10 Hz for seconds.
  template <typename Fn>
  void every100ms(double seconds, Fn fn)
  {
    for (double t = 0.0; t < seconds; t += 0.1)
    {
      fn();
      ros::WallDuration(0.1).sleep();
    }
  }

  // --- what the motors did ---------------------------------------------------------
  std::vector<Motors> motorsBetween(double t0, double t1) const
  {
    std::vector<Motors> out;
    std::ifstream f(motors_file_);
    std::string line;
    while (std::getline(f, line))
    {
      std::istringstream s(line);
      std::string field;
      std::vector<double> v;
      while (std::getline(s, field, ','))
        v.push_back(std::atof(field.c_str()));
      if (v.size() != 21 || v[0] < t0 || v[0] > t1)
        continue;
      Motors m;
      m.t = v[0];
      for (int id = 1; id <= 10; ++id)
      {
        m.speed[id] = static_cast<int>(v[static_cast<std::size_t>(2 * id - 1)]);
        m.position[id] = v[static_cast<std::size_t>(2 * id)];
      }
      out.push_back(m);
    }
    return out;
  }
  // How long after t0 the motors selected by moving() stopped for good (s), as the
  // mock's records show; printed and kept as a test property for docs/safety.md
  // (a figure, not a timed assert). -1 if they never stopped.
  template <typename Moving>
  double stoppedAfter(const char* what, double t0, Moving moving) const
  {
    const auto rows = motorsBetween(t0, wallNow());
    double stop = -1.0;
    for (const Motors& m : rows)
    {
      if (moving(m))
        stop = -1.0;
      else if (stop < 0.0)
        stop = m.t - t0;
    }
    std::printf("[ figure ] %s: stopped %.3f s after the event\n", what, stop);
    ::testing::Test::RecordProperty(what, std::to_string(stop));
    return stop;
  }

  Motors motorsNow() const
  {
    ros::WallDuration(0.05).sleep();  // one record (20 ms) at least
    const auto m = motorsBetween(wallNow() - 0.2, wallNow() + 1.0);
    return m.empty() ? Motors() : m.back();
  }

  // --- what the bridge says -------------------------------------------------------------
  void onEStopState(const std_msgs::Bool::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    estop_state_ = m->data ? 1 : 0;
  }
  void onActiveSource(const std_msgs::String::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    active_source_ = m->data;
  }
  void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& m)
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& s : m->status)
    {
      if (s.name.find(bridge_.substr(1) + ": link") == std::string::npos)
        continue;
      diag_.clear();
      for (const auto& kv : s.values)
        diag_[kv.key] = kv.value;
      diag_["summary"] = s.message;
    }
  }
  int estopState()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return estop_state_;
  }
  std::string activeSource()
  {
    std::lock_guard<std::mutex> l(mutex_);
    return active_source_;
  }
  std::string diag(const std::string& key)
  {
    std::lock_guard<std::mutex> l(mutex_);
    auto it = diag_.find(key);
    return it == diag_.end() ? std::string() : it->second;
  }
  long diagNumber(const std::string& key)
  {
    const std::string v = diag(key);
    return v.empty() ? -1 : std::atol(v.c_str());
  }

  static std::string mode_, manager_, bridge_, motors_file_, log_file_;
  static int robot_port_;
  static pid_t mock_pid_, bridge_pid_;
  static bool nodelet_loaded_;

  ros::Publisher joy_, gui_, autonomy_, gui_joints_, estop_;
  ros::Subscriber estop_sub_, source_sub_, diag_sub_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::mutex mutex_;
  int estop_state_ = -1;
  std::string active_source_;
  std::map<std::string, std::string> diag_;
};

std::string SafetyTest::mode_, SafetyTest::manager_, SafetyTest::bridge_, SafetyTest::motors_file_,
    SafetyTest::log_file_;
int SafetyTest::robot_port_ = 0;
pid_t SafetyTest::mock_pid_ = -1, SafetyTest::bridge_pid_ = -1;
bool SafetyTest::nodelet_loaded_ = false;

}  // namespace

// Hazard "no arbitration": the GUI drives forward while autonomy asks to reverse;
// then the pad's dead-man zeros take over; then the pad lets go.
TEST_F(SafetyTest, AHigherSourceOwnsTheRobotAndLowerOnesAreDropped)
{
  const double t0 = wallNow();
  every100ms(2.0,
             [&]
             {
               gui_.publish(twist(0.3, 0.0));
               autonomy_.publish(twist(-0.3, 0.0));
             });
  EXPECT_EQ(activeSource(), "gui");
  const auto gui_phase = motorsBetween(t0 + 0.5, wallNow());
  ASSERT_GT(gui_phase.size(), 20u) << "no motor records from mock_robot";
  int forward = 0;
  for (const Motors& m : gui_phase)
  {
    EXPECT_GE(m.forward(), 0) << "the tracks reversed at " << std::fixed << m.t << ": autonomy got through";
    forward += m.forward() > 0;
  }
  EXPECT_GT(forward, static_cast<int>(gui_phase.size()) / 2) << "the GUI's forward did not drive the tracks";
  EXPECT_NE(diag("source autonomy").find("dropped"), std::string::npos);
  EXPECT_EQ(diag("source autonomy").find(" 0 dropped"), std::string::npos) << diag("source autonomy");

  // The pad's dead-man held with the stick centred: zeros at 10 Hz own the robot.
  const double t1 = wallNow();
  every100ms(2.0,
             [&]
             {
               joy_.publish(twist(0.0, 0.0));
               gui_.publish(twist(0.3, 0.0));
               autonomy_.publish(twist(-0.3, 0.0));
             });
  EXPECT_EQ(activeSource(), "gamepad");
  EXPECT_GE(stoppedAfter("pad_takeover_tracks", t1, [](const Motors& m) { return m.tracks() != 0; }), 0.0);
  for (const Motors& m : motorsBetween(t1 + 0.6, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t << " while the pad held them";

  // The pad lets go: after its 0.5 s timeout the GUI owns the robot again.
  const double t2 = wallNow();
  every100ms(1.5, [&] { gui_.publish(twist(0.3, 0.0)); });
  EXPECT_EQ(activeSource(), "gui");
  EXPECT_GT(motorsNow().forward(), 0) << "the GUI did not get the robot back (" << t2 << ")";
  every100ms(0.8, [] {});
  EXPECT_EQ(activeSource(), "none") << "every source silent: nobody owns the robot";
  EXPECT_EQ(motorsNow().tracks(), 0);
}

// A lock (priority 50, the .test file's) pauses autonomy (10) but not the GUI (90).
TEST_F(SafetyTest, ALockPausesTheSourcesBelowIt)
{
  ros::NodeHandle nh;
  ros::Publisher pause = nh.advertise<std_msgs::Bool>("pause_autonomy", 1, true);
  std_msgs::Bool on;
  on.data = false;
  pause.publish(on);
  ASSERT_TRUE(waitFor([&] { return pause.getNumSubscribers() > 0; }, 10.0)) << "the bridge never subscribed the lock";
  every100ms(0.8, [&] { autonomy_.publish(twist(0.3, 0.0)); });
  ASSERT_GT(motorsNow().forward(), 0) << "autonomy does not drive with the lock free";
  on.data = true;
  pause.publish(on);
  const double t0 = wallNow();
  every100ms(1.5, [&] { autonomy_.publish(twist(0.3, 0.0)); });
  EXPECT_EQ(activeSource(), "none");
  EXPECT_NE(diag("lock pause").find("engaged"), std::string::npos) << diag("lock pause");
  for (const Motors& m : motorsBetween(t0 + 0.7, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "autonomy drove at " << std::fixed << m.t << " through the lock";
  every100ms(0.8, [&] { gui_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0) << "the GUI is above the lock";
  on.data = false;
  pause.publish(on);
  every100ms(1.2, [&] { autonomy_.publish(twist(0.3, 0.0)); });
  EXPECT_EQ(activeSource(), "autonomy");
  EXPECT_GT(motorsNow().forward(), 0);
}

// Hazard "anyone can release the e-stop": a false on e_stop from another node.
TEST_F(SafetyTest, AFalseOnEStopDoesNotReleaseIt)
{
  every100ms(0.5, [&] { gui_.publish(twist(0.3, 0.0)); });
  ASSERT_GT(motorsNow().forward(), 0) << "not driving before the e-stop";
  const double t_engage = wallNow();
  setEStop(true);
  ASSERT_TRUE(waitFor([&] { return estopState() == 1; }, 3.0));
  const long refused0 = diagNumber("releases refused (false on e_stop)");
  const double t0 = wallNow();
  every100ms(1.5,
             [&]
             {
               setEStop(false);  // a node that publishes false as a heartbeat, or by mistake
               gui_.publish(twist(0.3, 0.0));
             });
  EXPECT_EQ(estopState(), 1) << "a false on e_stop released the e-stop";
  EXPECT_GE(stoppedAfter("e_stop_tracks", t_engage, [](const Motors& m) { return m.tracks() != 0; }), 0.0);
  for (const Motors& m : motorsBetween(t0 + 0.3, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t << " during the e-stop";
  EXPECT_TRUE(waitFor([&] { return diagNumber("releases refused (false on e_stop)") > refused0; }, 2.0));
  EXPECT_EQ(diag("last refused release from"), ros::this_node::getName());
  // Only ~release releases; it moves nothing by itself.
  std::string message;
  ASSERT_TRUE(callService("release", &message)) << message;
  ASSERT_TRUE(waitFor([&] { return estopState() == 0; }, 3.0));
  const double t1 = wallNow();
  every100ms(1.0, [] {});
  for (const Motors& m : motorsBetween(t1, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the robot moved after the release without a new command";
  every100ms(0.6, [&] { gui_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0) << "a new command after the release does not drive";
}

// Hazard "a release restarts motion": autonomy streams a forward command through the
// e-stop and after its release; the pad's dead-man zeros stream too. The release
// moves nothing; the pad (the highest active source) owns the robot at once; autonomy
// drives again only after it has sent a stop.
TEST_F(SafetyTest, AReleaseDoesNotRestartASourceThatKeptStreaming)
{
  ASSERT_TRUE(callService("e_stop"));
  ASSERT_TRUE(waitFor([&] { return estopState() == 1; }, 3.0));
  std::atomic<bool> quit{false}, pad{true};
  std::thread stream(
      [&]
      {
        while (!quit)
        {
          autonomy_.publish(twist(0.3, 0.0));
          if (pad)
            joy_.publish(twist(0.0, 0.0));
          ros::WallDuration(0.05).sleep();
        }
      });
  struct Join
  {
    std::atomic<bool>* quit;
    std::thread* t;
    ~Join()
    {
      *quit = true;
      if (t->joinable())
        t->join();
    }
  } join{&quit, &stream};
  ros::WallDuration(1.0).sleep();
  const double t_release = wallNow();
  ASSERT_TRUE(callService("release"));
  ros::WallDuration(0.3).sleep();
  EXPECT_EQ(activeSource(), "gamepad") << "the pad's zeros were there all along: it owns the robot after the release";
  pad = false;  // the pad lets go: autonomy, still streaming, owns the robot but is held
  ros::WallDuration(1.5).sleep();
  EXPECT_EQ(activeSource(), "autonomy");
  for (const Motors& m : motorsBetween(t_release, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t << " after the release, by themselves";
  EXPECT_NE(diag("last error").find("held since the e-stop's release"), std::string::npos) << diag("last error");
  quit = true;
  stream.join();
  autonomy_.publish(twist(0.0, 0.0));  // autonomy stops once: from here on it drives again
  every100ms(0.8, [&] { autonomy_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0) << "autonomy does not drive after its stop";
}

// Streams each of `publish` every 50 ms on a thread of its own until the object goes.
class Streaming
{
public:
  explicit Streaming(const std::function<void()>& publish)
      : thread_(
            [this, publish]
            {
              while (!quit_)
              {
                publish();
                ros::WallDuration(0.05).sleep();
              }
            })
  {
  }
  ~Streaming()
  {
    quit_ = true;
    thread_.join();
  }

private:
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

std_msgs::Int8 gripperCmd(int v)
{
  std_msgs::Int8 m;
  m.data = static_cast<std::int8_t>(v);
  return m;
}

// Hazard "a release restarts motion", per topic (issue 30): the pad in drive mode, its
// dead-man and stick held, publishes 0.3 m/s on joy_vel and a zero on joy_gripper_cmd
// every cycle (PadTeleop::update). Engaged, then released: the tracks stay still until
// the stick is let go (a zero on joy_vel) and pushed again.
TEST_F(SafetyTest, TheReleaseHoldsThePadsStickThoughItsGripperSendsZeros)
{
  // (advertised here, not in SetUp: ASourceTopicOfTheWrongTypeIsReported puts a String
  // on this topic)
  ros::NodeHandle nh;
  ros::Publisher joy_gripper = nh.advertise<std_msgs::Int8>("joy_gripper_cmd", 10);
  ASSERT_TRUE(waitFor([&] { return joy_gripper.getNumSubscribers() > 0; }, 5.0));
  ASSERT_TRUE(callService("e_stop"));
  ASSERT_TRUE(waitFor([&] { return estopState() == 1; }, 3.0));
  double t_release = 0.0;
  {
    Streaming pad(
        [&]
        {
          joy_.publish(twist(0.3, 0.0));
          joy_gripper.publish(gripperCmd(0));
        });
    ros::WallDuration(1.0).sleep();
    t_release = wallNow();
    ASSERT_TRUE(callService("release"));
    ros::WallDuration(1.5).sleep();
    EXPECT_EQ(activeSource(), "gamepad");
    for (const Motors& m : motorsBetween(t_release, wallNow()))
      EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t
                               << " after the release: the pad's zero gripper released its stick";
  }
  joy_.publish(twist(0.0, 0.0));  // the operator lets go of the stick
  every100ms(0.8, [&] { joy_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0) << "the pad does not drive after letting go and pushing again";
}

// The same for autonomy: move_base streams cmd_vel through the e-stop; after the
// release one zero on gripper_cmd (grasp_executor's ~cancel, even when idle) must not
// let cmd_vel drive the tracks.
TEST_F(SafetyTest, AZeroOnGripperCmdDoesNotReleaseAutonomysCmdVel)
{
  ros::NodeHandle nh;
  ros::Publisher gripper = nh.advertise<std_msgs::Int8>("gripper_cmd", 10);
  ASSERT_TRUE(waitFor([&] { return gripper.getNumSubscribers() > 0; }, 5.0));
  ASSERT_TRUE(callService("e_stop"));
  ASSERT_TRUE(waitFor([&] { return estopState() == 1; }, 3.0));
  {
    Streaming move_base([&] { autonomy_.publish(twist(0.3, 0.0)); });
    ros::WallDuration(1.0).sleep();
    const double t_release = wallNow();
    ASSERT_TRUE(callService("release"));
    ros::WallDuration(0.5).sleep();
    gripper.publish(gripperCmd(0));  // grasp_executor ~cancel
    ros::WallDuration(1.5).sleep();
    EXPECT_EQ(activeSource(), "autonomy");
    for (const Motors& m : motorsBetween(t_release, wallNow()))
      EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t
                               << " after the release: a zero gripper_cmd released cmd_vel";
  }
  autonomy_.publish(twist(0.0, 0.0));
  every100ms(0.8, [&] { autonomy_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0) << "autonomy does not drive after its own stop";
}

// Hazard "a respawned bridge comes up released": it crashes (SIGKILL) or is
// unloaded while engaged, and the new one comes up engaged and says why.
TEST_F(SafetyTest, ABridgeRestartedWhileEngagedComesUpEngaged)
{
  ASSERT_TRUE(callService("e_stop"));
  ASSERT_TRUE(waitFor([&] { return estopState() == 1; }, 3.0));
  ros::WallDuration(0.5).sleep();  // the state reaches the parameter server (0.1 s timer)
  ASSERT_TRUE(restartBridge(SIGKILL));
  ASSERT_TRUE(waitFor([&] { return estopState() != -1; }, 10.0)) << "no e_stop_state from the new bridge";
  EXPECT_EQ(estopState(), 1) << "the restarted bridge came up released";
  ASSERT_TRUE(waitFor([&] { return diag("link") == "up"; }, 10.0));
  EXPECT_NE(diag("e-stop reason").find("before this bridge"), std::string::npos) << diag("e-stop reason");
  const double t0 = wallNow();
  every100ms(1.5, [&] { gui_.publish(twist(0.3, 0.0)); });
  for (const Motors& m : motorsBetween(t0, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t << " after the restart";
  ASSERT_TRUE(callService("release"));
  // The GUI kept streaming through the e-stop: it moves again only after a stop.
  gui_.publish(twist(0.0, 0.0));
  every100ms(0.6, [&] { gui_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0);
  // Released, the state is released after a restart too.
  ros::WallDuration(0.3).sleep();
  ASSERT_TRUE(restartBridge(SIGINT));
  ASSERT_TRUE(waitFor([&] { return estopState() != -1; }, 10.0));
  EXPECT_EQ(estopState(), 0);
}

// Hazard "the e-stop's state is lost" (issue 30, ISO 13850: it survives a power loss of
// the controller that holds it): 20 engages, each confirmed (the ~e_stop service has
// answered), then the bridge killed (SIGKILL as a node, an unload as a nodelet) after a
// random 0-100 ms, and ~e_stop_latched set false behind its back. Every restarted
// bridge comes up engaged, from its latch file.
TEST_F(SafetyTest, AConfirmedEngageSurvivesAKillAtAnyMomentAndAParameterEdit)
{
  std::mt19937 rng(30);
  std::uniform_real_distribution<double> delay(0.0, 0.1);
  int engaged = 0;
  const int tries = 20;
  for (int i = 0; i < tries; ++i)
  {
    ASSERT_TRUE(callService("release"));
    ASSERT_TRUE(callService("e_stop")) << "try " << i;
    ros::WallDuration(delay(rng)).sleep();
    stopBridge(SIGKILL);
    ros::param::set(bridge_ + "/e_stop_latched", false);  // anyone's rosparam set
    {
      std::lock_guard<std::mutex> l(mutex_);
      estop_state_ = -1;
      diag_.clear();
    }
    ASSERT_TRUE(startBridge() && waitConnected()) << "try " << i;
    ASSERT_TRUE(waitFor([&] { return estopState() != -1; }, 10.0)) << "no e_stop_state, try " << i;
    engaged += estopState() == 1 ? 1 : 0;
    EXPECT_EQ(estopState(), 1) << "try " << i << ": the bridge came up released";
  }
  std::printf("a confirmed engage survived %d of %d kills\n", engaged, tries);
  EXPECT_TRUE(waitFor([&] { return diag("e-stop reason").find("before this bridge") != std::string::npos; }, 5.0))
      << diag("e-stop reason");
}

// The same after a master restart: a bridge of the same name under a new master, whose
// parameter server knows nothing, comes up engaged from the file. As a node only: a
// nodelet's manager belongs to this test's master (the nodelet case is the unload and
// reload of AConfirmedEngageSurvives...), so safety_nodelet.test leaves it out.
TEST_F(SafetyTest, AnEngagedBridgeComesUpEngagedUnderANewMaster)
{
  ASSERT_TRUE(callService("e_stop"));
  ASSERT_TRUE(waitFor([&] { return estopState() == 1; }, 3.0));
  if (mode_ != "node")
    GTEST_SKIP() << "a bridge process under another master (safety_nodelet.test filters this case out)";
  stopBridge(SIGKILL);
  const int port = servosila_test::freePort();
  const std::string uri = "ROS_MASTER_URI=http://localhost:" + std::to_string(port);
  const std::string log = log_file_ + ".new_master";
  pid_t master = spawn({"/usr/bin/env", uri, "rosmaster", "--core", "-p", std::to_string(port)}, log);
  ASSERT_GT(master, 0);
  pid_t bridge = spawn({"/usr/bin/env", uri, SERVOSILA_BRIDGE_EXE, "__name:=" + bridge_.substr(1)}, log);
  ASSERT_GT(bridge, 0);
  std::string text;
  const bool said = waitFor(
      [&]
      {
        std::ifstream in(log);
        std::stringstream ss;
        ss << in.rdbuf();
        text = ss.str();
        return text.find("E-STOP engaged at start") != std::string::npos;
      },
      15.0);
  reap(&bridge, SIGINT);
  reap(&master, SIGINT);
  EXPECT_TRUE(said) << "the bridge under a new master did not come up engaged; its log:\n" << text;
  EXPECT_NE(text.find(".latch says it was engaged"), std::string::npos) << text;
  ASSERT_TRUE(startBridge() && waitConnected());
  ASSERT_TRUE(waitFor([&] { return estopState() != -1; }, 10.0));
  EXPECT_EQ(estopState(), 1);
}

// Hazards "stale telemetry" and "link down": the telemetry stops while the tracks
// and the elbow are commanded. Both stop within link_timeout (1 s here); the bridge
// goes on sending zero packets; motion resumes on a command after the link is back.
TEST_F(SafetyTest, TelemetryLostWhileCommandedStopsTracksAndJoints)
{
  // The arm starts outstretched, its gripper 5.5 cm over the ground: the elbow folding
  // down would take it there, where the collision check stops it. The shoulder lifts
  // it clear first (its own motion, with the tracks still).
  sensor_msgs::JointState lift;
  lift.name = {"shoulder"};
  lift.velocity = {0.5};
  every100ms(1.5, [&] { gui_joints_.publish(lift); });
  lift.velocity = {0.0};
  gui_joints_.publish(lift);
  sensor_msgs::JointState elbow;
  elbow.name = {"elbow"};
  elbow.velocity = {-0.2};
  auto command = [&]
  {
    gui_.publish(twist(0.25, 0.0));
    gui_joints_.publish(elbow);
  };
  every100ms(1.0, command);
  const Motors before = motorsNow();
  ASSERT_GT(before.forward(), 0) << "not driving";
  ASSERT_NE(before.speed[4], 0) << "the elbow does not move";
  ASSERT_EQ(kill(mock_pid_, SIGUSR1), 0);
  const double t_mute = wallNow();
  every100ms(3.0, command);
  EXPECT_EQ(diag("link"), "down");
  EXPECT_GE(stoppedAfter("link_lost_tracks", t_mute, [](const Motors& m) { return m.tracks() != 0; }), 0.0);
  EXPECT_GE(stoppedAfter("link_lost_elbow", t_mute, [](const Motors& m) { return m.speed[4] != 0; }), 0.0);
  const auto after = motorsBetween(t_mute + 1.0 + 0.5, wallNow());  // link_timeout + one send and the ramp
  ASSERT_GT(after.size(), 20u);
  for (const Motors& m : after)
  {
    EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t << " with the link down";
    EXPECT_EQ(m.speed[4], 0) << "the elbow moved at " << std::fixed << m.t << " with the link down";
  }
  // The elbow's readings went stale (joint_position_timeout 0.5 s in the .test file)
  // before the link went down (1 s): the elbow stopped while the tracks still ran at
  // their full speed, for about 0.5 s (the link rule alone stops both in one packet).
  double t_elbow = -1.0, t_tracks = -1.0;
  for (const Motors& m : motorsBetween(t_mute, wallNow()))
  {
    if (t_elbow < 0.0 && m.speed[4] == 0)
      t_elbow = m.t;
    if (t_tracks < 0.0 && m.forward() < before.forward())
      t_tracks = m.t;
  }
  ASSERT_GT(t_elbow, 0.0);
  ASSERT_GT(t_tracks, 0.0);
  EXPECT_GE(t_tracks - t_elbow, 0.2) << "the elbow did not stop on its stale position before the link went down";
  // The mock's own watchdog never fired: the bridge kept sending (zeros).
  EXPECT_NE(diagNumber("link-down stops"), 0);
  ASSERT_EQ(kill(mock_pid_, SIGUSR2), 0);
  ASSERT_TRUE(waitFor([&] { return diag("link") == "up"; }, 3.0));
  every100ms(1.0, command);
  const Motors back = motorsNow();
  EXPECT_GT(back.forward(), 0) << "no motion on a new command after the link came back";
  EXPECT_NE(back.speed[4], 0);
}

// Hazard "before the first telemetry": a bridge that has never heard the robot moves
// nothing, and says it is waiting.
TEST_F(SafetyTest, NothingMovesBeforeTheFirstTelemetry)
{
  ASSERT_EQ(kill(mock_pid_, SIGUSR1), 0);
  ros::WallDuration(0.3).sleep();
  ASSERT_TRUE(restartBridge(SIGINT));
  ASSERT_TRUE(waitFor([&] { return diag("link") == "waiting for telemetry"; }, 10.0)) << diag("link");
  EXPECT_NE(diag("summary").find("waiting for telemetry"), std::string::npos) << diag("summary");
  const double t0 = wallNow();
  every100ms(1.5, [&] { gui_.publish(twist(0.3, 0.0)); });
  for (const Motors& m : motorsBetween(t0, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the tracks moved before any telemetry";
  EXPECT_GT(diagNumber("commands refused: link not up"), 0);
  ASSERT_EQ(kill(mock_pid_, SIGUSR2), 0);
  ASSERT_TRUE(waitFor([&] { return diag("link") == "up"; }, 3.0));
  every100ms(0.6, [&] { gui_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0);
}

// Hazard "a wireless station goes silent": with ~e_stop_heartbeat_timeout set, the
// station's silence engages the e-stop; a release needs the heartbeat back.
TEST_F(SafetyTest, HeartbeatSilenceEngagesTheEStop)
{
  ros::param::set(bridge_ + "/e_stop_heartbeat_timeout", 1.0);
  std::atomic<bool> beating{true}, quit{false};
  std::thread heart(
      [&]
      {
        while (!quit)
        {
          if (beating)
            setEStop(false);
          ros::WallDuration(0.25).sleep();
        }
      });
  struct Cleanup
  {
    std::atomic<bool>* quit;
    std::thread* heart;
    ~Cleanup()
    {
      *quit = true;
      heart->join();
      ros::param::del(bridge_ + "/e_stop_heartbeat_timeout");
    }
  } cleanup{&quit, &heart};
  ASSERT_TRUE(restartBridge(SIGINT));
  ASSERT_TRUE(waitFor([&] { return diag("link") == "up"; }, 10.0));
  ASSERT_TRUE(waitFor([&] { return diag("e-stop heartbeat age (s)") != ""; }, 5.0)) << "the heartbeat is not on";
  callRelease();  // it may have engaged before this heartbeat reached the new bridge
  ASSERT_TRUE(waitFor([&] { return estopState() == 0; }, 3.0));
  every100ms(0.8, [&] { gui_.publish(twist(0.3, 0.0)); });
  ASSERT_GT(motorsNow().forward(), 0);
  beating = false;
  const double t_silent = wallNow();
  every100ms(2.0, [&] { gui_.publish(twist(0.3, 0.0)); });
  EXPECT_EQ(estopState(), 1) << "1 s of silence did not engage the e-stop";
  EXPECT_GE(stoppedAfter("heartbeat_silence_tracks", t_silent, [](const Motors& m) { return m.tracks() != 0; }), 0.0);
  for (const Motors& m : motorsBetween(t_silent + 1.0 + 0.4, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the tracks moved at " << std::fixed << m.t << " with the station silent";
  std::string message;
  EXPECT_FALSE(callService("release", &message)) << "released while the station is silent";
  EXPECT_NE(message.find("heartbeat"), std::string::npos) << message;
  beating = true;
  ros::WallDuration(0.5).sleep();
  ASSERT_TRUE(callService("release", &message)) << message;
  const double t1 = wallNow();
  every100ms(0.8, [] {});
  for (const Motors& m : motorsBetween(t1, wallNow()))
    EXPECT_EQ(m.tracks(), 0) << "the release moved the robot by itself";
  quit = true;
  heart.join();
  heart = std::thread([] {});
  ros::param::del(bridge_ + "/e_stop_heartbeat_timeout");
  ASSERT_TRUE(restartBridge(SIGINT));  // the other cases run without the heartbeat
}

// Bad input: a source whose topic carries another type is refused, with a clear error.
TEST_F(SafetyTest, ASourceTopicOfTheWrongTypeIsReported)
{
  ros::NodeHandle nh;
  ros::Publisher wrong = nh.advertise<std_msgs::String>("joy_gripper_cmd", 1);
  EXPECT_TRUE(waitFor([&] { return diag("type error").find("joy_gripper_cmd") != std::string::npos; }, 5.0))
      << "no diagnostics about /joy_gripper_cmd carrying std_msgs/String";
  EXPECT_NE(diag("type error").find("std_msgs/String, not std_msgs/Int8"), std::string::npos) << diag("type error");
  // The bridge keeps working.
  every100ms(0.6, [&] { gui_.publish(twist(0.3, 0.0)); });
  EXPECT_GT(motorsNow().forward(), 0);
}

// Bad config: a twist_mux list with a missing field, a duplicate name or a negative
// timeout or priority stops start-up, naming the entry.
TEST_F(SafetyTest, ABadSourceListStopsStartupNamingTheEntry)
{
  if (mode_ != "node")
    GTEST_SKIP() << "start-up failures of the node process (safety_nodelet.test filters this case out)";
  struct Case
  {
    const char* field;
    XmlRpc::XmlRpcValue value;
    const char* expected;
  };
  auto entry = [](const char* name, const char* topic, double timeout, int priority)
  {
    XmlRpc::XmlRpcValue e;
    e["name"] = std::string(name);
    e["topic"] = std::string(topic);
    e["timeout"] = timeout;
    e["priority"] = priority;
    return e;
  };
  std::vector<std::pair<XmlRpc::XmlRpcValue, std::string>> cases;
  XmlRpc::XmlRpcValue missing;
  missing[0] = entry("pad", "joy_vel", 0.5, 100);
  missing[1] = entry("gui", "gui_vel", 0.5, 90);
  missing[1].clear();
  missing[1]["name"] = std::string("gui");
  missing[1]["topic"] = std::string("gui_vel");
  missing[1]["priority"] = 90;
  cases.emplace_back(missing, "topics[1]: no 'timeout'");
  XmlRpc::XmlRpcValue duplicate;
  duplicate[0] = entry("pad", "joy_vel", 0.5, 100);
  duplicate[1] = entry("pad", "gui_vel", 0.5, 90);
  cases.emplace_back(duplicate, "topics[1] (pad): duplicate name 'pad'");
  XmlRpc::XmlRpcValue negative_timeout;
  negative_timeout[0] = entry("pad", "joy_vel", -0.5, 100);
  cases.emplace_back(negative_timeout, "topics[0] (pad): timeout -0.5 must be >= 0 s");
  XmlRpc::XmlRpcValue negative_priority;
  negative_priority[0] = entry("pad", "joy_vel", 0.5, -1);
  cases.emplace_back(negative_priority, "topics[0] (pad): priority -1 must be in 0..255");
  for (std::size_t i = 0; i < cases.size(); ++i)
  {
    const std::string name = "/bad_mux_" + std::to_string(i);
    ros::param::set(name + "/topics", cases[i].first);
    ros::param::set(name + "/local_port", 15399);
    std::string out;
    const int rc = servosila_test::runProcess({SERVOSILA_BRIDGE_EXE, "__name:=" + name.substr(1)}, 15.0, &out);
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find(cases[i].second), std::string::npos) << "expected '" << cases[i].second << "' in: " << out;
    EXPECT_NE(out.find("~topics"), std::string::npos) << out;
    ros::param::del(name);
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "safety_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
