// square_drive: the demo's scripted drive. Publishes cmd_vel for a square (drive a
// side, turn 90 degrees left, four times), prints the robot's telemetry as it
// arrives and the bridge's dead-reckoned pose after every leg, then stops and exits.
//
// Each leg closes the loop on the bridge's odometry, never on square_drive's own
// clock: the bridge integrates what it sends from the moment a command reaches it, and
// a command can arrive late or not at all (over UDPROS the first cmd_vel datagrams
// after the connection are often lost: the first side came out 0.02 m short). So a leg
// starts when odom shows the commanded speed, ends when odom (extrapolated at that
// speed between its messages, as the bridge integrates) reaches the corner or the
// heading, and is over when odom shows the stop; the pose printed is that fresh one.
// A residual beyond ~tolerance / ~yaw_tolerance is driven out (at most
// ~max_corrections times), and the robot stands still for ~settle before the next leg,
// so that its tracks, which accelerate, have really stopped.
//
// Safety: square_drive never trusts the bridge's clock. Each odom is stamped with the
// local wall time when it arrives and counted (a local sequence number): a command is
// acknowledged by an odom received after it went out that shows it, and the goal is
// extrapolated from the arrival time. Every move has a hard deadline
// (1.5 * distance / speed + ~ack_timeout), after which it stops the robot and fails.
// Every exit path (an error, an exception, SIGINT/SIGTERM, the end) publishes a burst
// of zero cmd_vel before ros::shutdown(), so the robot does not depend on the bridge's
// cmd_vel timeout to stop. A shutdown ROS itself starts (rosnode kill, a node of the
// same name, the master gone) leaves nothing to publish with: then the bridge's
// timeout (0.5 s) stops it.
#include <ros/ros.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <mutex>
#include <string>

#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>

#include "servosila_engineer/Telemetry.h"

namespace
{
/// Set by SIGINT / SIGTERM: stop the robot and exit.
std::atomic<bool> g_stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");
}  // namespace

extern "C" void squareDriveOnSignal(int /*signal*/)
{
  g_stop_requested.store(true);
}

namespace
{
/// True while square_drive may go on driving.
bool running()
{
  return ros::ok() && !g_stop_requested.load();
}

/// One odom message, as far as square_drive uses it.
struct Odom
{
  ros::WallTime received;        ///< local wall time when it arrived (never the bridge's stamp)
  std::uint64_t seq = 0;         ///< local count of odom messages, 1 for the first
  double x = 0, y = 0, yaw = 0;  ///< m, m, rad
  double v = 0, w = 0;           ///< the speeds in effect: what the bridge last sent
};

std::mutex g_mutex;
std::condition_variable g_odom_cv;
Odom g_odom;
bool g_have_odom = false;

double yawOf(const nav_msgs::Odometry& o)
{
  const auto& q = o.pose.pose.orientation;
  double roll = 0, pitch = 0, yaw = 0;
  tf2::Matrix3x3(tf2::Quaternion(q.x, q.y, q.z, q.w)).getRPY(roll, pitch, yaw);
  return yaw;
}

double wrap(double a)
{
  return std::remainder(a, 2.0 * M_PI);
}

void printPose(const char* what, const Odom& o)
{
  std::printf("%-22s odom x=%+.3f m  y=%+.3f m  yaw=%+7.2f deg\n", what, o.x, o.y, o.yaw * 180.0 / M_PI);
  std::fflush(stdout);
}

void onTelemetry(const servosila_engineer::Telemetry::ConstPtr& t)
{
  int right = 0, left = 0;
  long right_pos = 0, left_pos = 0;
  for (const auto& m : t->motors)
  {
    if (m.device_id == 8)
    {
      right = m.speed;
      right_pos = m.position;
    }
    else if (m.device_id == 9)
    {
      left = m.speed;
      left_pos = m.position;
    }
  }
  std::printf("  telemetry tick %8llu ms: %zu motors, right_track speed %+6d pos %ld, left_track speed %+6d pos %ld\n",
              static_cast<unsigned long long>(t->tick), t->motors.size(), right, right_pos, left, left_pos);
  std::fflush(stdout);
}

void onOdom(const nav_msgs::Odometry::ConstPtr& o)
{
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    g_odom.received = ros::WallTime::now();
    ++g_odom.seq;
    g_odom.x = o->pose.pose.position.x;
    g_odom.y = o->pose.pose.position.y;
    g_odom.yaw = yawOf(*o);
    g_odom.v = o->twist.twist.linear.x;
    g_odom.w = o->twist.twist.angular.z;
    g_have_odom = true;
  }
  g_odom_cv.notify_all();
}

