// ROS adapter of the teleop bridge: cmd_vel -> control packets over UDP, telemetry
// -> telemetry / joint_states, dead-reckoned odom, diagnostics. All protocol and
// command logic lives in the ROS-free cores (protocol/, teleop/, transport/); this
// class only reads parameters, moves messages and owns the threads:
//  - a sender thread that sends at ~rate and applies the watchdog (not a ros::Timer,
//    so a busy callback queue cannot delay the stop),
//  - a receiver thread blocked in poll() on the socket,
//  - cmd_vel callbacks, which send the new command at once.
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/Twist.h>
#include <tf2_ros/transform_broadcaster.h>

#include "servosila_engineer/teleop/drive_controller.h"
#include "servosila_engineer/transport/udp_socket.h"

namespace servosila_engineer
{
struct TeleopBridgeParams
{
  std::string robot_address = "10.42.0.1";
  int robot_port = 10000;
  int local_port = 10001;
  double rate = 5.0;          // Hz
  double link_timeout = 2.5;  // s
  int telemetry_frame_type = protocol::kDefaultTelemetryFrameType;
  std::string odom_frame = "odom";
  std::string base_frame = "base_link";
  bool publish_tf = true;
  std::string cmd_vel_transport = "udp";  // udp: UDPROS first, TCP fallback; tcp: TCP only
  teleop::DriveConfig drive;
  struct Calibration
  {
    double offset = 0.0;  // counts at the joint's zero
    double scale = 1.0;   // joint units (rad) per count
  };
  std::map<std::string, Calibration> calibration;  // by joint name
};

class TeleopBridge
{
public:
  TeleopBridge(ros::NodeHandle nh, ros::NodeHandle private_nh);
  ~TeleopBridge();
  TeleopBridge(const TeleopBridge&) = delete;
  TeleopBridge& operator=(const TeleopBridge&) = delete;

  /// Reads and validates the parameters, opens the socket, starts the threads.
  /// Throws std::runtime_error naming the offending parameter.
  void start();

  /// Stops the threads, sends kShutdownStopPackets zero-speed packets and closes
  /// the socket. Idempotent; the destructor calls it.
  void stop();

  static constexpr int kShutdownStopPackets = 3;

private:
  TeleopBridgeParams readParams() const;
  void cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg);
  void sendLoop();
  void receiveLoop();
  /// Sends the controller's current packet; caller holds mutex_.
  void sendLocked(double now, bool publish);
  void handleDatagram(const std::uint8_t* data, std::size_t len, const transport::Endpoint& from);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, private_nh_;
  TeleopBridgeParams params_;
  transport::Endpoint robot_;
  transport::UdpSocket socket_;

  std::mutex mutex_;  // guards controller_, odometry_, next_send_, last_sent_, last_error_, sends
  std::condition_variable wake_;
  std::unique_ptr<teleop::DriveController> controller_;
  teleop::DeadReckoning odometry_;
  double next_send_ = 0.0;
  protocol::ControlPacket last_sent_;  // the last packet that went out
  std::string last_error_;

  std::atomic<bool> running_{false};
  std::atomic<bool> started_{false};
  std::atomic<double> last_telemetry_{-1.0};  // steady seconds, < 0: never
  double start_time_ = 0.0;
  std::atomic<std::uint64_t> packets_sent_{0}, telemetry_received_{0}, malformed_{0}, rejected_{0};
  std::atomic<std::uint64_t> nonfinite_commands_{0};

  std::thread sender_, receiver_;
  ros::Subscriber cmd_vel_sub_;
  ros::Publisher telemetry_pub_, joint_state_pub_, odom_pub_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
};

}  // namespace servosila_engineer
