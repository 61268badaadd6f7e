#include "servosila_engineer/gui/arm_input.h"

#include <algorithm>
#include <cmath>

namespace servosila_engineer
{
namespace gui
{
namespace
{
int sign(int d)
{
  return d > 0 ? 1 : (d < 0 ? -1 : 0);
}
}  // namespace

ArmInput::ArmInput(JointSink joints, GripperSink gripper, double period)
    : joint_sink_(std::move(joints)), gripper_sink_(std::move(gripper)), period_(period)
{
}

void ArmInput::setSpeed(double rad_s)
{
  if (std::isfinite(rad_s) && rad_s > 0.0)
    speed_ = rad_s;
}

void ArmInput::setHold(teleop::Joint joint, int direction, double now)
{
  int& h = hold_[static_cast<std::size_t>(joint)];
  const int d = estop_ ? 0 : sign(direction);
  if (h == d)
    return;  // auto-repeat of a held key changes nothing
  h = d;
  update(now, true);
}

void ArmInput::setGripperHold(int direction, double now)
{
  const int d = estop_ ? 0 : sign(direction);
  if (gripper_ == d)
    return;
  gripper_ = d;
  update(now, true);
}

bool ArmInput::jointsActive() const
{
  return !estop_ && std::any_of(hold_.begin(), hold_.end(), [](int h) { return h != 0; });
}

JointVelocities ArmInput::command() const
{
  JointVelocities v{};
  if (estop_)
    return v;
  for (std::size_t i = 0; i < v.size(); ++i)
    v[i] = hold_[i] == 0 ? 0.0 : hold_[i] * speed_;
  return v;
}

void ArmInput::tick(double now)
{
  update(now, false);
}

void ArmInput::update(double now, bool changed)
{
  if (estop_)
    return;
  const bool joints = jointsActive();
  if (joints && (changed || now - joints_sent_ >= period_ - 1e-9))
  {
    joints_sent_ = now;
    joint_sink_(command());
  }
  else if (!joints && joints_were_active_)
  {
    joints_sent_ = now;
    joint_sink_(JointVelocities{});
  }
  joints_were_active_ = joints;
  const bool gripper = gripper_ != 0;
  if (gripper && (changed || now - gripper_sent_ >= period_ - 1e-9))
  {
    gripper_sent_ = now;
    gripper_sink_(gripper_);
  }
  else if (!gripper && gripper_was_active_)
  {
    gripper_sent_ = now;
    gripper_sink_(0);
  }
  gripper_was_active_ = gripper;
}

void ArmInput::stop(double now)
{
  hold_.fill(0);
  gripper_ = 0;
  update(now, true);
}

void ArmInput::focusLost(double now)
{
  if (estop_)
    return;  // the latch sent its zeros and holds everything
  hold_.fill(0);
  gripper_ = 0;
  joints_were_active_ = gripper_was_active_ = false;
  joints_sent_ = gripper_sent_ = now;
  joint_sink_(JointVelocities{});
  gripper_sink_(0);
}

void ArmInput::emergencyStop(double now)
{
  if (estop_)
    return;
  stop(now);  // the zeros first, then the latch
  estop_ = true;
}

void ArmInput::rearm()
{
  estop_ = false;
  hold_.fill(0);
  gripper_ = 0;
  joints_were_active_ = gripper_was_active_ = false;
}

}  // namespace gui
}  // namespace servosila_engineer