struct Settings
{
  double rate = 10.0;            ///< Hz of cmd_vel
  double ack_timeout = 5.0;      ///< s for odom to show a command
  double settle = 0.5;           ///< s standing still after each leg
  double tolerance = 0.005;      ///< m
  double yaw_tolerance = 0.005;  ///< rad
  int max_corrections = 3;
};

// A changed command goes out at once, a repeated one at ~rate, across calls.
ros::WallTime g_next_publish;
double g_last_v = 0.0, g_last_w = 0.0;

/// Publishes zero cmd_vel `count` times, `period` apart: the stop on every exit path,
/// not left to the bridge's cmd_vel timeout. Several, as cmd_vel may go over UDPROS.
void stopBurst(ros::Publisher& pub, int count = 5, double period = 0.02)
{
  const geometry_msgs::Twist zero;
  for (int i = 0; i < count && ros::ok(); ++i)
  {
    pub.publish(zero);
    ros::WallDuration(period).sleep();
  }
  g_last_v = 0.0;
  g_last_w = 0.0;
  g_next_publish = ros::WallTime::now();
}

/// Stops the robot when it goes out of scope (every return of the drive, an error or
/// not); must be destroyed before ros::shutdown().
class StopGuard
{
public:
  explicit StopGuard(ros::Publisher& pub) : pub_(pub) {}
  ~StopGuard() { stopBurst(pub_); }
  StopGuard(const StopGuard&) = delete;
  StopGuard& operator=(const StopGuard&) = delete;
  StopGuard(StopGuard&&) = delete;
  StopGuard& operator=(StopGuard&&) = delete;

private:
  ros::Publisher& pub_;
};

/// Publishes (v, w) at ~rate until odom satisfies done (given the latest odom) or
/// until the wall time `until`; true with *out the odom that satisfied it. False at
/// `until` or when square_drive is to stop (see running()).
template <typename Done>
bool publishUntil(ros::Publisher& pub, double v, double w, const Settings& s, const ros::WallTime& until, Done done,
                  Odom* out)
{
  if (v != g_last_v || w != g_last_w)
    g_next_publish = ros::WallTime();
  g_last_v = v;
  g_last_w = w;
  geometry_msgs::Twist t;
  t.linear.x = v;
  t.angular.z = w;
  std::unique_lock<std::mutex> lock(g_mutex);
  while (running())
  {
    const ros::WallTime now = ros::WallTime::now();
    if (now >= g_next_publish)
    {
      lock.unlock();
      pub.publish(t);
      lock.lock();
      g_next_publish = now + ros::WallDuration(1.0 / s.rate);
    }
    if (g_have_odom && done(g_odom))
    {
      *out = g_odom;
      return true;
    }
    if (now >= until)
      return false;
    const double wait = std::max(0.0, (std::min(g_next_publish, until) - now).toSec());
    g_odom_cv.wait_for(lock, std::chrono::duration<double>(std::min(wait, 0.05)));
  }
  return false;
}

/// What a failed wait means: interrupted, or `what`.
std::string failure(const std::string& what)
{
  return running() ? what : "interrupted (SIGINT/SIGTERM or ROS shutdown)";
}

/// The end of a move: commands the stop and waits, at most ~ack_timeout, for an odom
/// received after the stop went out that shows it; *stopped is that odom. An empty
/// string on success, else what went wrong.
std::string stopAndConfirm(ros::Publisher& pub, const Settings& s, Odom* stopped)
{
  std::uint64_t stop_seq = 0;
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    stop_seq = g_odom.seq;
  }
  if (!publishUntil(
          pub, 0.0, 0.0, s, ros::WallTime::now() + ros::WallDuration(s.ack_timeout),
          [&](const Odom& o) { return o.seq > stop_seq && o.v == 0.0 && o.w == 0.0; }, stopped))
    return failure("odom does not show the stop after " + std::to_string(s.ack_timeout) + " s");
  return "";
}

