#include "servosila_engineer/ros/teleop_bridge.h"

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
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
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

}  // namespace

TeleopBridge::TeleopBridge(ros::NodeHandle nh, ros::NodeHandle private_nh) : nh_(nh), private_nh_(private_nh) {}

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
  requireRange(p, "linear_scale", s.linear_scale, 0, 1e9, true, "API units per m/s");
  requireRange(p, "angular_scale", s.angular_scale, 0, 1e9, true, "API units per rad/s");
  requireRange(p, "min_linear", s.min_linear, 0, 10, false, "m/s");
  requireRange(p, "min_angular", s.min_angular, 0, 10, false, "rad/s");
  requireRange(p, "axis_linear", m.axis_linear, 0, protocol::kNumAxes - 1, false, "");
  requireRange(p, "axis_angular", m.axis_angular, 0, protocol::kNumAxes - 1, false, "");
  requireRange(p, "control_frame_type", control_frame_type, 0, 255, false, "");
  requireRange(p, "telemetry_frame_type", r.telemetry_frame_type, 0, 255, false, "");
  if (m.axis_linear == m.axis_angular)
  {
    badParam(p, "axis_angular", "must differ from ~axis_linear (both are " + std::to_string(m.axis_linear) + ")");
  }
  if (r.robot_address.empty())
  {
    badParam(p, "robot_address", "must not be empty");
  }
  if (r.odom_frame.empty() || r.base_frame.empty() || r.odom_frame == r.base_frame)
  {
    badParam(p, "base_frame", "~odom_frame and ~base_frame must be non-empty and different");
  }
  m.frame_type = static_cast<std::uint8_t>(control_frame_type);

  // Optional joint calibration: ~calibration/<joint>/{offset, scale}.
  for (std::uint8_t id : protocol::knownDeviceIds())
  {
    const std::string joint = protocol::deviceName(id);
    const std::string base = "calibration/" + joint;
    if (!p.hasParam(base))
    {
      continue;
    }
    TeleopBridgeParams::Calibration c;
    readParam(p, base + "/offset", &c.offset, "a number (counts)");
    readParam(p, base + "/scale", &c.scale, "a number (joint units per count)");
    if (!std::isfinite(c.offset) || !std::isfinite(c.scale) || c.scale == 0.0)
    {
      badParam(p, base, "offset must be finite and scale finite and non-zero");
    }
    r.calibration[joint] = c;
  }
  return r;
}

void TeleopBridge::start()
{
  if (started_)
  {
    return;
  }
  params_ = readParams();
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
  const auto& s = params_.drive.scaling;
  const auto& m = params_.drive.mapping;
  ROS_INFO_STREAM(
      std::setprecision(10) << "teleop_bridge: robot " << robot_.toString() << " from local port " << params_.local_port
                            << ", rate " << params_.rate << " Hz, cmd_timeout " << params_.drive.cmd_timeout
                            << " s, link_timeout " << params_.link_timeout << " s, linear_scale " << s.linear_scale
                            << " /(m/s), angular_scale " << s.angular_scale << " /(rad/s), min_linear " << s.min_linear
                            << " m/s, min_angular " << s.min_angular << " rad/s, AXIS[" << m.axis_linear
                            << "] = " << (m.invert_linear ? "-" : "+") << "v, AXIS[" << m.axis_angular
                            << "] = " << (m.invert_angular ? "-" : "+") << "w, frame types control "
                            << static_cast<int>(m.frame_type) << " telemetry " << params_.telemetry_frame_type
                            << ", calibrated joints " << params_.calibration.size() << ", cmd_vel over "
                            << (params_.cmd_vel_transport == "udp" ? "UDPROS (TCP fallback)" : "TCP"));

  controller_.reset(new teleop::DriveController(params_.drive));
  telemetry_pub_ = nh_.advertise<servosila_engineer::Telemetry>("telemetry", 10);
  joint_state_pub_ = nh_.advertise<sensor_msgs::JointState>("joint_states", 10);
  odom_pub_ = nh_.advertise<nav_msgs::Odometry>("odom", 10);
  if (params_.publish_tf)
  {
    tf_.reset(new tf2_ros::TransformBroadcaster());
  }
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
  // UDPROS first: over a lossy radio link a lost datagram costs one command (the next
  // one follows within 100 ms), where TCP would hold every later command behind the
  // retransmission. Publishers that cannot do UDPROS (rospy) connect over TCP.
  cmd_vel_sub_ =
      nh_.subscribe("cmd_vel", 10, &TeleopBridge::cmdVelCallback, this,
                    params_.cmd_vel_transport == "udp" ? ros::TransportHints().unreliable().reliable().tcpNoDelay()
                                                       : ros::TransportHints().reliable().tcpNoDelay());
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
    const double now = steadyNow();
    out = controller_->setCommand(msg->linear.x, msg->angular.z, now);
    if (out.rejected)
    {
      last_error_ = "non-finite cmd_vel: stopped";
    }
    // A changed command goes out at once; a repeated one only refreshes the
    // watchdog and rides the ~rate schedule, so a 100 Hz cmd_vel stream does not
    // become a 100 Hz packet stream unless the command really changes that fast.
    if (controller_->packet() != last_sent_)
    {
      sendLocked(now, true);
      next_send_ = now + 1.0 / params_.rate;
    }
  }
  wake_.notify_all();  // the watchdog deadline moved
  if (out.rejected)
  {
    ++nonfinite_commands_;
    ROS_ERROR_THROTTLE(1.0, "teleop_bridge: cmd_vel has a non-finite value (linear.x=%g, angular.z=%g): stopping",
                       msg->linear.x, msg->angular.z);
  }
}

