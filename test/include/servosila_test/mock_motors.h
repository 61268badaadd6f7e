// What mock_robot's motors did (its --record-motors CSV: wall time, then speed and
// encoder counts of device ids 1..10 every 20 ms), the arm's angles from the counts
// with config/teleop.yaml's calibration as the bridge's parameters hold it, and the
// tool's pose by KDL on the URDF: the grasp rostests judge the arm by these, not by
// what grasp_executor says.
#pragma once

#include <ros/ros.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl_parser/kdl_parser.hpp>

namespace servosila_test
{
constexpr const char* kArmJoints[4] = {"waist", "shoulder", "elbow", "neck"};
constexpr int kArmDevice[4] = {7, 6, 4, 5};  // the lab's device ids
constexpr int kGripperDevice = 2;

struct MotorRow
{
  double t = 0.0;
  int speed[11] = {};
  double position[11] = {};
  bool armStill() const
  {
    for (int d : kArmDevice)
      if (speed[d] != 0)
        return false;
    return true;
  }
};

inline std::vector<MotorRow> readMotorCsv(const std::string& path)
{
  std::vector<MotorRow> rows;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line))
  {
    std::stringstream s(line);
    MotorRow r;
    char comma = 0;
    if (!(s >> r.t))
      continue;
    bool ok = true;
    for (int id = 1; id <= 10 && ok; ++id)
      ok = static_cast<bool>(s >> comma >> r.speed[id] >> comma >> r.position[id]);
    if (ok)
      rows.push_back(r);
  }
  return rows;
}

/// The first row after t0 in which the gripper, having opened, closes: the arm at the grasp.
inline const MotorRow* graspRow(const std::vector<MotorRow>& rows, double t0)
{
  bool opened = false;
  for (const MotorRow& r : rows)
  {
    if (r.t < t0)
      continue;
    opened = opened || r.speed[kGripperDevice] > 0;
    if (opened && r.speed[kGripperDevice] < 0)
      return &r;
  }
  return nullptr;
}

class ArmModel
{
public:
  /// "" or what is missing: the bridge's joint calibration parameters, robot_description.
  std::string load(const ros::NodeHandle& nh, const std::string& bridge)
  {
    for (int j = 0; j < 4; ++j)
    {
      const std::string b = bridge + "/joints/" + kArmJoints[j] + "/";
      Cal& c = cal_[j];
      if (!(nh.getParam(b + "count_min", c.count_min) && nh.getParam(b + "count_max", c.count_max) &&
            nh.getParam(b + "deg_at_min", c.deg_at_min) && nh.getParam(b + "deg_at_max", c.deg_at_max)))
        return "no calibration under " + b;
    }
    std::string urdf;
    if (!nh.getParam("robot_description", urdf))
      return "no robot_description";
    KDL::Tree tree;
    if (!kdl_parser::treeFromString(urdf, tree) || !tree.getChain("base_link", "gripper_tool_frame", chain_) ||
        chain_.getNrOfJoints() != 4)
      return "no 4-joint chain base_link -> gripper_tool_frame in robot_description";
    return std::string();
  }

  KDL::JntArray angles(const MotorRow& r) const
  {
    KDL::JntArray q(4);
    for (int j = 0; j < 4; ++j)
      q(static_cast<unsigned>(j)) = cal_[j].rad(r.position[kArmDevice[j]]);
    return q;
  }

  KDL::Frame tool(const MotorRow& r) const
  {
    KDL::ChainFkSolverPos_recursive fk(chain_);
    KDL::Frame f;
    fk.JntToCart(angles(r), f);
    return f;
  }

  /// The approach pitch: the elevation of the tool's x axis.
  static double pitch(const KDL::Frame& f) { return std::asin(std::max(-1.0, std::min(1.0, f.M.UnitX().z()))); }

private:
  struct Cal
  {
    double count_min = 0, count_max = 1, deg_at_min = 0, deg_at_max = 1;
    double rad(double counts) const
    {
      return (deg_at_min + (counts - count_min) / (count_max - count_min) * (deg_at_max - deg_at_min)) * M_PI / 180.0;
    }
  };
  Cal cal_[4];
  KDL::Chain chain_;
};

}  // namespace servosila_test