/// One motion at (v, w), v or w zero, closed on odom: remaining(odom) is what is left
/// in the direction of motion (m or rad, > 0 before the goal). Waits for odom to show
/// the speed (the bridge has the command), stops when odom, extrapolated at that
/// speed from its local arrival time, reaches the goal, and waits for odom to show the
/// stop; *stopped is that odom. A hard deadline of 1.5 * remaining / speed +
/// ~ack_timeout from the command bounds the whole motion: past it, the robot is
/// stopped and the move fails. An empty string on success, else what went wrong.
template <typename Remaining>
std::string move(ros::Publisher& pub, double v, double w, Remaining remaining, const Settings& s, Odom* stopped)
{
  const bool linear = v != 0.0;
  const double sign = linear ? (v > 0 ? 1.0 : -1.0) : (w > 0 ? 1.0 : -1.0);
  const double commanded = std::fabs(linear ? v : w);
  const char* unit = linear ? "m" : "rad";
  const auto moving = [&](const Odom& o)
  { return linear ? (o.v * sign > 0 && o.w == 0.0) : (o.w * sign > 0 && o.v == 0.0); };
  // The odom received so far: an acknowledgement must come after it.
  std::uint64_t sent_seq = 0;
  double remaining0 = 0.0;
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    sent_seq = g_odom.seq;
    remaining0 = remaining(g_odom);
  }
  const double allowed = 1.5 * std::fabs(remaining0) / commanded + s.ack_timeout;
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(allowed);
  const auto overdue = [&](const char* what)
  {
    stopBurst(pub);
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "%s after %.2f s, the move's deadline (1.5 * %.3f %s / %.3f %s/s + ~ack_timeout): stopped", what,
                  allowed, std::fabs(remaining0), unit, commanded, unit);
    return std::string(buf);
  };
  Odom ack;
  if (!publishUntil(
          pub, v, w, s, std::min(deadline, ros::WallTime::now() + ros::WallDuration(s.ack_timeout)),
          [&](const Odom& o) { return o.seq > sent_seq && moving(o); }, &ack))
    return failure("odom does not show the command after " + std::to_string(s.ack_timeout) +
                   " s (e-stop engaged, link down, or another source owns the robot?)");
  // Where odom says the goal is reached: the bridge integrates the speed it sent,
  // constant until the next command, so the arrival time plus what remains over that
  // speed. Later odom of the same motion (one per bridge packet) refines the estimate.
  const auto goalTime = [&](const Odom& o)
  {
    const double speed = std::fabs(linear ? o.v : o.w);
    return o.received + ros::WallDuration(std::max(0.0, remaining(o)) / speed);
  };
  Odom latest = ack;
  while (remaining(latest) > 0.0)
  {
    const ros::WallTime goal = goalTime(latest);
    const ros::WallTime now = ros::WallTime::now();
    if (now >= goal)
      break;  // the extrapolated remaining is <= 0
    if (now >= deadline)
      return overdue("the goal is not reached");
    Odom o;
    if (publishUntil(
            pub, v, w, s, std::min(goal, deadline), [&](const Odom& x) { return x.seq > latest.seq; }, &o))
    {
      if (!moving(o))
      {
        stopBurst(pub);
        return "odom shows the robot no longer moving mid-move (bridge cmd_vel timeout, e-stop, or another source?): "
               "stopped";
      }
      latest = o;
    }
    else if (!running())
      return failure("");
  }
  return stopAndConfirm(pub, s, stopped);
}

/// A leg: a move, then corrections while the residual is beyond tolerance.
template <typename Remaining>
std::string leg(ros::Publisher& pub, bool linear, double speed, Remaining remaining, double tolerance,
                const Settings& s, const char* unit, double unit_scale, Odom* done)
{
  std::string err = move(pub, linear ? speed : 0.0, linear ? 0.0 : speed, remaining, s, done);
  for (int i = 0; err.empty() && i < s.max_corrections && std::fabs(remaining(*done)) > tolerance; ++i)
  {
    const double r = remaining(*done);
    std::printf("  residual %+.3f %s: correcting\n", r * unit_scale, unit);
    const double sv = r > 0 ? speed : -speed;
    err = move(
        pub, linear ? sv : 0.0, linear ? 0.0 : sv, [&](const Odom& o) { return r > 0 ? remaining(o) : -remaining(o); },
        s, done);
  }
  if (!err.empty())
    return err;
  if (const double r = remaining(*done); std::fabs(r) > tolerance)
  {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "residual %+.3f %s still beyond the tolerance %.3f %s after %d corrections",
                  r * unit_scale, unit, tolerance * unit_scale, unit, s.max_corrections);
    return buf;
  }
  // Standing still, so the tracks have stopped before the next leg starts.
  Odom ignored;
  publishUntil(
      pub, 0.0, 0.0, s, ros::WallTime::now() + ros::WallDuration(s.settle), [](const Odom&) { return false; },
      &ignored);
  if (!running())
    return failure("");
  std::lock_guard<std::mutex> lock(g_mutex);
  *done = g_odom;
  return "";
}

