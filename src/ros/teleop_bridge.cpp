#include "servosila_engineer/ros/teleop_bridge.h"

#include "servosila_engineer/common/clock.h"
#include "servosila_engineer/ros/diagnostics_timer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/master.h>
#include <ros/package.h>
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
void summarizeLink(diagnostic_updater::DiagnosticStatusWrapper& status, teleop::LinkMonitor::State state, double age,
                   const transport::Endpoint& robot)
{
  if (state == teleop::LinkMonitor::State::kUp)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "link up");
  }
  else if (state == teleop::LinkMonitor::State::kWaiting)
  {
    status.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "waiting for telemetry from %s: nothing moves yet",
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

// "waist (no position reading)": commanded joints that do not move for want of a
// fresh position.
std::string jointsWithoutPosition(const teleop::ArmController::Status& arm)
{
  std::string out;
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    const teleop::JointStop why = arm.stopped[j];
    if (why != teleop::JointStop::kNoPosition && why != teleop::JointStop::kStalePosition)
      continue;
    out += std::string(out.empty() ? "" : ", ") + teleop::jointName(static_cast<teleop::Joint>(j)) + " (" +
           teleop::jointStopText(why) + ")";
  }
  return out;
}

// One line per joint: its command, why it is stopped or held, where it is.
void addJointLines(diagnostic_updater::DiagnosticStatusWrapper& status, const teleop::ArmController::Status& arm)
{
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
  {
    const std::string name = teleop::jointName(static_cast<teleop::Joint>(j));
    std::ostringstream o;
    o << std::fixed << std::setprecision(3) << arm.command[j] << " rad/s";
    if (arm.stopped[j] != teleop::JointStop::kNone)
      o << " (stopped: " << teleop::jointStopText(arm.stopped[j]) << ")";
    else if (arm.held[j])
      o << " (held: the tracks are moving)";
    if (arm.have_position[j])
      o << ", at " << std::setprecision(1) << arm.position[j] * 180.0 / M_PI << " deg, read " << std::setprecision(2)
        << arm.position_age[j] << " s ago";
    else
      o << ", no position reading";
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
  return readTeleopBridgeParams(private_nh_);
}

void TeleopBridge::start()
{
  if (started_)
  {
    return;
  }
  params_ = readParams();
  openSocket();
  logTeleopBridgeStartup(params_, robot_);
  start_time_ = steadyNow();
  controller_.reset(new teleop::DriveController(params_.drive));
  arm_.reset(new teleop::ArmController(params_.arm));
  startCollisionGuard();
  mux_.reset(new teleop::CommandMux(params_.mux));
  joint_states_.reset(new teleop::JointStateTracker(params_.arm, params_.tracks));
  schedule_.reset(new teleop::SendSchedule(1.0 / params_.rate));
  estop_.reset(new teleop::EStopLatch(params_.e_stop_heartbeat_timeout, start_time_));
  link_.reset(new teleop::LinkMonitor(params_.link_timeout));
  restoreEStop();
  advertise();
  startDiagnostics();

  {
    std::lock_guard<std::mutex> lock(mutex_);
    schedule_->start(start_time_);
  }
  running_ = true;
  started_ = true;
  sender_ = std::thread(&TeleopBridge::sendLoop, this);
  receiver_ = std::thread(&TeleopBridge::receiveLoop, this);
  // Subscribe last: a callback may run as soon as this returns.
  subscribe();
}

void TeleopBridge::startCollisionGuard()
{
  if (!params_.collision_checking)
  {
    ROS_WARN("teleop_bridge: ~collision_checking is false: joint commands are not checked for collisions");
    return;
  }
  std::string urdf, source = nh_.resolveName("robot_description");
  if (!nh_.getParam("robot_description", urdf))
  {
    // A bridge started alone (teleop.launch) has the package's own model.
    source = ros::package::getPath("servosila_engineer") + "/urdf/servosila_engineer.urdf";
    std::ifstream f(source);
    std::stringstream text;
    text << f.rdbuf();
    if (!f)
      badParam(private_nh_, "collision_checking",
               "no robot_description parameter, and " + source + " cannot be read: the collision check needs the URDF");
    urdf = text.str();
  }
  kinematics::Workspace ws;
  std::string e = kinematics::loadWorkspace(params_.workspace_file, &ws);
  if (!e.empty())
    badParam(private_nh_, "workspace", e);
  kinematics::CollisionModel model;
  e = kinematics::CollisionModel::create(urdf, ws, {"waist"}, &model);
  if (!e.empty())
    badParam(private_nh_, "collision_checking", source + ": " + e);
  std::vector<std::string> joints;
  for (std::size_t j = 0; j < teleop::kNumJoints; ++j)
    joints.push_back(teleop::jointName(static_cast<teleop::Joint>(j)));
  auto guard = std::make_shared<const kinematics::CollisionGuard>(model, params_.collision, joints);
  collision_guard_ = guard;
  arm_->setMotionGuard(
      [guard](const std::array<teleop::GuardSample, teleop::kNumJoints>& samples)
      {
        std::vector<kinematics::GuardJoint> j(samples.size());
        for (std::size_t i = 0; i < samples.size(); ++i)
          j[i] = {samples[i].position, samples[i].velocity, samples[i].age, samples[i].interval};
        const kinematics::GuardVerdict v = guard->check(j);
        return teleop::GuardResult{v.scale, v.reason};
      });
  ROS_INFO("teleop_bridge: collision checking %zu bodies in %zu pairs (%s, %s): slowed from %.3f m, stopped at %.3f m",
           model.bodies().size(), model.pairs().size(), source.c_str(), params_.workspace_file.c_str(),
           params_.collision.slowdown_distance, params_.collision.stop_distance);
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
  active_source_pub_ = nh_.advertise<std_msgs::String>("active_source", 1, true);
  {
    std_msgs::Bool engaged;
    engaged.data = estop_->engaged();  // engaged when it was before a restart
    e_stop_state_pub_.publish(engaged);
    std_msgs::String none;
    none.data = teleop::kNoSource;
    active_source_pub_.publish(none);
    std_msgs::Bool off;
    off.data = false;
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
  // One forced update per ~diagnostic_period (ros/diagnostics_timer.h), not a 10 Hz poll.
  diagnostics_timer_.start(nh_, updater_.get());
  // The calls that wait on the master (the e-stop's state to the parameter server,
  // the sources' types from it) run on a queue and a thread of their own: a slow or
  // dead master must not hold up e_stop, ~release or any command's callback.
  ros::NodeHandle slow(nh_);
  slow.setCallbackQueue(&slow_queue_);
  persist_timer_ = slow.createWallTimer(ros::WallDuration(0.1), [this](const ros::WallTimerEvent&) { persistEStop(); });
  type_timer_ = slow.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { checkTopicTypes(); });
  slow_spinner_.reset(new ros::AsyncSpinner(1, &slow_queue_));
  slow_spinner_->start();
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
  subscribeSources(hints);
  headlight_sub_ =
      nh_.subscribe("headlight", 10, &TeleopBridge::headlightCallback, this, ros::TransportHints().tcpNoDelay());
}

void TeleopBridge::subscribeSources(const ros::TransportHints& hints)
{
  const auto& sources = params_.mux.sources;
  for (std::size_t i = 0; i < sources.size(); ++i)
  {
    source_subs_.push_back(nh_.subscribe<geometry_msgs::Twist>(
        sources[i].topic, 10, [this, i](const geometry_msgs::Twist::ConstPtr& m) { twistCallback(i, m); },
        ros::VoidConstPtr(), hints));
    if (!sources[i].joint_topic.empty())
      source_subs_.push_back(nh_.subscribe<sensor_msgs::JointState>(
          sources[i].joint_topic, 10,
          [this, i](const sensor_msgs::JointState::ConstPtr& m) { jointCommandCallback(i, m); }, ros::VoidConstPtr(),
          hints));
    if (!sources[i].gripper_topic.empty())
      source_subs_.push_back(nh_.subscribe<std_msgs::Int8>(
          sources[i].gripper_topic, 10, [this, i](const std_msgs::Int8::ConstPtr& m) { gripperCallback(i, m); },
          ros::VoidConstPtr(), hints));
  }
  for (std::size_t i = 0; i < params_.mux.locks.size(); ++i)
    source_subs_.push_back(nh_.subscribe<std_msgs::Bool>(
        params_.mux.locks[i].topic, 10, [this, i](const std_msgs::Bool::ConstPtr& m) { lockCallback(i, m); },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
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
  for (ros::Subscriber& sub : source_subs_)
    sub.shutdown();
  headlight_sub_.shutdown();
  e_stop_sub_.shutdown();
  e_stop_srv_.shutdown();
  release_srv_.shutdown();
  diagnostics_timer_.stop();
  type_timer_.stop();
  persist_timer_.stop();
  if (slow_spinner_)
    slow_spinner_->stop();
  if (ros::ok())
    persistEStop();  // an engagement of the last 0.1 s, too (never waits on a master that is gone)
  if (receiver_.joinable())
  {
    receiver_.join();
  }
  socket_.close();
  ROS_INFO("teleop_bridge: stopped; sent %d zero-speed packets (%llu packets in all)", kShutdownStopPackets,
           static_cast<unsigned long long>(packets_sent_.load()));
}

bool TeleopBridge::admitLocked(std::size_t source, teleop::Channel channel, double now, const char* what, bool stop)
{
  if (!running_)
    return false;
  // The activity counts whatever happens next: after an e-stop or a lost link the
  // owner is the source that was really active, not the first one heard again.
  const teleop::CommandMux::Verdict v = mux_->offer(source, channel, now, stop);
  updateOwnerLocked(now);
  if (estop_->engaged())
  {
    ++ignored_in_estop_;
    return false;
  }
  const teleop::LinkMonitor::State link = link_->state(now);
  if (link == teleop::LinkMonitor::State::kWaiting ||
      (params_.stop_on_link_down && link == teleop::LinkMonitor::State::kDown))
  {
    ++refused_link_;
    last_error_ = std::string(what) + " refused: link " + teleop::linkStateText(link);
    return false;
  }
  if (v == teleop::CommandMux::Verdict::kHeld)
    last_error_ = std::string(what) + " from " + params_.mux.sources[source].name +
                  " refused: held since the e-stop's release until this topic sends a stop or goes quiet";
  return v == teleop::CommandMux::Verdict::kAccepted;
}

void TeleopBridge::updateOwnerLocked(double now)
{
  const int owner = mux_->owner(now);
  if (owner == owner_)
    return;
  const std::string was = owner_ < 0 ? teleop::kNoSource : params_.mux.sources[static_cast<std::size_t>(owner_)].name;
  owner_ = owner;
  // The new owner starts from a stop: nothing of the old one's commands remains.
  controller_->stop();
  arm_->clearCommands();
  std_msgs::String m;
  m.data = mux_->ownerName(now);
  active_source_pub_.publish(m);
  if (params_.mux.sources.size() > 1 || params_.mux_configured)
    ROS_INFO("teleop_bridge: active source: %s (was %s)", m.data.c_str(), was.c_str());
}

void TeleopBridge::twistCallback(std::size_t source, const geometry_msgs::Twist::ConstPtr& msg)
{
  teleop::CommandOutcome out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
      return;
    const double now = steadyNow();
    if (!admitLocked(source, teleop::Channel::kTwist, now, "cmd_vel", msg->linear.x == 0.0 && msg->angular.z == 0.0))
    {
      sendIfChangedLocked(now);  // an owner change may have stopped something
      return;
    }
    out = controller_->setCommand(msg->linear.x, msg->angular.z, now);
    if (out.rejected)
    {
      last_error_ = "non-finite " + params_.mux.sources[source].topic + ": stopped";
    }
    sendIfChangedLocked(now);
  }
  wake_.notify_all();  // the watchdog deadline moved
  if (out.rejected)
  {
    ++nonfinite_commands_;
    ROS_ERROR_THROTTLE(1.0, "teleop_bridge: %s has a non-finite value (linear.x=%g, angular.z=%g): stopping",
                       params_.mux.sources[source].topic.c_str(), msg->linear.x, msg->angular.z);
  }
}

void TeleopBridge::jointCommandCallback(std::size_t source, const sensor_msgs::JointState::ConstPtr& msg)
{
  const std::string& topic = params_.mux.sources[source].joint_topic;
  if (msg->velocity.size() != msg->name.size())
  {
    ++refused_joint_commands_;
    ROS_ERROR_THROTTLE(1.0, "teleop_bridge: %s has %zu names and %zu velocities: ignored", topic.c_str(),
                       msg->name.size(), msg->velocity.size());
    return;
  }
  std::vector<std::string> problems;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
      return;
    const double now = steadyNow();
    const bool stop = std::all_of(msg->velocity.begin(), msg->velocity.end(), [](double v) { return v == 0.0; });
    if (!admitLocked(source, teleop::Channel::kJoints, now, "joint_velocity_cmd", stop))
    {
      sendIfChangedLocked(now);  // an owner change may have stopped something
      return;
    }
    for (std::size_t i = 0; i < msg->name.size(); ++i)
    {
      const teleop::Refusal r = arm_->setJointVelocity(msg->name[i], msg->velocity[i], now);
      if (r == teleop::Refusal::kUnknownJoint)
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
      last_error_ = topic + ": " + problems.front();
    }
    sendIfChangedLocked(now);
  }
  wake_.notify_all();  // a watchdog deadline moved
  if (!problems.empty())
  {
    refused_joint_commands_ += problems.size();
    std::string all;
    for (const auto& p : problems)
      all += (all.empty() ? "" : ", ") + p;
    ROS_ERROR_THROTTLE(1.0,
                       "teleop_bridge: %s refused: %s (joints: waist, shoulder, elbow, neck, flippers; finite rad/s)",
                       topic.c_str(), all.c_str());
  }
}

void TeleopBridge::gripperCallback(std::size_t source, const std_msgs::Int8::ConstPtr& msg)
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
      return;
    const double now = steadyNow();
    if (admitLocked(source, teleop::Channel::kGripper, now, "gripper_cmd", msg->data == 0))
      arm_->setGripper(msg->data, now);
    sendIfChangedLocked(now);
  }
  wake_.notify_all();
}

