// The robot view's YAML reader, and the YAML file reading and writing, shared by
// robot_view.cpp and model_file.cpp. Internal.
#pragma once

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <string>

#include "servosila_engineer/grasp/robot_view.h"

namespace servosila_engineer
{
namespace grasp
{
/// Reads a robot view from a YAML map (fields as robotViewYaml writes them; `frame`
/// optional). where prefixes the field names in errors ("robot_view."). "" on success.
std::string robotViewFromYaml(const YAML::Node& n, const std::string& where, RobotView* out);

/// Parses the YAML file at path into *root. "" on success; path + ": " + cannot_read
/// if the file cannot be read, or path + ": not valid YAML: " and the parser's words.
inline std::string loadYamlFile(const std::string& path, const std::string& cannot_read, YAML::Node* root)
{
  try
  {
    *root = YAML::LoadFile(path);
  }
  catch (const YAML::BadFile&)
  {
    return path + ": " + cannot_read;
  }
  catch (const YAML::Exception& e)
  {
    return path + ": not valid YAML: " + e.what();
  }
  return std::string();
}

/// Writes text to the file at path. "" on success, else path + ": cannot write" or
/// path + ": write failed".
inline std::string writeTextFile(const std::string& path, const std::string& text)
{
  std::ofstream f(path);
  if (!f)
    return path + ": cannot write";
  f << text;
  f.close();
  return f ? std::string() : path + ": write failed";
}

}  // namespace grasp
}  // namespace servosila_engineer
