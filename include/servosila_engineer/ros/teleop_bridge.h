// ROS adapter of the teleop bridge: cmd_vel, joint_velocity_cmd, gripper_cmd and
// headlight -> control packets over UDP (teleop/arm_controller.h's rule merges them),
// the e-stop (topic e_stop, services ~e_stop and ~release, latched e_stop_state),
// telemetry -> telemetry / joint_states (radians), dead-reckoned odom, diagnostics. All protocol and
// command logic lives in the ROS-free cores (protocol/, teleop/, transport/); this
// class only reads parameters, moves messages and owns the threads:
//  - a sender thread that sends at ~rate and applies the watchdog (not a ros::Timer,
//    so a busy callback queue cannot delay the stop),
//  - a receiver thread blocked in poll() on the socket,
//  - cmd_vel callbacks, which send the new command at once.
#pragma once

#include <ros/ros.h>

#include <array>
#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/Twist.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int8.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>

#include "servosila_engineer/teleop/arm_controller.h"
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
  teleop::ArmConfig arm = teleop::defaultArmConfig();
  double sprocket_radius = 0.1;           // m: the tracks' wheel angle = travel / radius
  double track_travel_per_count = 0.001;  // m of track per position count (mock_robot: mm)
};

class TeleopBridge
{
public:
  TeleopBridge(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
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
  // The steps of start(), in order.
  void openSocket();
  void advertise();
  void startDiagnostics();
  void subscribe();
  void cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg);
  void jointCommandCallback(const sensor_msgs::JointState::ConstPtr& msg);
  void gripperCallback(const std_msgs::Int8::ConstPtr& msg);
  void headlightCallback(const std_msgs::Bool::ConstPtr& msg);
  void eStopCallback(const std_msgs::Bool::ConstPtr& msg);
  bool eStopService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool releaseService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  /// Engages or releases the e-stop (caller does not hold mutex_); why is logged.
  void setEStop(bool engage, const std::string& why);
  /// Sends at once if the packet to send changed; caller holds mutex_.
  void sendIfChangedLocked(double now);
  /// The packet that goes out now; caller holds mutex_.
  protocol::ControlPacket packetLocked() const;
  void sendLoop();
  void receiveLoop();
  /// Sends the controller's current packet; caller holds mutex_.
  void sendLocked(double now, bool publish);
  void handleDatagram(const std::uint8_t* data, std::size_t len, const transport::Endpoint& from);
  /// Tracks the joints and tracks from one telemetry packet; caller holds mutex_.
  sensor_msgs::JointState jointStatesLocked(const protocol::TelemetryPacket& tel, double now);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, private_nh_;
  TeleopBridgeParams params_;
  transport::Endpoint robot_;
  transport::UdpSocket socket_;

  std::mutex mutex_;  // guards controller_, arm_, odometry_, next_send_, last_sent_, last_error_, tracks_, sends
  std::condition_variable wake_;
  std::unique_ptr<teleop::DriveController> controller_;
  std::unique_ptr<teleop::ArmController> arm_;
  struct TrackState  // a track's wheel angle from its travel (position counts wrap at 2^32)
  {
    bool have = false;
    std::uint32_t last = 0;
    double travel = 0.0;  // m since the first telemetry
  };
  TrackState left_track_, right_track_;
  bool have_last_joints_ = false;
  std::uint64_t last_tick_ = 0;
  std::array<double, teleop::kNumJoints> last_joint_rad_{};
  teleop::DeadReckoning odometry_;
  double next_send_ = 0.0;
  protocol::ControlPacket last_sent_;  // the last packet that went out
  std::string last_error_;

  std::atomic<bool> running_{false};
  std::atomic<bool> started_{false};
  std::atomic<double> last_telemetry_{-1.0};  // steady seconds, < 0: never
  double start_time_ = 0.0;
  std::atomic<std::uint64_t> packets_sent_{0}, telemetry_received_{0}, malformed_{0}, rejected_{0};
  std::atomic<std::uint64_t> nonfinite_commands_{0}, refused_joint_commands_{0}, ignored_in_estop_{0};
  std::atomic<std::uint64_t> watchdog_stops_{0};

  std::thread sender_, receiver_;
  ros::Subscriber cmd_vel_sub_, joint_cmd_sub_, gripper_sub_, headlight_sub_, e_stop_sub_;
  ros::ServiceServer e_stop_srv_, release_srv_;
  ros::Publisher telemetry_pub_, joint_state_pub_, odom_pub_, e_stop_state_pub_, headlight_state_pub_;
  bool published_light_ = false, have_published_light_ = false;  // guarded by mutex_
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
};

}  // namespace servosila_engineer
