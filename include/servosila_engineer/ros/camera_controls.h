// The dynamic_reconfigure protocol for a device's V4L2 controls, built at runtime
// from what the device reports (VIDIOC_QUERY_EXT_CTRL), so rqt_reconfigure and
// `rosrun dynamic_reconfigure dynparam set <node> brightness 100` show and change
// exactly the controls this camera has. The device access itself is behind two
// callbacks (the camera driver serialises it with reconnects).
//
// Topics and service in the driver's private namespace, as dynamic_reconfigure's
// own server has them: ~parameter_descriptions, ~parameter_updates (latched) and
// ~set_parameters (dynamic_reconfigure/Reconfigure).
#pragma once

#include <ros/ros.h>

#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <dynamic_reconfigure/Config.h>
#include <dynamic_reconfigure/ConfigDescription.h>
#include <dynamic_reconfigure/Reconfigure.h>

#include "servosila_engineer/camera/v4l2_capture.h"

namespace servosila_engineer
{
/// The ROS-free half: description and config messages from a control list.
dynamic_reconfigure::ConfigDescription describeControls(const std::vector<camera::ControlInfo>& controls);
dynamic_reconfigure::Config controlValues(const std::vector<camera::ControlInfo>& controls);

class CameraControlServer
{
public:
  /// Sets one control; "" on success, else why (the value is then not applied).
  using SetFn = std::function<std::string(const std::string& name, std::int64_t value)>;
  /// The device's controls now (empty while it is not open).
  using QueryFn = std::function<std::vector<camera::ControlInfo>()>;

  CameraControlServer(const ros::NodeHandle& private_nh, SetFn set, QueryFn query);

  /// Publishes the description and values of a (re)opened device.
  void refresh();

private:
  bool onSet(dynamic_reconfigure::Reconfigure::Request& req, dynamic_reconfigure::Reconfigure::Response& res);

  ros::NodeHandle nh_;
  SetFn set_;
  QueryFn query_;
  std::mutex mutex_;
  ros::Publisher descriptions_, updates_;
  ros::ServiceServer service_;
};

}  // namespace servosila_engineer