void TeleopBridge::lockCallback(std::size_t lock_index, const std_msgs::Bool::ConstPtr& msg)
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
      return;
    const double now = steadyNow();
    mux_->setLock(lock_index, msg->data, now);
    updateOwnerLocked(now);
    sendIfChangedLocked(now);
  }
  wake_.notify_all();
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

bool TeleopBridge::engageLocked(const std::string& why, double now)
{
  const bool newly = estop_->engage(why);
  arm_->engage();
  controller_->stop();  // a release restores no command
  if (newly)
  {
    sendLocked(now, true);  // the zeros, at once
    schedule_->sentNow(now);
    // On disk (fsync'ed) before anyone is told it is engaged; a write that fails still
    // engages, and diagnostics say so.
    writeLatchLocked(true, why);
    std_msgs::Bool b;
    b.data = true;
    e_stop_state_pub_.publish(b);
    ROS_WARN("teleop_bridge: E-STOP engaged (%s): every packet is all zero until ~release", why.c_str());
  }
  return newly;
}

void TeleopBridge::engage(const std::string& why)
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
      return;
    engageLocked(why, steadyNow());
  }
  wake_.notify_all();
}

void TeleopBridge::eStopCallback(const ros::MessageEvent<std_msgs::Bool const>& event)
{
  const std::string& from = event.getPublisherName();
  if (event.getMessage()->data)
  {
    engage("true on e_stop from " + from);
    return;
  }
  teleop::EStopLatch::FalseMessage what;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
      return;
    what = estop_->onFalse(steadyNow(), from);
    if (what == teleop::EStopLatch::FalseMessage::kRefusedRelease)
      refused_release_from_ = from;
  }
  if (what == teleop::EStopLatch::FalseMessage::kRefusedRelease)
    ROS_WARN_THROTTLE(1.0,
                      "teleop_bridge: false on e_stop from %s refused: it does not release the e-stop (only the "
                      "~release service does)",
                      from.c_str());
}

