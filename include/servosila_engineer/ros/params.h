// Parameter reading shared by the ROS adapters: read once, type-checked, and a bad
// value stops start-up with a message naming the parameter.
#pragma once

#include <ros/node_handle.h>

#include <stdexcept>
#include <string>

namespace servosila_engineer
{
/// Throws std::runtime_error("invalid parameter /ns/name (~name): why").
[[noreturn]] inline void badParam(const ros::NodeHandle& pnh, const std::string& name, const std::string& why)
{
  throw std::runtime_error("invalid parameter " + pnh.resolveName(name) + " (~" + name + "): " + why);
}

/// Reads ~name into *value if it is set; a value of the wrong type is an error, not
/// a silent default. type_name says what was expected ("a number (Hz)").
template <typename T>
void readParam(const ros::NodeHandle& pnh, const std::string& name, T* value, const char* type_name)
{
  if (pnh.hasParam(name) && !pnh.getParam(name, *value))
  {
    badParam(pnh, name, std::string("must be ") + type_name);
  }
}

}  // namespace servosila_engineer
