#include "servosila_engineer/ros/gamepad_teleop.h"
#include "servosila_engineer/common/clock.h"

#include <geometry_msgs/Twist.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Int8.h>

#include <chrono>

#include "servosila_engineer/ros/params.h"
#include "servosila_engineer/teleop/evdev_gamepad.h"

namespace servosila_engineer
{
namespace
{
double monotonicNow()
{
  return monotonicSeconds();
}
}  // namespace

GamepadTeleop::GamepadTeleop(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), private_nh_(private_nh)
{
}

GamepadTeleop::~GamepadTeleop()
{
  stop();
}

GamepadTeleopParams GamepadTeleop::readParams() const
{
  const ros::NodeHandle& p = private_nh_;
  GamepadTeleopParams r;
  teleop::PadTeleopConfig& c = r.pad;
  readParam(p, "device", &r.device, "a string (an evdev path, or \"\" for the first pad found)");
  int deadman = static_cast<int>(c.deadman_button);
  readParam(p, "deadman_button", &deadman, "an integer (the joystick API's button number; 4 = LB)");
  if (deadman < 0)
    badParam(p, "deadman_button", "must be 0.." + std::to_string(teleop::kNumPadButtons - 1));
  c.deadman_button = static_cast<std::size_t>(deadman);
  readParam(p, "max_linear", &c.max_linear, "a number (m/s)");
  readParam(p, "max_angular", &c.max_angular, "a number (rad/s)");
  readParam(p, "deadzone", &c.deadzone, "a number in [0, 1)");
  double rate = 1.0 / c.period;
  readParam(p, "rate", &rate, "a number (Hz)");
  if (!(rate >= 0.1 && rate <= 100.0))
    badParam(p, "rate", "must be in 0.1..100 Hz");
  c.period = 1.0 / rate;
  for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
    readParam(p, std::string("joint_scale/") + teleop::jointName(static_cast<teleop::Joint>(i)), &c.joint_scale[i],
              "a number (rad/s at full deflection; negative reverses)");
  const std::string e = teleop::validate(c);
  if (!e.empty())
    badParam(p, e.substr(0, e.find(':')), e.substr(e.find(':') + 2));
  return r;
}

void GamepadTeleop::start()
{
  if (running_)
    return;
  params_ = readParams();
  // The pad's own topics: the bridge arbitrates them against the GUI's and autonomy's
  // (config/teleop.yaml, ~topics), so no two sources share one topic.
  twist_pub_ = nh_.advertise<geometry_msgs::Twist>("joy_vel", 10);
  joints_pub_ = nh_.advertise<sensor_msgs::JointState>("joy_joint_velocity_cmd", 10);
  gripper_pub_ = nh_.advertise<std_msgs::Int8>("joy_gripper_cmd", 10);
  light_pub_ = nh_.advertise<std_msgs::Bool>("headlight", 10);
  light_state_sub_ = nh_.subscribe<std_msgs::Bool>("headlight_state", 1,
                                                   [this](const std_msgs::Bool::ConstPtr& m)
                                                   {
                                                     light_on_ = m->data;
                                                     light_known_ = true;
                                                   });
  // Named after this adapter, also inside a nodelet manager.
  updater_.reset(new diagnostic_updater::Updater(nh_, private_nh_, private_nh_.getNamespace()));
  updater_->setHardwareID(params_.device.empty() ? "gamepad (first found)" : params_.device);
  updater_->add("gamepad", this, &GamepadTeleop::diagnose);
  diagnostics_timer_ =
      nh_.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_->force_update(); });
  running_ = true;
  thread_ = std::thread([this] { run(); });
  ROS_INFO("gamepad_teleop: waiting for %s; hold button %zu (LB) to move",
           params_.device.empty() ? "a game pad in /dev/input" : params_.device.c_str(), params_.pad.deadman_button);
}

void GamepadTeleop::stop()
{
  if (!running_.exchange(false))
    return;
  if (thread_.joinable())
    thread_.join();
  diagnostics_timer_.stop();
  light_state_sub_.shutdown();
}