/// The drive's parameters: the square, the speeds, and the Settings of every move.
struct DriveParams
{
  double side = 0.0;        ///< m
  double speed = 0.0;       ///< m/s along a side
  double turn_speed = 0.0;  ///< rad/s in a turn
  double wait = 0.0;        ///< s for the bridge (~wait_for_bridge)
  Settings s;
};

/// The private parameters, in the order square_drive has always read them.
DriveParams readParams(ros::NodeHandle& pnh)
{
  DriveParams p;
  p.side = pnh.param("side", 1.0);
  p.speed = pnh.param("speed", 0.3);
  p.turn_speed = pnh.param("turn_speed", 0.6);
  p.wait = pnh.param("wait_for_bridge", 10.0);
  Settings& s = p.s;
  s.rate = pnh.param("rate", s.rate);
  s.settle = pnh.param("settle", s.settle);
  s.tolerance = pnh.param("tolerance", s.tolerance);
  s.yaw_tolerance = pnh.param("yaw_tolerance", s.yaw_tolerance);
  s.max_corrections = pnh.param("max_corrections", s.max_corrections);
  s.ack_timeout = pnh.param("ack_timeout", s.ack_timeout);
  return p;
}

/// Refuses the parameters out of range and simulated time: ROS_FATAL of the first
/// thing wrong and false; true if the drive may start.
bool setupAcceptable(const DriveParams& p)
{
  const Settings& s = p.s;
  if (!(p.side > 0 && p.speed > 0 && p.turn_speed > 0 && p.wait > 0 && s.settle >= 0 && s.tolerance > 0 &&
        s.yaw_tolerance > 0 && s.max_corrections >= 0 && s.ack_timeout > 0))
  {
    ROS_FATAL(
        "square_drive: ~side, ~speed, ~turn_speed, ~wait_for_bridge, ~tolerance, ~yaw_tolerance, ~ack_timeout must "
        "be > 0, ~settle and ~max_corrections >= 0");
    return false;
  }
  if (!(s.rate >= 5.0 && s.rate <= 100.0))
  {
    ROS_FATAL(
        "square_drive: ~rate %g Hz must be in [5, 100]: the bridge stops the robot after its cmd_timeout (0.5 s) "
        "without cmd_vel, so at least 2 messages per cmd_timeout keep a lost one from stopping a leg",
        s.rate);
    return false;
  }
  if (ros::Time::isSimTime())  // roscpp reads /use_sim_time at start-up
  {
    ROS_FATAL(
        "square_drive: /use_sim_time is set: refused. square_drive extrapolates odom in wall time while the bridge "
        "would integrate in sim time, so a leg would not end where it should");
    return false;
  }
  return true;
}

/// Waits at most `wait` s for the bridge: a cmd_vel subscriber, then an odom (while
/// publishing the stop); true with *start that odom, else ROS_FATAL and false.
bool waitForBridge(ros::Publisher& pub, double wait, const Settings& s, Odom* start)
{
  // The bridge is there when it takes cmd_vel and its odom (5 Hz) comes in.
  const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(wait);
  const bool ready = [&]
  {
    while (running() && pub.getNumSubscribers() == 0 && ros::WallTime::now() < give_up)
      ros::WallDuration(0.05).sleep();
    return pub.getNumSubscribers() > 0 && publishUntil(
                                              pub, 0.0, 0.0, s, give_up, [](const Odom&) { return true; }, start);
  }();
  if (!ready)
  {
    if (!running())
      ROS_FATAL("square_drive: interrupted before the drive: stopped");
    else
      ROS_FATAL("square_drive: no cmd_vel subscriber or no odom after %.1f s: is teleop_bridge running?", wait);
    return false;
  }
  return true;
}

