#include "servosila_engineer/teleop/gamepad.h"

#include <algorithm>
#include <cmath>

namespace servosila_engineer
{
namespace teleop
{
double applyDeadzone(double v, double deadzone)
{
  if (!std::isfinite(v))
    return 0.0;
  const double a = std::min(1.0, std::fabs(v));
  if (!(a > deadzone))  // also with a NaN deadzone
    return 0.0;
  const double r = std::min(1.0, (a - deadzone) / (1.0 - deadzone));
  if (r < kMinPadOutput)
    return 0.0;
  return std::copysign(r, v);
}

std::string validate(const PadTeleopConfig& c)
{
  if (c.deadman_button >= kNumPadButtons)
    return "deadman_button: must be 0.." + std::to_string(kNumPadButtons - 1);
  if (!std::isfinite(c.max_linear) || c.max_linear < 0.0)
    return "max_linear: must be a number >= 0 (m/s)";
  if (!std::isfinite(c.max_angular) || c.max_angular < 0.0)
    return "max_angular: must be a number >= 0 (rad/s)";
  for (std::size_t i = 0; i < kNumJoints; ++i)
    if (!std::isfinite(c.joint_scale[i]) || std::fabs(c.joint_scale[i]) > 10.0)
      return std::string("joint_scale/") + jointName(static_cast<Joint>(i)) + ": must be a number in -10..10 (rad/s)";
  if (!std::isfinite(c.deadzone) || c.deadzone < 0.0 || c.deadzone >= 1.0)
    return "deadzone: must be in [0, 1)";
  if (!std::isfinite(c.period) || c.period <= 0.0 || c.period > 10.0)
    return "period: must be in (0, 10] s";
  return "";
}

PadTeleop::PadTeleop(const PadTeleopConfig& config) : config_(config) {}

void PadTeleop::setDriveLimits(double max_linear, double max_angular)
{
  if (std::isfinite(max_linear) && max_linear >= 0.0)
    config_.max_linear = max_linear;
  if (std::isfinite(max_angular) && max_angular >= 0.0)
    config_.max_angular = max_angular;
}

PadOutput PadTeleop::command(const PadState& s) const
{
  PadOutput c;
  const double dz = config_.deadzone;
  const auto axis = [&](std::size_t a) { return held_back_[a] ? 0.0 : applyDeadzone(s.axes[a], dz); };
  const double lx = axis(kPadLeftX), ly = axis(kPadLeftY), ry = axis(kPadRightY);
  const auto scale = [this](Joint j) { return config_.joint_scale[static_cast<std::size_t>(j)]; };
  auto& v = c.joint_velocity;
  if (arm_mode_)
  {
    v[static_cast<std::size_t>(Joint::kWaist)] = -lx * scale(Joint::kWaist);
    v[static_cast<std::size_t>(Joint::kShoulder)] = -ly * scale(Joint::kShoulder);
  }
  else
  {
    c.linear = -ly * config_.max_linear;
    c.angular = -lx * config_.max_angular;
  }
  const Joint right = s.buttons[kPadRightStick] ? Joint::kNeck : Joint::kElbow;
  v[static_cast<std::size_t>(right)] = -ry * scale(right);
  const bool up = !held_back_[kPadRightTrigger] && s.axes[kPadRightTrigger] > 0.5, down = buttonDown(s, kPadRB);
  v[static_cast<std::size_t>(Joint::kFlippers)] = (up == down ? 0.0 : (up ? 1.0 : -1.0)) * scale(Joint::kFlippers);
  const bool open = buttonDown(s, kPadA), close = buttonDown(s, kPadY);
  c.gripper_direction = open == close ? 0 : (open ? 1 : -1);
  for (double& x : v)
    if (x == 0.0)
      x = 0.0;  // no -0.0 on the wire
  if (c.linear == 0.0)
    c.linear = 0.0;
  if (c.angular == 0.0)
    c.angular = 0.0;
  return c;
}

std::uint32_t PadTeleop::pressed(const PadState& s, std::size_t b) const
{
  if (!s.connected)
    return 0;
  if (last_.connected && s.presses[b] >= last_.presses[b] && s.presses[b] != last_.presses[b])
    return s.presses[b] - last_.presses[b];
  return s.buttons[b] && !last_.buttons[b] ? 1 : 0;
}

bool PadTeleop::heldBack() const
{
  return std::find(held_back_.begin(), held_back_.end(), true) != held_back_.end() ||
         std::find(button_held_back_.begin(), button_held_back_.end(), true) != button_held_back_.end();
}

bool PadTeleop::buttonDown(const PadState& s, std::size_t b) const
{
  return s.buttons[b] && !button_held_back_[b];
}

bool PadTeleop::centred(const PadState& s, std::size_t a) const
{
  // A NaN or infinite reading is no centre: the axis stays held back.
  const double v = s.axes[a];
  if (!std::isfinite(v))
    return false;
  return a == kPadRightTrigger ? v <= 0.5 : applyDeadzone(v, config_.deadzone) == 0.0;
}

void PadTeleop::holdBackChangedAxes(const PadState& s, bool deadman_down, bool left_click)
{
  const bool right_change =
      s.buttons[kPadRightStick] != last_.buttons[kPadRightStick] || pressed(s, kPadRightStick) > 0;
  if (deadman_down)
  {
    held_back_[kPadLeftX] = held_back_[kPadLeftY] = held_back_[kPadRightY] = held_back_[kPadRightTrigger] = true;
    for (const std::size_t b : {kPadRB, kPadA, kPadY})
      button_held_back_[b] = s.buttons[b];
  }
  for (const std::size_t b : {kPadRB, kPadA, kPadY})
    if (button_held_back_[b] && !s.buttons[b] && pressed(s, b) == 0)
      button_held_back_[b] = false;  // let go since: from now on it works
  if (left_click)
    held_back_[kPadLeftX] = held_back_[kPadLeftY] = true;
  if (right_change)
    held_back_[kPadRightY] = true;
  for (std::size_t a = 0; a < kNumPadAxes; ++a)
    if (held_back_[a] && centred(s, a))
      held_back_[a] = false;
}

PadOutput PadTeleop::update(const PadState& s, double now)
{
  PadOutput out;
  const std::uint32_t left_clicks = pressed(s, kPadLeftStick);
  if (!s.connected)
    arm_mode_ = false;
  else if (left_clicks % 2 == 1)
    arm_mode_ = !arm_mode_;  // the mode moves nothing by itself: holdBackChangedAxes
  bool deadman = s.connected && s.buttons[config_.deadman_button];
  if (wait_deadman_release_)
  {
    if (!deadman)
      wait_deadman_release_ = false;  // let go: the next press is a new one
    deadman = false;
  }
  const bool deadman_down = deadman && !active_;
  // B pressed in the update the dead-man goes down is one held before it: no toggle.
  const bool light_pressed = !deadman_down && pressed(s, kPadB) % 2 == 1;
  if (s.connected)
    holdBackChangedAxes(s, deadman_down, left_clicks > 0);
  last_ = s;
  if (deadman)
  {
    PadOutput c = command(s);
    const bool changed = !active_ || c.linear != last_output_.linear || c.angular != last_output_.angular ||
                         c.joint_velocity != last_output_.joint_velocity ||
                         c.gripper_direction != last_output_.gripper_direction;
    if (changed || now - last_sent_ >= config_.period - 1e-9)
    {
      out = c;
      out.twist = out.joints = out.gripper = true;
      last_sent_ = now;
      last_output_ = c;
    }
    out.toggle_headlight = light_pressed;
    active_ = true;
  }
  else if (active_)
  {
    // The dead-man let go, or the pad gone: one zero of everything.
    out.twist = out.joints = out.gripper = true;
    active_ = false;
    last_output_ = PadOutput();
    last_sent_ = now;
  }
  return out;
}

}  // namespace teleop
}  // namespace servosila_engineer
