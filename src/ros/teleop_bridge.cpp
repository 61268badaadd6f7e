#include "servosila_engineer/ros/teleop_bridge.h"
#include "servosila_engineer/common/clock.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/JointState.h>
#include <tf2/LinearMath/Quaternion.h>

#include "servosila_engineer/Telemetry.h"
#include "servosila_engineer/ros/params.h"

namespace servosila_engineer
{
namespace
{
double steadyNow()
{
  return monotonicSeconds();
}

void requireRange(const ros::NodeHandle& pnh, const std::string& name, double v, double lo, double hi, bool lo_open,
                  const char* unit)
{
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (!ok)
  {
    std::ostringstream s;
    s << v << " is out of range " << (lo_open ? "(" : "[") << lo << ", " << hi << "] " << unit;
    badParam(pnh, name, s.str());
  }
}

// A core validate()'s verdict ("linear_scale = -1: must be ...") as a parameter
// error naming ~linear_scale.
void requireValid(const ros::NodeHandle& pnh, const std::string& error)
{
  if (error.empty())
    return;
  const std::size_t eq = error.find(" = ");
  badParam(pnh, error.substr(0, eq), eq == std::string::npos ? error : error.substr(eq + 3));
}

// The parameters in force, in one line at start.
void logStartup(const TeleopBridgeParams& p, const transport::Endpoint& robot)
{
  const auto& s = p.drive.scaling;
  const auto& m = p.drive.mapping;
  ROS_INFO_STREAM(std::setprecision(10) << "teleop_bridge: robot " << robot.toString() << " from local port "
                                        << p.local_port << ", rate " << p.rate << " Hz, cmd_timeout "
                                        << p.drive.cmd_timeout << " s, link_timeout " << p.link_timeout
                                        << " s, linear_scale " << s.linear_scale << " /(m/s), angular_scale "
                                        << s.angular_scale << " /(rad/s), min_linear " << s.min_linear
                                        << " m/s, min_angular " << s.min_angular << " rad/s, AXIS[" << m.axis_linear
                                        << "] = " << (m.invert_linear ? "-" : "+") << "v, AXIS[" << m.axis_angular
                                        << "] = " << (m.invert_angular ? "-" : "+") << "w, frame types control "
                                        << static_cast<int>(m.frame_type) << " telemetry " << p.telemetry_frame_type
                                        << ", joint_timeout " << p.arm.cmd_timeout << " s, cmd_vel over "
                                        << (p.cmd_vel_transport == "udp" ? "UDPROS (TCP fallback)" : "TCP"));
}

// The decoded telemetry as it is published, raw values and all.
servosila_engineer::Telemetry telemetryMessage(const protocol::TelemetryPacket& tel, const ros::Time& stamp,
                                               const std::string& frame_id)
{
  servosila_engineer::Telemetry t;
  t.header.stamp = stamp;
  t.header.frame_id = frame_id;
  t.frame_type = tel.frame_type;
  t.tick = tel.tick;
  for (std::size_t i = 0; i < tel.motor_count; ++i)
  {
    const protocol::MotorState& m = tel.motors[i];
    servosila_engineer::MotorState ms;
    ms.device_id = m.device_id;
    ms.state = m.state;
    ms.mode = m.mode;
    ms.position = m.position;
    ms.speed = m.speed;
    ms.amps = m.amps;
    ms.status_bits = m.status_bits;
    ms.position_command = m.position_command;
    ms.speed_command = m.speed_command;
    ms.amps_command = m.amps_command;
    ms.fault_detected = m.fault_detected;
    ms.faults_counter = m.faults_counter;
    t.motors.push_back(ms);
  }
  return t;
}

// The summary's first word: is telemetry arriving.
void summarizeLink(diagnostic_updater::DiagnosticStatusWrapper& status, double last, double age, bool up,
                   const transport::Endpoint& robot)
{
  if (up)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "link up");
  }
  else if (last < 0.0)
  {
    status.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "link down: no telemetry from %s yet",
                    robot.toString().c_str());
  }
  else
  {
    status.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "link down: no telemetry for %.1f s", age);
  }
}

// "shoulder, elbow": the joints whose motion toward an end is refused.
std::string jointsAtLimit(const teleop::ArmController::Status& arm)
{
  std::string at_limit;
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    if (arm.at_limit[j])
      at_limit += std::string(at_limit.empty() ? "" : ", ") + teleop::jointName(static_cast<teleop::Joint>(j));
  }
  return at_limit;
}

