// teleop_bridge's parameters: read once, checked, and logged with the values used.
#include "servosila_engineer/ros/teleop_bridge.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <string>

#include <ros/package.h>

#include "servosila_engineer/ros/params.h"

namespace servosila_engineer
{
namespace
{
void requireRange(const ros::NodeHandle& pnh, const std::string& name, double v, double lo, double hi, bool lo_open,
                  const char* unit)
{
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (!ok)
  {
    std::ostringstream s;
    s << v << " is out of range " << (lo_open ? "(" : "[") << lo << ", " << hi << "] " << unit;
    badParam(pnh, name, s.str());
  }
}

// A core validate()'s verdict ("linear_scale = -1: must be ...") as a parameter
// error naming ~linear_scale.
void requireValid(const ros::NodeHandle& pnh, const std::string& error)
{
  if (error.empty())
    return;
  const std::size_t eq = error.find(" = ");
  badParam(pnh, error.substr(0, eq), eq == std::string::npos ? error : error.substr(eq + 3));
}

// The parameters in force, in one line at start.

// A list entry's field: a string.
std::string entryString(const ros::NodeHandle& p, const std::string& list, std::size_t i, XmlRpc::XmlRpcValue& e,
                        const char* field, bool required)
{
  const std::string where = list + "[" + std::to_string(i) + "]";
  if (!e.hasMember(field))
  {
    if (required)
      badParam(p, list, where + ": no '" + field + "'");
    return "";
  }
  if (e[field].getType() != XmlRpc::XmlRpcValue::TypeString)
    badParam(p, list, where + ": '" + field + "' must be a string");
  return static_cast<std::string>(e[field]);
}

// A list entry's field: a number (an integer is taken too, as YAML writes 1 for 1.0).
double entryNumber(const ros::NodeHandle& p, const std::string& list, std::size_t i, XmlRpc::XmlRpcValue& e,
                   const char* field)
{
  const std::string where = list + "[" + std::to_string(i) + "]";
  if (!e.hasMember(field))
    badParam(p, list, where + ": no '" + field + "'");
  XmlRpc::XmlRpcValue& v = e[field];
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt)
    return static_cast<int>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble)
    return static_cast<double>(v);
  badParam(p, list, where + ": '" + field + "' must be a number");
}

// ~topics or ~locks: a list of structs (twist_mux's format), or nothing.
bool readList(const ros::NodeHandle& p, const std::string& list, XmlRpc::XmlRpcValue* v)
{
  if (!p.hasParam(list))
    return false;
  p.getParam(list, *v);
  if (v->getType() != XmlRpc::XmlRpcValue::TypeArray)
    badParam(p, list, "must be a list of entries (twist_mux's format: name, topic, timeout, priority)");
  for (int i = 0; i < v->size(); ++i)
    if ((*v)[i].getType() != XmlRpc::XmlRpcValue::TypeStruct)
      badParam(p, list, list + "[" + std::to_string(i) + "] must be a map (name, topic, timeout, priority)");
  return true;
}

// The fields sources and locks share: name, topic, timeout and a whole priority.
template <typename Entry>
Entry readEntry(const ros::NodeHandle& p, const std::string& list, int i, XmlRpc::XmlRpcValue& e)
{
  const std::size_t k = static_cast<std::size_t>(i);
  Entry out;
  out.name = entryString(p, list, k, e, "name", true);
  out.topic = entryString(p, list, k, e, "topic", true);
  out.timeout = entryNumber(p, list, k, e, "timeout");
  const double priority = entryNumber(p, list, k, e, "priority");
  if (priority != std::floor(priority))
  {
    std::ostringstream s;
    s << list << "[" << i << "]: priority " << priority << " must be a whole number in 0..255";
    badParam(p, list, s.str());
  }
  out.priority = std::fabs(priority) < 1e6 ? static_cast<int>(priority) : 1000000;  // the range check names it
  return out;
}