bool TeleopBridge::eStopService(TriggerEvent& event)
{
  engage("~e_stop service, called by " + event.getCallerName());
  event.getResponse().success = true;
  event.getResponse().message = "e-stop engaged";
  return true;
}

bool TeleopBridge::releaseService(TriggerEvent& event)
{
  const std::string& caller = event.getCallerName();
  std::string refused;
  bool was_engaged = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_)
      return false;
    const double now = steadyNow();
    was_engaged = estop_->engaged();
    refused = estop_->release(now);
    if (refused.empty())
    {
      arm_->release();
      controller_->stop();
      // Only a command after the release moves the robot, and not one from a source
      // that kept streaming through the e-stop: it must stop (or go quiet) first.
      mux_->holdAll();
      updateOwnerLocked(now);
      if (was_engaged)
      {
        sendLocked(now, true);
        schedule_->sentNow(now);
        // Only ~release clears the file. Should the write fail, the file still says
        // engaged: a restart comes up engaged (the safe side), and diagnostics say so.
        writeLatchLocked(false, "");
        std_msgs::Bool b;
        b.data = false;
        e_stop_state_pub_.publish(b);
      }
    }
  }
  std_srvs::Trigger::Response& res = event.getResponse();
  res.success = refused.empty();
  if (!refused.empty())
  {
    res.message = "e-stop stays engaged: " + refused;
    ROS_WARN("teleop_bridge: ~release by %s refused: %s", caller.c_str(), refused.c_str());
  }
  else if (was_engaged)
  {
    res.message = "e-stop released; the robot moves again on a new command";
    ROS_WARN("teleop_bridge: e-stop released by %s (~release service); nothing moves until a new command",
             caller.c_str());
  }
  else
  {
    res.message = "e-stop was not engaged";
  }
  return true;
}