// One line per joint: its command, why it is stopped or held, where it is.
void addJointLines(diagnostic_updater::DiagnosticStatusWrapper& status, const teleop::ArmController::Status& arm)
{
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    const std::string name = teleop::jointName(static_cast<teleop::Joint>(j));
    std::ostringstream o;
    o << std::fixed << std::setprecision(3) << arm.command[j] << " rad/s";
    if (arm.at_limit[j])
      o << " (stopped: at its limit)";
    else if (arm.held[j])
      o << " (held: the tracks are moving)";
    if (arm.have_position[j])
      o << ", at " << std::setprecision(1) << arm.position[j] * 180.0 / M_PI << " deg";
    status.add(name, o.str());
  }
}

}  // namespace

TeleopBridge::TeleopBridge(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), private_nh_(private_nh)
{
}

TeleopBridge::~TeleopBridge()
{
  stop();
}

TeleopBridgeParams TeleopBridge::readParams() const
{
  const ros::NodeHandle& p = private_nh_;
  TeleopBridgeParams r;
  auto& s = r.drive.scaling;
  auto& m = r.drive.mapping;
  int control_frame_type = m.frame_type;
  readParam(p, "robot_address", &r.robot_address, "a string (IPv4 address or host name)");
  readParam(p, "robot_port", &r.robot_port, "an integer");
  readParam(p, "local_port", &r.local_port, "an integer");
  readParam(p, "rate", &r.rate, "a number (Hz)");
  readParam(p, "cmd_timeout", &r.drive.cmd_timeout, "a number (s)");
  readParam(p, "link_timeout", &r.link_timeout, "a number (s)");
  readParam(p, "linear_scale", &s.linear_scale, "a number (API units per m/s)");
  readParam(p, "angular_scale", &s.angular_scale, "a number (API units per rad/s)");
  readParam(p, "min_linear", &s.min_linear, "a number (m/s)");
  readParam(p, "min_angular", &s.min_angular, "a number (rad/s)");
  readParam(p, "axis_linear", &m.axis_linear, "an integer");
  readParam(p, "axis_angular", &m.axis_angular, "an integer");
  readParam(p, "invert_linear", &m.invert_linear, "a boolean");
  readParam(p, "invert_angular", &m.invert_angular, "a boolean");
  readParam(p, "control_frame_type", &control_frame_type, "an integer");
  readParam(p, "telemetry_frame_type", &r.telemetry_frame_type, "an integer");
  readParam(p, "odom_frame", &r.odom_frame, "a string");
  readParam(p, "base_frame", &r.base_frame, "a string");
  readParam(p, "publish_tf", &r.publish_tf, "a boolean");
  readParam(p, "cmd_vel_transport", &r.cmd_vel_transport, "a string (udp or tcp)");
  if (r.cmd_vel_transport != "udp" && r.cmd_vel_transport != "tcp")
    badParam(p, "cmd_vel_transport", "'" + r.cmd_vel_transport + "' is neither udp (UDPROS, TCP fallback) nor tcp");

  requireRange(p, "robot_port", r.robot_port, 1, 65535, false, "");
  requireRange(p, "local_port", r.local_port, 1, 65535, false, "");
  requireRange(p, "rate", r.rate, 0, 100, true, "Hz");
  requireRange(p, "cmd_timeout", r.drive.cmd_timeout, 0, 3600, true, "s");
  requireRange(p, "link_timeout", r.link_timeout, 0, 3600, true, "s");
  // The scaling and the axes are checked by the core's own (tested) validate().
  requireValid(p, protocol::validate(s));
  requireValid(p, protocol::validate(m));
  requireRange(p, "control_frame_type", control_frame_type, 0, 255, false, "");
  requireRange(p, "telemetry_frame_type", r.telemetry_frame_type, 0, 255, false, "");
  if (r.robot_address.empty())
  {
    badParam(p, "robot_address", "must not be empty");
  }
  if (r.odom_frame.empty() || r.base_frame.empty() || r.odom_frame == r.base_frame)
  {
    badParam(p, "base_frame", "~odom_frame and ~base_frame must be non-empty and different");
  }
  m.frame_type = static_cast<std::uint8_t>(control_frame_type);

  // The joints: ~joint_timeout, and ~joints/<name>/... over the lab's defaults.
  readParam(p, "joint_timeout", &r.arm.cmd_timeout, "a number (s)");
  for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
  {
    const std::string base = std::string("joints/") + teleop::jointName(static_cast<teleop::Joint>(i)) + "/";
    teleop::JointConfig& j = r.arm.joints[i];
    readParam(p, base + "count_min", &j.range.count_min, "a number (encoder counts)");
    readParam(p, base + "count_max", &j.range.count_max, "a number (encoder counts)");
    readParam(p, base + "deg_at_min", &j.range.deg_at_min, "a number (degrees at count_min)");
    readParam(p, base + "deg_at_max", &j.range.deg_at_max, "a number (degrees at count_max)");
    readParam(p, base + "units_per_rad_s", &j.units_per_rad_s, "a number (axis units per rad/s)");
    readParam(p, base + "invert", &j.invert, "a boolean");
    readParam(p, base + "margin_deg", &j.margin_deg, "a number (degrees)");
  }
  const std::string arm_error = teleop::validate(r.arm);
  if (!arm_error.empty())
  {
    badParam(p, "joints", arm_error);
  }
  readParam(p, "sprocket_radius", &r.sprocket_radius, "a number (m)");
  readParam(p, "track_travel_per_count", &r.track_travel_per_count, "a number (m per count)");
  requireRange(p, "sprocket_radius", r.sprocket_radius, 0, 10, true, "m");
  requireRange(p, "track_travel_per_count", r.track_travel_per_count, 0, 1, true, "m");
  return r;
}

