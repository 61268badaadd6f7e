// The package's own files in ROS-free gtests: the source tree's path comes from the
// build (SERVOSILA_SOURCE_DIR), the text is read whole ("" if it cannot be read).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

namespace servosila_test
{
inline std::string readFile(const std::string& path)
{
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

#ifdef SERVOSILA_SOURCE_DIR
/// A path below the package's source folder: packageFile("urdf/servosila_engineer.urdf").
inline std::string packageFile(const std::string& relative)
{
  return std::string(SERVOSILA_SOURCE_DIR) + "/" + relative;
}
#endif
}  // namespace servosila_test
