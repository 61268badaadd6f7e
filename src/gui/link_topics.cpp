#include "servosila_engineer/gui/link_topics.h"

namespace servosila_engineer
{
namespace gui
{
namespace
{
std::string trimmed(const std::string& s)
{
  const std::size_t b = s.find_first_not_of(" \t\n");
  const std::size_t e = s.find_last_not_of(" \t\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

}  // namespace

std::string siblingTopic(const std::string& topic, const std::string& name)
{
  if (!name.empty() && name[0] == '/')
    return name;
  const std::string t = trimmed(topic);
  const std::size_t slash = t.rfind('/');
  if (slash != std::string::npos)
    return t.substr(0, slash + 1) + name;
  return !t.empty() && t[0] == '~' ? "~" + name : name;  // ~gui_vel -> ~e_stop
}

LinkTopics resolved(LinkTopics t)
{
  t.cmd_vel = trimmed(t.cmd_vel);
  if (t.cmd_vel.empty())
    t.cmd_vel = LinkTopics().cmd_vel;
  t.telemetry = trimmed(t.telemetry);
  if (t.telemetry.empty())
    t.telemetry = LinkTopics().telemetry;
  const auto beside = [&t](std::string* field, const char* name)
  {
    *field = trimmed(*field);
    if (field->empty())
      *field = siblingTopic(t.cmd_vel, name);
  };
  beside(&t.joint, "gui_joint_velocity_cmd");
  beside(&t.gripper, "gui_gripper_cmd");
  beside(&t.pad_cmd_vel, "joy_vel");
  beside(&t.pad_joint, "joy_joint_velocity_cmd");
  beside(&t.pad_gripper, "joy_gripper_cmd");
  t.bridge = trimmed(t.bridge);
  if (t.bridge.empty())
    t.bridge = LinkTopics().bridge;
  t.bridge = siblingTopic(t.cmd_vel, t.bridge);
  return t;
}

}  // namespace gui
}  // namespace servosila_engineer