void TeleopBridge::start()
{
  if (started_)
  {
    return;
  }
  params_ = readParams();
  openSocket();
  logStartup(params_, robot_);
  controller_.reset(new teleop::DriveController(params_.drive));
  arm_.reset(new teleop::ArmController(params_.arm));
  advertise();
  startDiagnostics();

  start_time_ = steadyNow();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    next_send_ = start_time_;
  }
  running_ = true;
  started_ = true;
  sender_ = std::thread(&TeleopBridge::sendLoop, this);
  receiver_ = std::thread(&TeleopBridge::receiveLoop, this);
  // Subscribe last: a callback may run as soon as this returns.
  subscribe();
}

void TeleopBridge::openSocket()
{
  std::string err =
      transport::resolveIPv4(params_.robot_address, static_cast<std::uint16_t>(params_.robot_port), &robot_);
  if (!err.empty())
  {
    badParam(private_nh_, "robot_address", err);
  }
  transport::Endpoint local;
  local.port = static_cast<std::uint16_t>(params_.local_port);  // any local address
  err = socket_.open(local);
  if (!err.empty())
  {
    badParam(private_nh_, "local_port", err);
  }
}

void TeleopBridge::advertise()
{
  telemetry_pub_ = nh_.advertise<servosila_engineer::Telemetry>("telemetry", 10);
  e_stop_state_pub_ = nh_.advertise<std_msgs::Bool>("e_stop_state", 1, true);
  headlight_state_pub_ = nh_.advertise<std_msgs::Bool>("headlight_state", 1, true);
  {
    std_msgs::Bool off;
    off.data = false;
    e_stop_state_pub_.publish(off);
    headlight_state_pub_.publish(off);  // assumed off at start: the robot does not report it
    published_light_ = false;
    have_published_light_ = true;
  }
  joint_state_pub_ = nh_.advertise<sensor_msgs::JointState>("joint_states", 10);
  odom_pub_ = nh_.advertise<nav_msgs::Odometry>("odom", 10);
  if (params_.publish_tf)
  {
    tf_.reset(new tf2_ros::TransformBroadcaster());
  }
}

void TeleopBridge::startDiagnostics()
{
  // Named after this bridge, not the process: as a nodelet the process is the manager.
  updater_.reset(new diagnostic_updater::Updater(nh_, private_nh_, private_nh_.getNamespace()));
  updater_->setHardwareID("servosila_engineer@" + robot_.toString());
  updater_->add("link", this, &TeleopBridge::diagnose);
  diagnostics_timer_ = nh_.createWallTimer(ros::WallDuration(0.1),
                                           [this](const ros::WallTimerEvent&)
                                           {
                                             if (updater_)
                                               updater_->update();
                                           });
}