void TeleopBridge::restoreEStop()
{
  // The file first: it survives a SIGKILL, a master restart and a rosparam set. The
  // parameter server's copy (a nodelet reload in the same master) can only add an
  // engagement, never take one away.
  latch_file_.reset(new teleop::EStopLatchFile(params_.e_stop_latch_file));
  teleop::LatchState on_disk;
  std::string read_error;
  if (!latch_file_->read(&on_disk, &read_error))
    ROS_ERROR("teleop_bridge: %s", read_error.c_str());
  bool param_engaged = false;
  std::string param_reason;
  private_nh_.param("e_stop_latched", param_engaged, false);
  private_nh_.param<std::string>("e_stop_reason", param_reason, "");
  persisted_engaged_ = param_engaged;
  const bool engaged = on_disk.engaged || param_engaged;
  const std::string reason = on_disk.engaged ? on_disk.reason : param_reason;
  const std::string where = on_disk.engaged ? params_.e_stop_latch_file : private_nh_.resolveName("e_stop_latched");
  // Written back at once: a file that cannot be written is a start-up error, not an
  // e-stop that would be lost.
  const std::string write_error = latch_file_->write({engaged, reason});
  if (!write_error.empty())
    badParam(private_nh_, "e_stop_latch_file", "the e-stop's state cannot be kept: " + write_error);
  if (!engaged)
    return;
  estop_->engage("engaged before this bridge started (" + (reason.empty() ? std::string("unknown") : reason) +
                 "); ~release to release");
  arm_->engage();
  ROS_WARN(
      "teleop_bridge: E-STOP engaged at start: %s says it was engaged before this bridge (re)started (%s); "
      "~release releases it",
      where.c_str(), reason.c_str());
}