// The command sources and locks, in twist_mux's own format.
teleop::MuxConfig readMux(const ros::NodeHandle& p, const TeleopBridgeParams& r, bool* configured)
{
  teleop::MuxConfig c;
  XmlRpc::XmlRpcValue topics, locks;
  *configured = readList(p, "topics", &topics);
  for (int i = 0; *configured && i < topics.size(); ++i)
  {
    teleop::MuxSource s = readEntry<teleop::MuxSource>(p, "topics", i, topics[i]);
    s.joint_topic = entryString(p, "topics", static_cast<std::size_t>(i), topics[i], "joint_topic", false);
    s.gripper_topic = entryString(p, "topics", static_cast<std::size_t>(i), topics[i], "gripper_topic", false);
    c.sources.push_back(s);
  }
  if (!*configured)
  {
    // Without ~topics, one source as before: cmd_vel and its joint and gripper topics.
    teleop::MuxSource s;
    s.name = "cmd_vel";
    s.topic = "cmd_vel";
    s.timeout = r.drive.cmd_timeout;
    s.joint_topic = "joint_velocity_cmd";
    s.gripper_topic = "gripper_cmd";
    c.sources.push_back(s);
  }
  if (readList(p, "locks", &locks))
  {
    for (int i = 0; i < locks.size(); ++i)
      c.locks.push_back(readEntry<teleop::MuxLock>(p, "locks", i, locks[i]));
  }
  const std::string error = teleop::validate(c);
  if (!error.empty())
    badParam(p, error.compare(0, 5, "locks") == 0 ? "locks" : "topics", error);
  return c;
}

// The tracks in telemetry: device ids, and their travel per position count.
void readTrackParams(const ros::NodeHandle& p, TeleopBridgeParams* r)
{
  teleop::TrackConfig& t = r->tracks;
  int right = t.right_id, left = t.left_id;
  readParam(p, "right_track_id", &right, "an integer (device id)");
  readParam(p, "left_track_id", &left, "an integer (device id)");
  requireRange(p, "right_track_id", right, 0, 255, false, "");
  requireRange(p, "left_track_id", left, 0, 255, false, "");
  t.right_id = static_cast<std::uint8_t>(right);
  t.left_id = static_cast<std::uint8_t>(left);
  readParam(p, "sprocket_radius", &t.sprocket_radius, "a number (m)");
  readParam(p, "track_travel_per_count", &t.travel_per_count, "a number (m per count)");
  requireRange(p, "sprocket_radius", t.sprocket_radius, 0, 10, true, "m");
  requireRange(p, "track_travel_per_count", t.travel_per_count, 0, 1, true, "m");
  t.linear_scale = r->drive.scaling.linear_scale;
  requireValid(p, teleop::validate(t));
}

// ${ROS_HOME}/e_stop/<this bridge's node name, '/' as '_'>.latch: a bridge of another
// name (the link test runs two side by side) has a file of its own.
std::string defaultLatchFile(const ros::NodeHandle& p)
{
  const char* home = std::getenv("ROS_HOME");
  const char* user = std::getenv("HOME");
  const std::string ros_home = home && *home ? std::string(home) : std::string(user ? user : "") + "/.ros";
  std::string name = p.getNamespace();
  while (!name.empty() && name[0] == '/')
    name.erase(0, 1);
  std::replace(name.begin(), name.end(), '/', '_');
  return ros_home + "/e_stop/" + (name.empty() ? std::string("teleop_bridge") : name) + ".latch";
}