void TeleopBridge::subscribe()
{
  // UDPROS first: over a lossy radio link a lost datagram costs one command (the next
  // one follows within 100 ms), where TCP would hold every later command behind the
  // retransmission. Publishers that cannot do UDPROS (rospy) connect over TCP.
  const ros::TransportHints hints = params_.cmd_vel_transport == "udp"
                                        ? ros::TransportHints().unreliable().reliable().tcpNoDelay()
                                        : ros::TransportHints().reliable().tcpNoDelay();
  // The e-stop first: from here on it can be engaged.
  e_stop_sub_ = nh_.subscribe("e_stop", 10, &TeleopBridge::eStopCallback, this, ros::TransportHints().tcpNoDelay());
  e_stop_srv_ = private_nh_.advertiseService("e_stop", &TeleopBridge::eStopService, this);
  release_srv_ = private_nh_.advertiseService("release", &TeleopBridge::releaseService, this);
  cmd_vel_sub_ = nh_.subscribe("cmd_vel", 10, &TeleopBridge::cmdVelCallback, this, hints);
  joint_cmd_sub_ = nh_.subscribe("joint_velocity_cmd", 10, &TeleopBridge::jointCommandCallback, this, hints);
  gripper_sub_ = nh_.subscribe("gripper_cmd", 10, &TeleopBridge::gripperCallback, this, hints);
  headlight_sub_ =
      nh_.subscribe("headlight", 10, &TeleopBridge::headlightCallback, this, ros::TransportHints().tcpNoDelay());
}

void TeleopBridge::stop()
{
  if (!started_.exchange(false))
  {
    return;
  }
  {
    // Under the mutex, so the sender cannot miss the wake-up between its check of
    // running_ and its wait.
    std::lock_guard<std::mutex> lock(mutex_);
    running_ = false;
  }
  wake_.notify_all();
  if (sender_.joinable())
  {
    sender_.join();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    controller_->stop();
    arm_->engage();  // every packet from here on is all zero
    for (int i = 0; i < kShutdownStopPackets; ++i)
    {
      sendLocked(steadyNow(), false);
      if (i + 1 < kShutdownStopPackets)
      {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));  // spread them over a lossy link
      }
    }
  }
  // Only now the ROS side: the zero-speed packets must not wait for it (stop() can
  // run while roscpp shuts down). Commands are ignored since running_ fell.
  cmd_vel_sub_.shutdown();
  joint_cmd_sub_.shutdown();
  gripper_sub_.shutdown();
  headlight_sub_.shutdown();
  e_stop_sub_.shutdown();
  e_stop_srv_.shutdown();
  release_srv_.shutdown();
  diagnostics_timer_.stop();
  if (receiver_.joinable())
  {
    receiver_.join();
  }
  socket_.close();
  ROS_INFO("teleop_bridge: stopped; sent %d zero-speed packets (%llu packets in all)", kShutdownStopPackets,
           static_cast<unsigned long long>(packets_sent_.load()));
}

void TeleopBridge::cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg)
{
  teleop::CommandOutcome out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
    {
      return;
    }
    if (arm_->engaged())
    {
      ++ignored_in_estop_;
      return;
    }
    const double now = steadyNow();
    out = controller_->setCommand(msg->linear.x, msg->angular.z, now);
    if (out.rejected)
    {
      last_error_ = "non-finite cmd_vel: stopped";
    }
    sendIfChangedLocked(now);
  }
  wake_.notify_all();  // the watchdog deadline moved
  if (out.rejected)
  {
    ++nonfinite_commands_;
    ROS_ERROR_THROTTLE(1.0, "teleop_bridge: cmd_vel has a non-finite value (linear.x=%g, angular.z=%g): stopping",
                       msg->linear.x, msg->angular.z);
  }
}