void TeleopBridge::writeLatchLocked(bool engaged, const std::string& reason)
{
  const std::string e = latch_file_->write({engaged, reason});
  if (e == latch_file_error_)
    return;
  latch_file_error_ = e;
  if (!e.empty())
    ROS_ERROR("teleop_bridge: the e-stop is %s, but its state is not on disk: %s", engaged ? "engaged" : "released",
              e.c_str());
}

void TeleopBridge::persistEStop()
{
  bool engaged = false;
  std::string reason;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!estop_)
      return;
    engaged = estop_->engaged();
    reason = estop_->reason();
  }
  if (engaged == persisted_engaged_)
    return;
  private_nh_.setParam("e_stop_reason", reason);
  private_nh_.setParam("e_stop_latched", engaged);
  persisted_engaged_ = engaged;
}

void TeleopBridge::checkTopicTypes()
{
  ros::master::V_TopicInfo topics;
  if (!ros::master::getTopics(topics))
    return;
  auto check = [&](const std::string& name, const std::string& topic, const char* expected)
  {
    const std::string resolved = nh_.resolveName(topic);
    for (const auto& t : topics)
    {
      if (t.name != resolved || t.datatype == expected || t.datatype == "*")
        continue;
      std::string error = name;
      error.append(": ").append(resolved).append(" carries ").append(t.datatype);
      error.append(", not ").append(expected).append(": refused");
      std::lock_guard<std::mutex> lock(mutex_);
      if (std::find(type_errors_.begin(), type_errors_.end(), error) == type_errors_.end())
      {
        type_errors_.push_back(error);
        last_error_ = error;
        ROS_ERROR("teleop_bridge: %s (its publishers cannot connect: fix the publisher or the source's topic)",
                  error.c_str());
      }
    }
  };
  for (const auto& src : params_.mux.sources)
  {
    check("source " + src.name, src.topic, "geometry_msgs/Twist");
    if (!src.joint_topic.empty())
      check("source " + src.name, src.joint_topic, "sensor_msgs/JointState");
    if (!src.gripper_topic.empty())
      check("source " + src.name, src.gripper_topic, "std_msgs/Int8");
  }
  for (const auto& l : params_.mux.locks)
    check("lock " + l.name, l.topic, "std_msgs/Bool");
  check("e-stop", "e_stop", "std_msgs/Bool");
}