// The stop rules: the heartbeat, the link, the joints' position readings, and the
// command sources.
void readSafetyParams(const ros::NodeHandle& p, TeleopBridgeParams* r)
{
  readParam(p, "e_stop_heartbeat_timeout", &r->e_stop_heartbeat_timeout, "a number (s, 0 = off)");
  requireRange(p, "e_stop_heartbeat_timeout", r->e_stop_heartbeat_timeout, 0, 3600, false, "s");
  r->e_stop_latch_file = defaultLatchFile(p);
  readParam(p, "e_stop_latch_file", &r->e_stop_latch_file, "a string (path)");
  if (r->e_stop_latch_file.empty())
    badParam(p, "e_stop_latch_file", "must name a file");
  readParam(p, "stop_on_link_down", &r->stop_on_link_down, "a boolean");
  r->arm.position_timeout = r->link_timeout;
  readParam(p, "joint_position_timeout", &r->arm.position_timeout, "a number (s)");
  requireRange(p, "joint_position_timeout", r->arm.position_timeout, 0, 3600, true, "s");
  readParam(p, "flipper_speed", &r->arm.flipper_speed, "a number (rad/s)");
  requireRange(p, "flipper_speed", r->arm.flipper_speed, 0, 100, true, "rad/s");
  r->mux = readMux(p, *r, &r->mux_configured);
  readParam(p, "collision_checking", &r->collision_checking, "a boolean");
  r->workspace_file = ros::package::getPath("servosila_engineer") + "/config/workspace_open.yaml";
  readParam(p, "workspace", &r->workspace_file, "a string (path to a workspace YAML file)");
  readParam(p, "collision_slowdown_distance", &r->collision.slowdown_distance, "a number (m)");
  readParam(p, "collision_stop_distance", &r->collision.stop_distance, "a number (m)");
  requireValid(p, kinematics::validate(r->collision));
}

}  // namespace

void logTeleopBridgeStartup(const TeleopBridgeParams& p, const transport::Endpoint& robot)
{
  const auto& s = p.drive.scaling;
  const auto& m = p.drive.mapping;
  ROS_INFO_STREAM(std::setprecision(10) << "teleop_bridge: robot " << robot.toString() << " from local port "
                                        << p.local_port << ", rate " << p.rate << " Hz, cmd_timeout "
                                        << p.drive.cmd_timeout << " s, link_timeout " << p.link_timeout
                                        << " s, linear_scale " << s.linear_scale << " /(m/s), angular_scale "
                                        << s.angular_scale << " /(rad/s), min_linear " << s.min_linear
                                        << " m/s, min_angular " << s.min_angular << " rad/s, AXIS[" << m.axis_linear
                                        << "] = " << (m.invert_linear ? "-" : "+") << "v, AXIS[" << m.axis_angular
                                        << "] = " << (m.invert_angular ? "-" : "+") << "w, frame types control "
                                        << static_cast<int>(m.frame_type) << " telemetry " << p.telemetry_frame_type
                                        << ", joint_timeout " << p.arm.cmd_timeout << " s, cmd_vel over "
                                        << (p.cmd_vel_transport == "udp" ? "UDPROS (TCP fallback)" : "TCP"));
  std::ostringstream o;
  o << "teleop_bridge: sources" << (p.mux_configured ? " (~topics)" : " (no ~topics: cmd_vel alone)") << ":";
  for (const auto& src : p.mux.sources)
    o << " " << src.name << " [" << src.topic << (src.joint_topic.empty() ? "" : ", " + src.joint_topic)
      << (src.gripper_topic.empty() ? "" : ", " + src.gripper_topic) << "] priority " << src.priority << " timeout "
      << src.timeout << " s;";
  for (const auto& l : p.mux.locks)
    o << " lock " << l.name << " [" << l.topic << "] priority " << l.priority << " timeout " << l.timeout << " s;";
  o << " e_stop_heartbeat_timeout " << p.e_stop_heartbeat_timeout << " s"
    << (p.e_stop_heartbeat_timeout > 0 ? "" : " (off)") << ", e_stop_latch_file " << p.e_stop_latch_file
    << ", stop_on_link_down " << (p.stop_on_link_down ? "true" : "false") << ", joint_position_timeout "
    << p.arm.position_timeout << " s, flipper_speed " << p.arm.flipper_speed << " rad/s, collision_checking "
    << (p.collision_checking ? "true" : "false") << " (workspace " << p.workspace_file << ", slowdown "
    << p.collision.slowdown_distance << " m, stop " << p.collision.stop_distance << " m)";
  ROS_INFO_STREAM(o.str());
}