void TeleopBridge::sendLoop()
{
  std::unique_lock<std::mutex> lock(mutex_);
  const double period = 1.0 / params_.rate;
  while (running_)
  {
    const double now = steadyNow();
    if (controller_->checkTimeout(now))
    {
      ROS_WARN("teleop_bridge: no cmd_vel for %.3f s: stopping", params_.drive.cmd_timeout);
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
    double deadline = next_send_;
    if (!controller_->timedOut())
    {
      deadline = std::min(deadline, controller_->timeoutDeadline());
    }
    const auto wait = std::chrono::duration<double>(std::max(0.0, deadline - steadyNow()));
    wake_.wait_for(lock, wait);
  }
}

void TeleopBridge::sendLocked(double now, bool publish)
{
  const auto bytes = protocol::encodeControl(controller_->packet());
  const std::string err = socket_.sendTo(robot_, bytes.data(), bytes.size());
  if (err.empty())
  {
    ++packets_sent_;
    last_sent_ = controller_->packet();
    odometry_.update(now, controller_->sentLinear(), controller_->sentAngular());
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

  servosila_engineer::Telemetry t;
  t.header.stamp = stamp;
  t.header.frame_id = params_.base_frame;
  t.frame_type = d.value.frame_type;
  t.tick = d.value.tick;
  sensor_msgs::JointState js;
  js.header.stamp = stamp;
  for (std::size_t i = 0; i < d.value.motor_count; ++i)
  {
    const protocol::MotorState& m = d.value.motors[i];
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

    const std::string name = protocol::deviceName(m.device_id);
    if (name.empty())
    {
      continue;  // a slot the lab's numbering does not name
    }
    double position = m.position;
    const auto c = params_.calibration.find(name);
    if (c != params_.calibration.end())
    {
      position = (position - c->second.offset) * c->second.scale;
    }
    js.name.push_back(name);
    js.position.push_back(position);
    js.velocity.push_back(m.speed);
    js.effort.push_back(m.amps);
  }
  telemetry_pub_.publish(t);
  joint_state_pub_.publish(js);
}

void TeleopBridge::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  const double now = steadyNow();
  const double last = last_telemetry_;
  const double age = last >= 0.0 ? now - last : -1.0;
  const bool up = last >= 0.0 && age <= params_.link_timeout;
  if (up)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "link up");
  }
  else if (last < 0.0)
  {
    status.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "link down: no telemetry from %s yet",
                    robot_.toString().c_str());
  }
  else
  {
    status.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "link down: no telemetry for %.1f s", age);
  }
  std::string last_error;
  double v = 0, w = 0;
  protocol::DriveUnits units;
  bool timed_out = true;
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
}

}  // namespace servosila_engineer