void GamepadTeleop::run()
{
  teleop::EvdevGamepad pad(params_.device);
  teleop::PadTeleop teleop(params_.pad);
  std::string last_error;
  while (running_)
  {
    const bool was_connected = pad.connected();
    // 20 ms: the commands follow the pad within that, and the clock republishes.
    pad.poll(20, monotonicNow());
    if (pad.connected() != was_connected)
    {
      if (pad.connected())
        ROS_INFO("gamepad_teleop: %s (%s) connected", pad.name().c_str(), pad.path().c_str());
      else
        ROS_WARN("gamepad_teleop: the pad is gone (%s)%s", pad.lastError().c_str(),
                 teleop.active() ? ": everything stops" : "");
      std::lock_guard<std::mutex> lock(status_mutex_);
      (pad.connected() ? plugs_ : unplugs_)++;
    }
    if (!pad.connected() && pad.lastError() != last_error)
    {
      last_error = pad.lastError();
      ROS_INFO_THROTTLE(10.0, "gamepad_teleop: %s", last_error.c_str());
    }
    const bool was_active = teleop.active(), was_arm = teleop.armMode(), was_held = teleop.heldBack();
    const teleop::PadOutput out = teleop.update(pad.state(), monotonicNow());
    if (teleop.active() && teleop.heldBack() && !was_held)
      ROS_INFO(
          "gamepad_teleop: a stick or RT was off centre at a mode switch or the dead-man press: "
          "it does nothing until it has been centred");
    if (teleop.armMode() != was_arm)
      ROS_INFO("gamepad_teleop: %s mode (the left stick moves %s)", teleop.armMode() ? "arm" : "drive",
               teleop.armMode() ? "the waist and shoulder" : "the tracks");
    if (teleop.active() != was_active)
      ROS_INFO("gamepad_teleop: dead-man %s", teleop.active() ? "held" : "released: stop");
    publish(out);
    std::lock_guard<std::mutex> lock(status_mutex_);
    pad_name_ = pad.connected() ? pad.name() + " (" + pad.path() + ")" : "";
    pad_error_ = pad.lastError();
    connected_ = pad.connected();
    active_ = teleop.active();
    arm_mode_ = teleop.armMode();
    held_back_ = teleop.active() && teleop.heldBack();
  }
  // Stopping while something moved: the same zero as letting go of the dead-man.
  if (teleop.active())
    publish(teleop.update(teleop::PadState(), monotonicNow()));
}

void GamepadTeleop::publish(const teleop::PadOutput& out)
{
  if (out.twist)
  {
    geometry_msgs::Twist t;
    t.linear.x = out.linear;
    t.angular.z = out.angular;
    twist_pub_.publish(t);
  }
  if (out.joints)
  {
    sensor_msgs::JointState j;
    j.header.stamp = ros::Time::now();
    for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
    {
      j.name.push_back(teleop::jointName(static_cast<teleop::Joint>(i)));
      j.velocity.push_back(out.joint_velocity[i]);
    }
    joints_pub_.publish(j);
  }
  if (out.gripper)
  {
    std_msgs::Int8 g;
    g.data = static_cast<std::int8_t>(out.gripper_direction);
    gripper_pub_.publish(g);
  }
  if (out.toggle_headlight)
  {
    // The bridge tracks the light from its pulses (headlight_state); without it yet,
    // the light is taken as off, so the first press asks for on.
    std_msgs::Bool b;
    b.data = !(light_known_ && light_on_);
    light_pub_.publish(b);
    light_on_ = b.data;  // until headlight_state says otherwise
    light_known_ = true;
    std::lock_guard<std::mutex> lock(status_mutex_);
    ++toggles_;
  }
}

void GamepadTeleop::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::lock_guard<std::mutex> lock(status_mutex_);
  if (connected_)
    status.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "%s; dead-man %s, %s mode", pad_name_.c_str(),
                    active_ ? "held" : "released", arm_mode_ ? "arm" : "drive");
  else
    status.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "no game pad: %s", pad_error_.c_str());
  status.add("connected", connected_);
  status.add("dead-man held", active_);
  status.add("arm mode", arm_mode_);
  status.add("waiting for a stick to be centred", held_back_);
  status.add("plugged in", plugs_);
  status.add("unplugged", unplugs_);
  status.add("headlight toggles", toggles_);
}

}  // namespace servosila_engineer