/// Corner k (taken modulo 4) of the square with sides `side`, in odom, from the start pose.
void corner(const Odom& start, double side, int k, double* x, double* y)
{
  const double c[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const double ux = c[k % 4][0] * side, uy = c[k % 4][1] * side;
  *x = start.x + ux * std::cos(start.yaw) - uy * std::sin(start.yaw);
  *y = start.y + ux * std::sin(start.yaw) + uy * std::cos(start.yaw);
}

/// Side k + 1 of the square, along heading h to corner k + 1, and its pose printed;
/// on failure stops the robot, ROS_FATAL and false.
bool driveSide(ros::Publisher& pub, const DriveParams& p, const Odom& start, int k, double h, Odom* done)
{
  double gx = 0, gy = 0;
  corner(start, p.side, k + 1, &gx, &gy);
  // What is left of the side along its heading, to the next corner.
  const auto along = [&](const Odom& o) { return (gx - o.x) * std::cos(h) + (gy - o.y) * std::sin(h); };
  const std::string err = leg(pub, true, p.speed, along, p.s.tolerance, p.s, "m", 1.0, done);
  if (!err.empty())
  {
    stopBurst(pub);
    ROS_FATAL("square_drive: side %d: %s", k + 1, err.c_str());
    return false;
  }
  char label[64];
  std::snprintf(label, sizeof(label), "side %d done", k + 1);
  printPose(label, *done);
  return true;
}

/// Turn k + 1 of the square, 90 degrees left of heading h, and its pose printed; on
/// failure stops the robot, ROS_FATAL and false.
bool turnLeft(ros::Publisher& pub, const DriveParams& p, int k, double h, Odom* done)
{
  const double heading = wrap(h + 0.5 * M_PI);
  const auto turn_left = [&](const Odom& o) { return wrap(heading - o.yaw); };
  const std::string err = leg(pub, false, p.turn_speed, turn_left, p.s.yaw_tolerance, p.s, "deg", 180.0 / M_PI, done);
  if (!err.empty())
  {
    stopBurst(pub);
    ROS_FATAL("square_drive: turn %d: %s", k + 1, err.c_str());
    return false;
  }
  char label[64];
  std::snprintf(label, sizeof(label), "turn %d done", k + 1);
  printPose(label, *done);
  return true;
}

/// The four sides and turns from the start pose; false (after ROS_FATAL) at the first
/// that fails.
bool driveSquare(ros::Publisher& pub, const DriveParams& p, const Odom& start)
{
  // The square's corners and headings in odom, from the start pose.
  Odom done = start;
  for (int k = 0; k < 4; ++k)
  {
    const double h = start.yaw + 0.5 * M_PI * k;
    if (!driveSide(pub, p, start, k, h, &done))
      return false;
    if (!turnLeft(pub, p, k, h, &done))
      return false;
  }
  return true;
}

/// After the square: a stop for 1.5 s, then the final pose and the closing error; 0,
/// or 1 (ROS_FATAL) if interrupted.
int finishSquare(ros::Publisher& pub, const Settings& s, const Odom& start)
{
  // A stop, and time for the last telemetry.
  Odom ignored;
  publishUntil(
      pub, 0.0, 0.0, s, ros::WallTime::now() + ros::WallDuration(1.5), [](const Odom&) { return false; }, &ignored);
  if (!running())
  {
    ROS_FATAL("square_drive: interrupted after the square: stopped");
    return 1;
  }
  Odom end;
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    end = g_odom;
  }
  printPose("finished", end);
  std::printf("square_drive: closing error %.3f m, %.2f deg (dead reckoning of the commanded speeds)\n",
              std::hypot(end.x - start.x, end.y - start.y), wrap(end.yaw - start.yaw) * 180.0 / M_PI);
  std::fflush(stdout);
  return 0;
}

/// The drive; every return stops the robot (StopGuard) before main's ros::shutdown().
int drive()
{
  ros::NodeHandle nh, pnh("~");
  const DriveParams p = readParams(pnh);
  if (!setupAcceptable(p))
    return 1;
  ros::Publisher pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
  const StopGuard stop_on_exit(pub);
  ros::Subscriber odom_sub = nh.subscribe("odom", 10, onOdom);
  ros::Subscriber tel_sub = nh.subscribe("telemetry", 10, onTelemetry);
  ros::AsyncSpinner spinner(1);
  spinner.start();

  Odom start;
  if (!waitForBridge(pub, p.wait, p.s, &start))
    return 1;
  std::printf("square_drive: %.2f m sides at %.2f m/s, 90 deg left turns at %.2f rad/s\n", p.side, p.speed,
              p.turn_speed);
  printPose("start", start);
  if (!driveSquare(pub, p, start))
    return 1;
  return finishSquare(pub, p.s, start);
}

}  // namespace

int main(int argc, char** argv)
{
  // Our own SIGINT handler: the stop must go out before ros::shutdown().
  ros::init(argc, argv, "square_drive", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, squareDriveOnSignal);
  std::signal(SIGTERM, squareDriveOnSignal);
  int rc = 1;
  try
  {
    rc = drive();  // caught here, so that the stack unwinds and StopGuard stops the robot
  }
  catch (const std::exception& e)
  {
    ROS_FATAL("square_drive: %s: stopped", e.what());
  }
  ros::shutdown();
  return rc;
}
