// The robot view's YAML reader, shared by robot_view.cpp and model_file.cpp. Internal.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "servosila_engineer/grasp/robot_view.h"

namespace servosila_engineer
{
namespace grasp
{
/// Reads a robot view from a YAML map (fields as robotViewYaml writes them; `frame`
/// optional). where prefixes the field names in errors ("robot_view."). "" on success.
std::string robotViewFromYaml(const YAML::Node& n, const std::string& where, RobotView* out);

}  // namespace grasp
}  // namespace servosila_engineer