void TeleopBridge::jointCommandCallback(const sensor_msgs::JointState::ConstPtr& msg)
{
  if (msg->velocity.size() != msg->name.size())
  {
    ++refused_joint_commands_;
    ROS_ERROR_THROTTLE(1.0, "teleop_bridge: joint_velocity_cmd has %zu names and %zu velocities: ignored",
                       msg->name.size(), msg->velocity.size());
    return;
  }
  std::vector<std::string> problems;
  bool in_estop = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
    {
      return;
    }
    const double now = steadyNow();
    for (std::size_t i = 0; i < msg->name.size(); ++i)
    {
      const teleop::Refusal r = arm_->setJointVelocity(msg->name[i], msg->velocity[i], now);
      if (r == teleop::Refusal::kEStop)
      {
        in_estop = true;
      }
      else if (r == teleop::Refusal::kUnknownJoint)
      {
        problems.push_back("unknown joint '" + msg->name[i] + "'");
      }
      else if (r == teleop::Refusal::kNonFinite)
      {
        std::ostringstream o;
        o << msg->name[i] << " = " << msg->velocity[i] << " (stopped)";
        problems.push_back(o.str());
      }
    }
    if (!problems.empty())
    {
      last_error_ = "joint_velocity_cmd: " + problems.front();
    }
    sendIfChangedLocked(now);
  }
  wake_.notify_all();  // a watchdog deadline moved
  if (in_estop)
  {
    ++ignored_in_estop_;
    ROS_WARN_THROTTLE(1.0, "teleop_bridge: joint_velocity_cmd ignored: e-stop engaged (~release to release)");
  }
  if (!problems.empty())
  {
    refused_joint_commands_ += problems.size();
    std::string all;
    for (const auto& p : problems)
      all += (all.empty() ? "" : ", ") + p;
    ROS_ERROR_THROTTLE(1.0,
                       "teleop_bridge: joint_velocity_cmd refused: %s (joints: waist, shoulder, elbow, neck, "
                       "flippers; finite rad/s)",
                       all.c_str());
  }
}

void TeleopBridge::gripperCallback(const std_msgs::Int8::ConstPtr& msg)
{
  bool in_estop = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
    {
      return;
    }
    const double now = steadyNow();
    in_estop = arm_->setGripper(msg->data, now) == teleop::Refusal::kEStop;
    sendIfChangedLocked(now);
  }
  wake_.notify_all();
  if (in_estop)
  {
    ++ignored_in_estop_;
    ROS_WARN_THROTTLE(1.0, "teleop_bridge: gripper_cmd ignored: e-stop engaged");
  }
}

void TeleopBridge::headlightCallback(const std_msgs::Bool::ConstPtr& msg)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (!running_)
  {
    return;
  }
  arm_->setHeadlight(msg->data);
  sendIfChangedLocked(steadyNow());
}

void TeleopBridge::setEStop(bool engage, const std::string& why)
{
  bool changed = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
    {
      return;
    }
    changed = arm_->engaged() != engage;
    if (engage)
    {
      arm_->engage();
      controller_->stop();  // a release restores no command
    }
    else
    {
      arm_->release();
      controller_->stop();
    }
    if (changed)
    {
      sendLocked(steadyNow(), true);  // at once: the zeros (or the first packet after)
      next_send_ = steadyNow() + 1.0 / params_.rate;
      std_msgs::Bool b;
      b.data = engage;
      e_stop_state_pub_.publish(b);
    }
  }
  if (changed && engage)
    ROS_WARN("teleop_bridge: E-STOP engaged (%s): every packet is all zero until ~release or false on e_stop",
             why.c_str());
  else if (changed)
    ROS_WARN("teleop_bridge: e-stop released (%s)", why.c_str());
}

void TeleopBridge::eStopCallback(const std_msgs::Bool::ConstPtr& msg)
{
  setEStop(msg->data, msg->data ? "e_stop topic" : "false on e_stop");
}

bool TeleopBridge::eStopService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  setEStop(true, "~e_stop service");
  res.success = true;
  res.message = "e-stop engaged";
  return true;
}

bool TeleopBridge::releaseService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  setEStop(false, "~release service");
  res.success = true;
  res.message = "e-stop released";
  return true;
}