TeleopBridgeParams readTeleopBridgeParams(const ros::NodeHandle& p)
{
  TeleopBridgeParams r;
  auto& s = r.drive.scaling;
  auto& m = r.drive.mapping;
  int control_frame_type = m.frame_type;
  readParam(p, "robot_address", &r.robot_address, "a string (IPv4 address or host name)");
  readParam(p, "robot_port", &r.robot_port, "an integer");
  readParam(p, "local_port", &r.local_port, "an integer");
  readParam(p, "rate", &r.rate, "a number (Hz)");
  readParam(p, "cmd_timeout", &r.drive.cmd_timeout, "a number (s)");
  readParam(p, "link_timeout", &r.link_timeout, "a number (s)");
  readParam(p, "linear_scale", &s.linear_scale, "a number (API units per m/s)");
  readParam(p, "angular_scale", &s.angular_scale, "a number (API units per rad/s)");
  readParam(p, "min_linear", &s.min_linear, "a number (m/s)");
  readParam(p, "min_angular", &s.min_angular, "a number (rad/s)");
  readParam(p, "axis_linear", &m.axis_linear, "an integer");
  readParam(p, "axis_angular", &m.axis_angular, "an integer");
  readParam(p, "invert_linear", &m.invert_linear, "a boolean");
  readParam(p, "invert_angular", &m.invert_angular, "a boolean");
  readParam(p, "control_frame_type", &control_frame_type, "an integer");
  readParam(p, "telemetry_frame_type", &r.telemetry_frame_type, "an integer");
  readParam(p, "odom_frame", &r.odom_frame, "a string");
  readParam(p, "base_frame", &r.base_frame, "a string");
  readParam(p, "publish_tf", &r.publish_tf, "a boolean");
  readParam(p, "cmd_vel_transport", &r.cmd_vel_transport, "a string (udp or tcp)");
  if (r.cmd_vel_transport != "udp" && r.cmd_vel_transport != "tcp")
    badParam(p, "cmd_vel_transport", "'" + r.cmd_vel_transport + "' is neither udp (UDPROS, TCP fallback) nor tcp");

  requireRange(p, "robot_port", r.robot_port, 1, 65535, false, "");
  requireRange(p, "local_port", r.local_port, 1, 65535, false, "");
  requireRange(p, "rate", r.rate, 0, 100, true, "Hz");
  requireRange(p, "link_timeout", r.link_timeout, 0, 3600, true, "s");
  // The scaling and the axes are checked by the core's own (tested) validate().
  requireValid(p, teleop::validate(r.drive));  // cmd_timeout, the scaling, the axes
  requireRange(p, "control_frame_type", control_frame_type, 0, 255, false, "");
  requireRange(p, "telemetry_frame_type", r.telemetry_frame_type, 0, 255, false, "");
  if (r.robot_address.empty())
  {
    badParam(p, "robot_address", "must not be empty");
  }
  if (r.odom_frame.empty() || r.base_frame.empty() || r.odom_frame == r.base_frame)
  {
    badParam(p, "base_frame", "~odom_frame and ~base_frame must be non-empty and different");
  }
  m.frame_type = static_cast<std::uint8_t>(control_frame_type);

  // The joints: ~joint_timeout, and ~joints/<name>/... over the lab's defaults.
  readParam(p, "joint_timeout", &r.arm.cmd_timeout, "a number (s)");
  for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
  {
    const std::string base = std::string("joints/") + teleop::jointName(static_cast<teleop::Joint>(i)) + "/";
    teleop::JointConfig& j = r.arm.joints[i];
    readParam(p, base + "count_min", &j.range.count_min, "a number (encoder counts)");
    readParam(p, base + "count_max", &j.range.count_max, "a number (encoder counts)");
    readParam(p, base + "deg_at_min", &j.range.deg_at_min, "a number (degrees at count_min)");
    readParam(p, base + "deg_at_max", &j.range.deg_at_max, "a number (degrees at count_max)");
    readParam(p, base + "units_per_rad_s", &j.units_per_rad_s, "a number (axis units per rad/s)");
    readParam(p, base + "invert", &j.invert, "a boolean");
    readParam(p, base + "margin_deg", &j.margin_deg, "a number (degrees)");
  }
  const std::string arm_error = teleop::validate(r.arm);
  if (!arm_error.empty())
  {
    badParam(p, "joints", arm_error);
  }
  readTrackParams(p, &r);
  readSafetyParams(p, &r);
  return r;
}

}  // namespace servosila_engineer