void TeleopBridge::applyStopRulesLocked(double now)
{
  std::string why;
  if (estop_->checkHeartbeat(now, &why))
  {
    engageLocked(why, now);
  }
  if (link_->checkDown(now))
  {
    ++link_stops_;
    if (params_.stop_on_link_down)
    {
      // Everything stops; the zero packets go on, so the robot's own watchdog stays
      // fed, and only a new command after the link is back moves anything.
      controller_->stop();
      arm_->clearCommands();
      ROS_WARN(
          "teleop_bridge: link down: no telemetry for %.1f s: tracks and joints stopped until a new command "
          "after the link is back",
          params_.link_timeout);
    }
  }
  updateOwnerLocked(now);
}

void TeleopBridge::sendLoop()
{
  std::unique_lock<std::mutex> lock(mutex_);
  while (running_)
  {
    const double now = steadyNow();
    applyStopRulesLocked(now);
    const std::vector<std::string> timed_out = arm_->checkTimeouts(now);
    for (const std::string& name : timed_out)
    {
      ROS_WARN("teleop_bridge: no command for %s for %.3f s: stopping it", name.c_str(), params_.arm.cmd_timeout);
    }
    const bool watchdog = controller_->checkTimeout(now);
    if (watchdog)
    {
      ROS_WARN("teleop_bridge: no cmd_vel for %.3f s: stopping", params_.drive.cmd_timeout);
      ++watchdog_stops_;
    }
    // A change without a new command (a timeout, a lost link, a stale joint
    // position) goes out at once; otherwise the schedule.
    if (watchdog || packetLocked(now) != last_sent_)
    {
      sendLocked(now, true);
      schedule_->sentNow(now);
    }
    else if (schedule_->due(now))
    {
      sendLocked(now, true);
      schedule_->sentOnSchedule(now);
    }
    wake_.wait_for(lock, std::chrono::duration<double>(std::max(0.0, nextWakeLocked(now) - steadyNow())));
  }
}