void TeleopBridge::sendLoop()
{
  std::unique_lock<std::mutex> lock(mutex_);
  const double period = 1.0 / params_.rate;
  while (running_)
  {
    const double now = steadyNow();
    const std::vector<std::string> timed_out = arm_->checkTimeouts(now);
    for (const std::string& name : timed_out)
    {
      ROS_WARN("teleop_bridge: no command for %s for %.3f s: stopping it", name.c_str(), params_.arm.cmd_timeout);
    }
    if (controller_->checkTimeout(now))
    {
      ROS_WARN("teleop_bridge: no cmd_vel for %.3f s: stopping", params_.drive.cmd_timeout);
      ++watchdog_stops_;
      sendLocked(now, true);
      next_send_ = now + period;
    }
    else if (!timed_out.empty() && packetLocked() != last_sent_)
    {
      sendLocked(now, true);
      next_send_ = now + period;
    }
    else if (now >= next_send_)
    {
      sendLocked(now, true);
      // A fixed schedule, so wake-up latency does not accumulate; after a stall
      // (more than a period behind) it restarts from now instead of bursting.
      next_send_ += period;
      if (next_send_ <= now)
      {
        next_send_ = now + period;
      }
    }
    double deadline = std::min(next_send_, arm_->nextDeadline());
    if (!controller_->timedOut())
    {
      deadline = std::min(deadline, controller_->timeoutDeadline());
    }
    const auto wait = std::chrono::duration<double>(std::max(0.0, deadline - steadyNow()));
    wake_.wait_for(lock, wait);
  }
}

protocol::ControlPacket TeleopBridge::packetLocked() const
{
  return arm_->compose(controller_->packet());
}

void TeleopBridge::sendIfChangedLocked(double now)
{
  // A changed packet goes out at once; a repeated command only refreshes its
  // watchdog and rides the ~rate schedule, so a 100 Hz cmd_vel stream does not
  // become a 100 Hz packet stream unless the command really changes that fast.
  if (packetLocked() != last_sent_)
  {
    sendLocked(now, true);
    next_send_ = now + 1.0 / params_.rate;
  }
}

void TeleopBridge::sendLocked(double now, bool publish)
{
  const protocol::ControlPacket packet = packetLocked();
  const auto bytes = protocol::encodeControl(packet);
  const std::string err = socket_.sendTo(robot_, bytes.data(), bytes.size());
  if (err.empty())
  {
    ++packets_sent_;
    last_sent_ = packet;
    arm_->sent(packet);
    // The tracks move only in drive mode.
    const bool drive_mode = packet.buttons[9] == 0 && !arm_->engaged();
    odometry_.update(now, drive_mode ? controller_->sentLinear() : 0.0, drive_mode ? controller_->sentAngular() : 0.0);
    if (!have_published_light_ || published_light_ != arm_->headlightOn())
    {
      std_msgs::Bool b;
      b.data = arm_->headlightOn();
      headlight_state_pub_.publish(b);
      published_light_ = b.data;
      have_published_light_ = true;
    }
  }
  else
  {
    // The robot keeps executing what it last received.
    last_error_ = err;
    odometry_.update(now, odometry_.v(), odometry_.w());
    ROS_WARN_THROTTLE(5.0, "teleop_bridge: %s", err.c_str());
  }
  if (!publish)
  {
    return;
  }
  nav_msgs::Odometry odom;
  odom.header.stamp = ros::Time::now();
  odom.header.frame_id = params_.odom_frame;
  odom.child_frame_id = params_.base_frame;
  odom.pose.pose.position.x = odometry_.x();
  odom.pose.pose.position.y = odometry_.y();
  tf2::Quaternion q;
  q.setRPY(0.0, 0.0, odometry_.yaw());
  odom.pose.pose.orientation.x = q.x();
  odom.pose.pose.orientation.y = q.y();
  odom.pose.pose.orientation.z = q.z();
  odom.pose.pose.orientation.w = q.w();
  odom.twist.twist.linear.x = odometry_.v();
  odom.twist.twist.angular.z = odometry_.w();
  // Open loop: the chassis motors report no position, so this is the integral of
  // the commanded speeds. The covariance says so: 5 % of the distance travelled and
  // of the angle turned (the spread between the paper's and the lab's speed
  // coefficients) plus slip; z, roll and pitch are not estimated at all.
  const double sxy = 0.05 * odometry_.distance() + 0.01;
  const double syaw = 0.05 * odometry_.turned() + 0.02 * odometry_.distance() + 0.01;
  const double unknown = 1e6;
  odom.pose.covariance = {sxy * sxy, 0, 0, 0, 0, 0, 0, sxy * sxy, 0, 0, 0, 0, 0, 0, unknown,    0, 0, 0, 0, 0, 0,
                          unknown,   0, 0, 0, 0, 0, 0, unknown,   0, 0, 0, 0, 0, 0, syaw * syaw};
  const double sv = 0.05 * std::fabs(odometry_.v()) + 0.01;
  const double sw = 0.1 * std::fabs(odometry_.w()) + 0.01;
  odom.twist.covariance = {sv * sv, 0, 0, 0,       0, 0, 0, 1e-4, 0, 0, 0,       0, 0, 0, unknown, 0, 0, 0,
                           0,       0, 0, unknown, 0, 0, 0, 0,    0, 0, unknown, 0, 0, 0, 0,       0, 0, sw * sw};
  odom_pub_.publish(odom);
  if (tf_)
  {
    geometry_msgs::TransformStamped t;
    t.header = odom.header;
    t.child_frame_id = params_.base_frame;
    t.transform.translation.x = odometry_.x();
    t.transform.translation.y = odometry_.y();
    t.transform.rotation = odom.pose.pose.orientation;
    tf_->sendTransform(t);
  }
}

