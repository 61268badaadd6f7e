#include "servosila_engineer/ros/camera_controls.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace servosila_engineer
{
namespace
{
int clampInt(std::int64_t v)
{
  return static_cast<int>(std::max<std::int64_t>(std::numeric_limits<int>::min(),
                                                 std::min<std::int64_t>(std::numeric_limits<int>::max(), v)));
}

// A Python literal string (edit_method is read with eval by the clients).
std::string pyString(const std::string& s)
{
  std::string r = "'";
  for (char c : s)
  {
    if (c == '\'' || c == '\\')
      r += '\\';
    if (static_cast<unsigned char>(c) >= 0x20)
      r += c;
  }
  return r + "'";
}

std::string enumEditMethod(const camera::ControlInfo& c)
{
  std::string items;
  for (const auto& m : c.menu)
  {
    items += (items.empty() ? "" : ", ") + std::string("{'name': ") + pyString(m.second) +
             ", 'type': 'int', 'value': " + std::to_string(m.first) +
             ", 'srcline': 0, 'srcfile': '', 'description': " + pyString(m.second) +
             ", 'cconsttype': 'const int', 'ctype': 'int'}";
  }
  return "{'enum': [" + items + "], 'enum_description': " + pyString(c.label) + "}";
}

dynamic_reconfigure::GroupState rootState()
{
  dynamic_reconfigure::GroupState g;
  g.name = "Default";
  g.state = true;
  g.id = 0;
  g.parent = 0;
  return g;
}

template <typename Fn>
dynamic_reconfigure::Config configOf(const std::vector<camera::ControlInfo>& controls, Fn value)
{
  dynamic_reconfigure::Config cfg;
  for (const auto& c : controls)
  {
    if (c.read_only)
      continue;
    if (c.type == camera::ControlInfo::Type::kBoolean)
    {
      dynamic_reconfigure::BoolParameter b;
      b.name = c.name;
      b.value = value(c) != 0;
      cfg.bools.push_back(b);
    }
    else
    {
      dynamic_reconfigure::IntParameter i;
      i.name = c.name;
      i.value = clampInt(value(c));
      cfg.ints.push_back(i);
    }
  }
  cfg.groups.push_back(rootState());
  return cfg;
}

}  // namespace

dynamic_reconfigure::ConfigDescription describeControls(const std::vector<camera::ControlInfo>& controls)
{
  dynamic_reconfigure::ConfigDescription d;
  dynamic_reconfigure::Group root;
  root.name = "Default";
  root.type = "";
  root.parent = 0;
  root.id = 0;
  for (const auto& c : controls)
  {
    if (c.read_only)
      continue;
    dynamic_reconfigure::ParamDescription p;
    p.name = c.name;
    p.type = c.type == camera::ControlInfo::Type::kBoolean ? "bool" : "int";
    p.level = 0;
    p.description = c.label + " (V4L2 control)";
    p.edit_method = c.type == camera::ControlInfo::Type::kMenu && !c.menu.empty() ? enumEditMethod(c) : "";
    root.parameters.push_back(p);
  }
  d.groups.push_back(root);
  d.min = configOf(controls, [](const camera::ControlInfo& c) { return c.minimum; });
  d.max = configOf(controls, [](const camera::ControlInfo& c) { return c.maximum; });
  d.dflt = configOf(controls, [](const camera::ControlInfo& c) { return c.default_value; });
  return d;
}

dynamic_reconfigure::Config controlValues(const std::vector<camera::ControlInfo>& controls)
{
  return configOf(controls, [](const camera::ControlInfo& c) { return c.value; });
}

CameraControlServer::CameraControlServer(const ros::NodeHandle& private_nh, SetFn set, QueryFn query)
    : nh_(private_nh), set_(std::move(set)), query_(std::move(query))
{
  descriptions_ = nh_.advertise<dynamic_reconfigure::ConfigDescription>("parameter_descriptions", 1, true);
  updates_ = nh_.advertise<dynamic_reconfigure::Config>("parameter_updates", 1, true);
  service_ = nh_.advertiseService("set_parameters", &CameraControlServer::onSet, this);
  refresh();
}

void CameraControlServer::refresh()
{
  std::lock_guard<std::mutex> l(mutex_);
  const auto controls = query_();
  descriptions_.publish(describeControls(controls));
  updates_.publish(controlValues(controls));
}

bool CameraControlServer::onSet(dynamic_reconfigure::Reconfigure::Request& req,
                                dynamic_reconfigure::Reconfigure::Response& res)
{
  std::lock_guard<std::mutex> l(mutex_);
  auto apply = [this](const std::string& name, std::int64_t value)
  {
    const std::string e = set_(name, value);
    if (!e.empty())
      ROS_WARN("%s: %s", nh_.getNamespace().c_str(), e.c_str());
  };
  for (const auto& b : req.config.bools)
    apply(b.name, b.value ? 1 : 0);
  for (const auto& i : req.config.ints)
    apply(i.name, i.value);
  for (const auto& d : req.config.doubles)
  {
    if (std::isfinite(d.value) && d.value == std::round(d.value) && std::fabs(d.value) < 9.0e15)
      apply(d.name, static_cast<std::int64_t>(d.value));
    else
      ROS_WARN("%s: control %s = %g is not an integer", nh_.getNamespace().c_str(), d.name.c_str(), d.value);
  }
  for (const auto& s : req.config.strs)
    ROS_WARN("%s: control %s: V4L2 controls take integers, not '%s'", nh_.getNamespace().c_str(), s.name.c_str(),
             s.value.c_str());
  // The values the device now has (it may round to its step).
  res.config = controlValues(query_());
  updates_.publish(res.config);
  return true;
}

}  // namespace servosila_engineer