double TeleopBridge::nextWakeLocked(double now) const
{
  double deadline = std::min(schedule_->next(), arm_->nextDeadline());
  if (!controller_->timedOut())
  {
    deadline = std::min(deadline, controller_->timeoutDeadline());
  }
  // Just past a timeout, so that it has expired when the loop looks.
  deadline = std::min(deadline, mux_->nextChange(now) + 1e-3);
  deadline = std::min(deadline, estop_->heartbeatDeadline() + 1e-3);
  deadline = std::min(deadline, arm_->freshnessDeadline(now) + 1e-3);
  return std::min(deadline, link_->deadline(now) + 1e-3);
}

protocol::ControlPacket TeleopBridge::packetLocked(double now) const
{
  return arm_->compose(controller_->packet(), now);
}

void TeleopBridge::sendIfChangedLocked(double now)
{
  // A changed packet goes out at once; a repeated command only refreshes its
  // watchdog and rides the ~rate schedule, so a 100 Hz cmd_vel stream does not
  // become a 100 Hz packet stream unless the command really changes that fast.
  if (packetLocked(now) != last_sent_)
  {
    sendLocked(now, true);
    schedule_->sentNow(now);
  }
}

void TeleopBridge::sendLocked(double now, bool publish)
{
  const protocol::ControlPacket packet = packetLocked(now);
  const auto bytes = protocol::encodeControl(packet);
  const std::string err = socket_.sendTo(robot_, bytes.data(), bytes.size());
  if (err.empty())
  {
    ++packets_sent_;
    last_sent_ = packet;
    arm_->sent(packet);
    const bool drive_mode = teleop::tracksFollow(packet);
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
    bool up = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      up = link_->up(steadyNow());
    }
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
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::uint64_t before = telemetry_order_.last();
    const teleop::TelemetryOrder::Verdict order = telemetry_order_.offer(d.value.tick);
    if (order == teleop::TelemetryOrder::Verdict::kRefused)
    {
      last_error_ = "telemetry tick " + std::to_string(d.value.tick) + " from " + from.toString() +
                    " refused: not newer than " + std::to_string(before) + " (reordered or repeated)";
      ROS_WARN_THROTTLE(5.0, "teleop_bridge: %s (%llu so far)", last_error_.c_str(),
                        static_cast<unsigned long long>(telemetry_order_.refused()));
      return;
    }
    if (order == teleop::TelemetryOrder::Verdict::kRestart)
      ROS_WARN("teleop_bridge: telemetry tick went back to %llu from %llu: the robot restarted",
               static_cast<unsigned long long>(d.value.tick), static_cast<unsigned long long>(before));
  }
  ++telemetry_received_;
  const ros::Time stamp = ros::Time::now();

  const servosila_engineer::Telemetry t = telemetryMessage(d.value, stamp, params_.base_frame);
  sensor_msgs::JointState js;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const double now = steadyNow();
    if (running_)
      applyStopRulesLocked(now);  // a gap the sender has not seen yet still stops everything
    link_->telemetry(now);
    std::vector<teleop::JointReading> readings;
    const teleop::JointSample sample = joint_states_->update(d.value, &readings);
    for (const teleop::JointReading& r : readings)
      arm_->setPosition(r.joint, r.counts, now);
    js.name = sample.name;
    js.position = sample.position;
    js.velocity = sample.velocity;
    if (running_)
    {
      sendIfChangedLocked(now);  // a joint that reached its limit stops now, not at the next tick
    }
  }
  js.header.stamp = stamp;
  telemetry_pub_.publish(t);
  joint_state_pub_.publish(js);
}