void TeleopBridge::receiveLoop()
{
  std::uint8_t buffer[2048];
  bool link_up = false;
  while (running_)
  {
    std::size_t len = 0;
    transport::Endpoint from;
    std::string err;
    const auto status = socket_.receive(buffer, sizeof(buffer), &len, &from, 100, &err);
    if (status == transport::UdpSocket::RecvStatus::kData)
    {
      handleDatagram(buffer, len, from);
    }
    else if (status == transport::UdpSocket::RecvStatus::kError)
    {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        last_error_ = err;
      }
      ROS_WARN_THROTTLE(5.0, "teleop_bridge: %s", err.c_str());
    }
    const double last = last_telemetry_;
    const bool up = last >= 0.0 && steadyNow() - last <= params_.link_timeout;
    if (up != link_up)
    {
      link_up = up;
      if (up)
        ROS_INFO("teleop_bridge: link up: telemetry from %s", robot_.toString().c_str());
      else
        ROS_WARN("teleop_bridge: link down: no telemetry for %.1f s", params_.link_timeout);
    }
  }
}

void TeleopBridge::handleDatagram(const std::uint8_t* data, std::size_t len, const transport::Endpoint& from)
{
  if (from.address != robot_.address)
  {
    const std::uint64_t n = ++rejected_;
    ROS_WARN_THROTTLE(5.0, "teleop_bridge: dropped a datagram from %s: not ~robot_address (%llu so far)",
                      from.toString().c_str(), static_cast<unsigned long long>(n));
    return;
  }
  // len may exceed the buffer for an over-long datagram; the decoder rejects any
  // length but 275 before it reads a byte.
  const auto d = protocol::decodeTelemetry(data, len, static_cast<std::uint8_t>(params_.telemetry_frame_type));
  if (!d.ok())
  {
    const std::uint64_t n = ++malformed_;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      last_error_ = "from " + from.toString() + ": " + d.reason;
    }
    ROS_WARN_THROTTLE(5.0, "teleop_bridge: malformed datagram from %s: %s (%llu so far)", from.toString().c_str(),
                      d.reason.c_str(), static_cast<unsigned long long>(n));
    return;
  }
  last_telemetry_ = steadyNow();
  ++telemetry_received_;
  const ros::Time stamp = ros::Time::now();

  const servosila_engineer::Telemetry t = telemetryMessage(d.value, stamp, params_.base_frame);
  sensor_msgs::JointState js;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const double now = steadyNow();
    js = jointStatesLocked(d.value, now);
    if (running_)
    {
      sendIfChangedLocked(now);  // a joint that reached its limit stops now, not at the next tick
    }
  }
  js.header.stamp = stamp;
  telemetry_pub_.publish(t);
  joint_state_pub_.publish(js);
}

