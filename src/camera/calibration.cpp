#include "servosila_engineer/camera/calibration.h"

#include <yaml-cpp/yaml.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "servosila_engineer/common/durable_file.h"

namespace servosila_engineer
{
namespace camera
{
std::size_t distortionCoefficients(const std::string& model)
{
  if (model == kPlumbBob)
    return 5;
  if (model == kRationalPolynomial)
    return 8;
  if (model == kEquidistant)
    return 4;
  return 0;
}

Calibration uncalibrated(const std::string& camera_name, int width, int height)
{
  Calibration c;
  c.camera_name = camera_name;
  c.width = width;
  c.height = height;
  return c;
}

namespace
{
template <std::size_t N>
bool allFinite(const std::array<double, N>& a)
{
  for (double v : a)
    if (!std::isfinite(v))
      return false;
  return true;
}
}  // namespace

std::string checkCalibration(const Calibration& c, int width, int height)
{
  std::ostringstream why;
  if (c.width != width || c.height != height)
  {
    why << "it is for " << c.width << "x" << c.height << ", the camera gives " << width << "x" << height;
    return why.str();
  }
  if (!c.calibrated())
    return "";  // zero K: published as uncalibrated, whatever else it holds
  const std::size_t n = distortionCoefficients(c.distortion_model);
  if (n == 0)
    return "unknown distortion model '" + c.distortion_model + "' (plumb_bob, rational_polynomial or equidistant)";
  if (c.D.size() != n)
  {
    why << c.distortion_model << " takes " << n << " distortion coefficients, not " << c.D.size();
    return why.str();
  }
  bool finite = allFinite(c.K) && allFinite(c.R) && allFinite(c.P);
  for (double v : c.D)
    finite = finite && std::isfinite(v);
  if (!finite)
    return "a number in K, D, R or P is not finite";
  if (!(c.K[0] > 0.0) || !(c.K[4] > 0.0))
    return "K's focal lengths must be positive (fx " + std::to_string(c.K[0]) + ", fy " + std::to_string(c.K[4]) + ")";
  if (!(c.P[0] > 0.0) || !(c.P[5] > 0.0))
    return "P's focal lengths must be positive (fx' " + std::to_string(c.P[0]) + ", fy' " + std::to_string(c.P[5]) +
           ")";
  return "";
}

namespace
{
// Reads a {rows, cols, data} matrix of rows x cols; "" or why.
template <typename Out>
std::string readMatrix(const YAML::Node& root, const char* key, std::size_t rows, std::size_t cols, Out* out)
{
  const YAML::Node m = root[key];
  if (!m)
    return std::string("no '") + key + "'";
  const YAML::Node data = m["data"];
  if (!data || !data.IsSequence())
    return std::string("'") + key + "' has no data list";
  if ((m["rows"] && m["rows"].as<std::size_t>() != rows) || data.size() != rows * cols)
  {
    std::ostringstream why;
    why << "'" << key << "' must be " << rows << "x" << cols << " (" << rows * cols << " numbers), not " << data.size()
        << " numbers";
    return why.str();
  }
  for (std::size_t i = 0; i < data.size(); ++i)
    (*out)[i] = data[i].as<double>();
  return "";
}

std::string parseNode(const YAML::Node& root, Calibration* c)
{
  if (!root.IsMap())
    return "not a YAML map";
  if (!root["image_width"] || !root["image_height"])
    return "no image_width or image_height";
  c->width = root["image_width"].as<int>();
  c->height = root["image_height"].as<int>();
  if (root["camera_name"])
    c->camera_name = root["camera_name"].as<std::string>();
  c->distortion_model = root["distortion_model"] ? root["distortion_model"].as<std::string>() : std::string(kPlumbBob);
  std::string e = readMatrix(root, "camera_matrix", 3, 3, &c->K);
  if (e.empty())
    e = readMatrix(root, "rectification_matrix", 3, 3, &c->R);
  if (e.empty())
    e = readMatrix(root, "projection_matrix", 3, 4, &c->P);
  if (!e.empty())
    return e;
  const YAML::Node d = root["distortion_coefficients"];
  if (!d || !d["data"] || !d["data"].IsSequence())
    return "no 'distortion_coefficients' data list";
  c->D.clear();
  for (const auto& v : d["data"])
    c->D.push_back(v.as<double>());
  return "";
}
}  // namespace

std::string parseCalibrationYaml(const std::string& text, const std::string& where, Calibration* out)
{
  Calibration c;
  std::string e;
  try
  {
    e = parseNode(YAML::Load(text), &c);
  }
  catch (const YAML::Exception& ex)
  {
    e = ex.what();  // yaml-cpp says the line and column
  }
  if (!e.empty())
    return where + ": " + e;
  *out = c;
  return "";
}

namespace
{
void writeNumbers(std::ostream& os, const double* v, std::size_t n)
{
  os << "[";
  for (std::size_t i = 0; i < n; ++i)
  {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v[i]);
    os << (i ? ", " : "") << buf;
  }
  os << "]";
}

void writeMatrix(std::ostream& os, const char* key, std::size_t rows, std::size_t cols, const double* v)
{
  os << key << ":\n  rows: " << rows << "\n  cols: " << cols << "\n  data: ";
  writeNumbers(os, v, rows * cols);
  os << "\n";
}
}  // namespace

namespace
{
// s as a YAML scalar: as it is if it is plain (letters, digits, _ . / -), else double-quoted.
std::string yamlString(const std::string& s)
{
  bool plain = !s.empty() && s[0] != '-';
  for (char ch : s)
    plain = plain && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.' || ch == '/' || ch == '-');
  if (plain)
    return s;
  std::string q = "\"";
  for (char ch : s)
  {
    if (ch == '"' || ch == '\\')
      q += '\\';
    q += ch;
  }
  return q + "\"";
}
}  // namespace

std::string calibrationToYaml(const Calibration& c)
{
  std::ostringstream os;
  os << "image_width: " << c.width << "\nimage_height: " << c.height << "\ncamera_name: " << yamlString(c.camera_name)
     << "\n";
  writeMatrix(os, "camera_matrix", 3, 3, c.K.data());
  os << "distortion_model: " << (c.distortion_model.empty() ? kPlumbBob : c.distortion_model.c_str()) << "\n";
  writeMatrix(os, "distortion_coefficients", 1, c.D.size(), c.D.data());
  writeMatrix(os, "rectification_matrix", 3, 3, c.R.data());
  writeMatrix(os, "projection_matrix", 3, 4, c.P.data());
  return os.str();
}

LoadResult loadCalibrationFile(const std::string& path, Calibration* out, std::string* error)
{
  struct stat st
  {
  };
  if (::stat(path.c_str(), &st) != 0 && errno == ENOENT)
    return LoadResult::kNoFile;
  errno = 0;
  std::ifstream in(path);
  if (!in || S_ISDIR(st.st_mode))
  {
    *error = path + ": " + (S_ISDIR(st.st_mode) ? "a folder, not a file" : std::strerror(errno ? errno : EACCES));
    return LoadResult::kError;
  }
  std::stringstream text;
  text << in.rdbuf();
  *error = parseCalibrationYaml(text.str(), path, out);
  return error->empty() ? LoadResult::kLoaded : LoadResult::kError;
}

// Through a temporary file, fsync'ed, renamed, the folder fsync'ed (common/durable_file.h):
// a power cut right after a commit cannot leave an empty file behind the rename.
std::string saveCalibrationFile(const std::string& path, const Calibration& c)
{
  return writeFileDurably(path, calibrationToYaml(c));
}

namespace
{
void replaceAll(std::string* s, const std::string& from, const std::string& to)
{
  for (std::size_t at = s->find(from); at != std::string::npos; at = s->find(from, at + to.size()))
    s->replace(at, from.size(), to);
}
}  // namespace

std::string resolveCalibrationUrl(const std::string& url, const std::string& camera_name, const std::string& ros_home,
                                  const std::function<std::string(const std::string&)>& package_path, std::string* path)
{
  std::string u = url.empty() ? "file://${ROS_HOME}/camera_info/${NAME}.yaml" : url;
  replaceAll(&u, "${NAME}", camera_name);
  replaceAll(&u, "${ROS_HOME}", ros_home);
  const std::string file = "file://", package = "package://";
  if (u.compare(0, file.size(), file) == 0)
  {
    *path = u.substr(file.size());
    if (path->empty() || (*path)[0] != '/')
      return "'" + url + "': a file:// URL needs an absolute path (file:///...)";
    return "";
  }
  if (u.compare(0, package.size(), package) == 0)
  {
    const std::string rest = u.substr(package.size());
    const std::size_t slash = rest.find('/');
    if (slash == std::string::npos || slash == 0 || slash + 1 == rest.size())
      return "'" + url + "': a package:// URL is package://<package>/<path>";
    const std::string dir = package_path ? package_path(rest.substr(0, slash)) : std::string();
    if (dir.empty())
      return "'" + url + "': no package '" + rest.substr(0, slash) + "'";
    *path = dir + rest.substr(slash);
    return "";
  }
  return "'" + url + "' is not a file:// or package:// URL";
}

}  // namespace camera
}  // namespace servosila_engineer