void TeleopBridge::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  const double now = steadyNow();
  std::string last_error;
  double v = 0, w = 0, age = -1.0;
  protocol::DriveUnits units;
  bool timed_out = true, estop = false, light = false, light_wanted = false;
  teleop::LinkMonitor::State link_state = teleop::LinkMonitor::State::kWaiting;
  std::uint64_t pulses = 0;
  teleop::ArmController::Status arm;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!controller_ || !arm_ || !link_)
      return;
    last_error = last_error_;
    v = controller_->sentLinear();
    w = controller_->sentAngular();
    units = controller_->units();
    timed_out = controller_->timedOut();
    estop = arm_->engaged();
    light = arm_->headlightOn();
    light_wanted = arm_->headlightWanted();
    pulses = arm_->headlightPulses();
    arm = arm_->status(controller_->packet(), now);
    link_state = link_->state(now);
    age = link_->age(now);
  }
  summarizeLink(status, link_state, age, robot_);
  if (estop)
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "E-STOP engaged");
  }
  const std::string at_limit = jointsAtLimit(arm);
  if (!at_limit.empty())
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "at a limit: " + at_limit);
  }
  const std::string unsure = jointsWithoutPosition(arm);
  if (!unsure.empty())
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "no fresh position, not moving: " + unsure);
  }
  if (arm.guard.scale < 1.0)
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "collision check: " + arm.guard.reason);
  }
  diagnoseSafety(status, now);
  status.add("collision check", !collision_guard_          ? std::string("off (~collision_checking false)")
                                : arm.guard.reason.empty() ? std::string("clear")
                                                           : arm.guard.reason);
  status.add("link", teleop::linkStateText(link_state));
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

void TeleopBridge::diagnoseSafety(diagnostic_updater::DiagnosticStatusWrapper& status, double now)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string owner = mux_->ownerName(now);
  status.add("active source", owner);
  for (std::size_t i = 0; i < params_.mux.sources.size(); ++i)
  {
    const auto& src = params_.mux.sources[i];
    std::ostringstream o;
    o << src.topic << ", priority " << src.priority << ": " << mux_->accepted(i) << " accepted, " << mux_->dropped(i)
      << " dropped";
    status.add("source " + src.name, o.str());
  }
  for (std::size_t i = 0; i < params_.mux.locks.size(); ++i)
  {
    const auto& l = params_.mux.locks[i];
    status.add("lock " + l.name, std::string(mux_->lockEngaged(i, now) ? "engaged" : "free") + " (" + l.topic +
                                     ", priority " + std::to_string(l.priority) + ")");
  }
  if (estop_->engaged())
    status.add("e-stop reason", estop_->reason());
  status.add("e-stop latch file", params_.e_stop_latch_file);
  if (!latch_file_error_.empty())
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::ERROR, "the e-stop's state is not on disk");
    status.add("e-stop latch file error", latch_file_error_);
  }
  status.add("releases refused (false on e_stop)", estop_->refusedReleases());
  if (!refused_release_from_.empty())
    status.add("last refused release from", refused_release_from_);
  if (estop_->heartbeatEnabled())
  {
    status.addf("e-stop heartbeat age (s)", "%.3f", estop_->heartbeatAge(now));
    status.add("e-stop heartbeat stops", estop_->heartbeatStops());
  }
  else
  {
    status.add("e-stop heartbeat", "off");
  }
  status.add("commands refused: link not up", refused_link_);
  status.add("telemetry refused: tick not newer", telemetry_order_.refused());
  status.add("telemetry restarts (tick went back)", telemetry_order_.restarts());
  status.add("link-down stops", link_stops_);
  for (const std::string& e : type_errors_)
  {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::ERROR, "wrong message type");
    status.add("type error", e);
  }
}

}  // namespace servosila_engineer