// joint_states: the joints in radians (the lab's ranges), their velocities from
// successive readings (the telemetry's tick, ms), and the tracks' wheel angles
// from their travel, their velocities from the reported speed. Raw values stay in
// telemetry.
sensor_msgs::JointState TeleopBridge::jointStatesLocked(const protocol::TelemetryPacket& tel, double now)
{
  sensor_msgs::JointState js;
  const double dt = have_last_joints_ && tel.tick > last_tick_ ? 1e-3 * (tel.tick - last_tick_) : 0.0;
  std::array<bool, teleop::kNumJoints> seen{};
  std::array<double, teleop::kNumJoints> rad{};
  for (std::size_t i = 0; i < tel.motor_count; ++i)
  {
    const protocol::MotorState& m = tel.motors[i];
    for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
    {
      if (params_.arm.joints[j].range.device_id != m.device_id)
        continue;
      arm_->setPosition(static_cast<teleop::Joint>(j), m.position, now);
      seen[j] = true;
      rad[j] = teleop::radOf(params_.arm.joints[j].range, m.position);
    }
    TrackState* track = m.device_id == 9 ? &left_track_ : m.device_id == 8 ? &right_track_ : nullptr;
    if (track)
    {
      if (track->have)
        track->travel += static_cast<std::int32_t>(m.position - track->last) * params_.track_travel_per_count;
      track->have = true;
      track->last = m.position;
    }
  }
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    if (!seen[j])
      continue;
    js.name.push_back(teleop::jointName(static_cast<teleop::Joint>(j)));
    js.position.push_back(rad[j]);
    js.velocity.push_back(dt > 0.0 ? (rad[j] - last_joint_rad_[j]) / dt : 0.0);
    last_joint_rad_[j] = rad[j];
  }
  for (std::size_t i = 0; i < tel.motor_count; ++i)
  {
    const protocol::MotorState& m = tel.motors[i];
    const TrackState* track = m.device_id == 9 ? &left_track_ : m.device_id == 8 ? &right_track_ : nullptr;
    if (!track)
      continue;
    js.name.push_back(m.device_id == 9 ? "left_track_wheel" : "right_track_wheel");
    js.position.push_back(track->travel / params_.sprocket_radius);
    js.velocity.push_back(m.speed / params_.drive.scaling.linear_scale / params_.sprocket_radius);
  }
  have_last_joints_ = true;
  last_tick_ = tel.tick;
  return js;
}

void TeleopBridge::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  const double now = steadyNow();
  const double last = last_telemetry_;
  const double age = last >= 0.0 ? now - last : -1.0;
  const bool up = last >= 0.0 && age <= params_.link_timeout;
  summarizeLink(status, last, age, up, robot_);
  std::string last_error;
  double v = 0, w = 0;
  protocol::DriveUnits units;
  bool timed_out = true, estop = false, light = false, light_wanted = false;
  std::uint64_t pulses = 0;
  teleop::ArmController::Status arm;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_error = last_error_;
    if (controller_)
    {
      v = controller_->sentLinear();
      w = controller_->sentAngular();
      units = controller_->units();
      timed_out = controller_->timedOut();
    }
    if (arm_)
    {
      estop = arm_->engaged();
      light = arm_->headlightOn();
      light_wanted = arm_->headlightWanted();
      pulses = arm_->headlightPulses();
      arm = arm_->status(controller_->packet());
    }
  }
  if (estop)
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "E-STOP engaged");
  }
  const std::string at_limit = jointsAtLimit(arm);
  if (!at_limit.empty())
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "at a limit: " + at_limit);
  }
  status.add("link", up ? "up" : "down");
  status.add("robot", robot_.toString());
  status.addf("telemetry age (s)", "%.3f", age);
  status.add("packets sent", packets_sent_.load());
  status.add("telemetry received", telemetry_received_.load());
  status.add("malformed", malformed_.load());
  status.add("rejected (foreign source)", rejected_.load());
  status.add("non-finite commands", nonfinite_commands_.load());
  status.add("last error", last_error.empty() ? std::string("none") : last_error);
  status.addf("commanded linear (m/s)", "%.4f", v);
  status.addf("commanded angular (rad/s)", "%.4f", w);
  status.addf("commanded units (linear, angular)", "%d, %d", units.linear, units.angular);
  status.add("watchdog", timed_out ? "stopped (no recent cmd_vel)" : "driving");
  status.add("watchdog stops", watchdog_stops_.load());
  status.add("e-stop", estop ? "engaged" : "released");
  status.add("commands ignored during e-stop", ignored_in_estop_.load());
  status.add("joint commands refused (unknown name, NaN/Inf)", refused_joint_commands_.load());
  status.add("headlight", std::string(light ? "on" : "off") +
                              " (tracked from the pulses sent; the robot does not report it)" +
                              (light != light_wanted ? ", pulsing" : ""));
  status.add("headlight pulses sent", pulses);
  status.add("joints at a limit", at_limit.empty() ? std::string("none") : at_limit);
  addJointLines(status, arm);
  status.add("gripper", arm.gripper > 0 ? "opening" : arm.gripper < 0 ? "closing" : "stopped");
}

}  // namespace servosila_engineer
