// ROS adapter of the teleop bridge: the command sources (~topics, twist_mux's format:
// each a Twist topic with optional joint_velocity_cmd and gripper topics; one
// cmd_vel source without it), the locks (~locks) and headlight -> control packets over
// UDP (teleop/command_mux.h picks the owner, teleop/arm_controller.h's rule merges
// drive and arm), the latched e-stop (true on e_stop or ~e_stop engages, only
// ~release releases; teleop/safety.h), telemetry -> telemetry / joint_states
// (radians), dead-reckoned odom, active_source, diagnostics. All protocol and command
// logic lives in the ROS-free cores (protocol/, teleop/, transport/); this class only
// reads parameters, moves messages and owns the threads:
//  - a sender thread that sends at ~rate and applies the watchdog (not a ros::Timer,
//    so a busy callback queue cannot delay the stop),
//  - a receiver thread blocked in poll() on the socket,
//  - cmd_vel callbacks, which send the new command at once.
#pragma once

#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <array>
#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/Twist.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int8.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>

#include "servosila_engineer/kinematics/collision_guard.h"
#include "servosila_engineer/ros/diagnostics_timer.h"
#include "servosila_engineer/teleop/arm_controller.h"
#include "servosila_engineer/teleop/command_mux.h"
#include "servosila_engineer/teleop/drive_controller.h"
#include "servosila_engineer/teleop/estop_latch_file.h"
#include "servosila_engineer/teleop/robot_state.h"
#include "servosila_engineer/teleop/safety.h"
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
  std::string base_frame = "base_footprint";  // REP 120: odom -> base_footprint
  bool publish_tf = true;
  std::string cmd_vel_transport = "udp";  // udp: UDPROS first, TCP fallback; tcp: TCP only
  teleop::DriveConfig drive;
  teleop::ArmConfig arm = teleop::defaultArmConfig();
  teleop::TrackConfig tracks;             // device ids, sprocket radius, travel per count
  teleop::MuxConfig mux;                  // ~topics and ~locks (one cmd_vel source without)
  bool mux_configured = false;            // ~topics was given
  double e_stop_heartbeat_timeout = 0.0;  // s, 0 = off
  std::string e_stop_latch_file;          // the latched state on disk (teleop/estop_latch_file.h)
  bool stop_on_link_down = true;
  // Issue 30: every joint command checked against the collision model (the URDF's
  // <collision> bodies and the workspace file), docs/collision.md.
  bool collision_checking = true;
  std::string workspace_file;         // config/workspace.yaml by default
  kinematics::GuardConfig collision;  // ~collision_slowdown_distance, ~collision_stop_distance
};

/// Reads and checks the bridge's private parameters (src/ros/teleop_bridge_params.cpp).
/// Throws std::runtime_error naming the offending parameter (or list entry).
TeleopBridgeParams readTeleopBridgeParams(const ros::NodeHandle& private_nh);
/// The parameters in force, logged at start.
void logTeleopBridgeStartup(const TeleopBridgeParams& params, const transport::Endpoint& robot);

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
  void subscribeSources(const ros::TransportHints& hints);
  using TriggerEvent = ros::ServiceEvent<std_srvs::Trigger::Request, std_srvs::Trigger::Response>;
  void twistCallback(std::size_t source, const geometry_msgs::Twist::ConstPtr& msg);
  void jointCommandCallback(std::size_t source, const sensor_msgs::JointState::ConstPtr& msg);
  void gripperCallback(std::size_t source, const std_msgs::Int8::ConstPtr& msg);
  void lockCallback(std::size_t lock, const std_msgs::Bool::ConstPtr& msg);
  void headlightCallback(const std_msgs::Bool::ConstPtr& msg);
  void eStopCallback(const ros::MessageEvent<std_msgs::Bool const>& event);
  bool eStopService(TriggerEvent& event);
  bool releaseService(TriggerEvent& event);
  /// May a command of this source act now (not e-stopped, the link up, the source
  /// owns the robot and is not held since a release)? stop: the command is all zero.
  /// Counts and notes why not. Caller holds mutex_.
  bool admitLocked(std::size_t source, teleop::Channel channel, double now, const char* what, bool stop);
  /// Follows a change of owner (a new one, a timeout, a lock): every pending command
  /// is dropped and active_source published. Caller holds mutex_.
  void updateOwnerLocked(double now);
  /// Engages the e-stop (caller holds mutex_); returns true if it was released.
  bool engageLocked(const std::string& why, double now);
  void engage(const std::string& why);
  /// The e-stop's state goes to the parameter server (it survives a restart), from a
  /// 0.1 s timer on slow_queue_: never from the send path or the command callbacks,
  /// which must not wait on the master.
  void persistEStop();
  void restoreEStop();
  /// The collision model from robot_description (or the package's URDF) and
  /// ~workspace, put between every joint command and the packet (~collision_checking).
  void startCollisionGuard();
  void writeLatchLocked(bool engaged, const std::string& reason);
  /// Warns once per topic whose publishers carry the wrong type (from the master).
  void checkTopicTypes();
  /// Sends at once if the packet to send changed; caller holds mutex_.
  void sendIfChangedLocked(double now);
  /// The link and heartbeat rules at now (sender thread); caller holds mutex_.
  void applyStopRulesLocked(double now);
  /// The packet that goes out now; caller holds mutex_.
  protocol::ControlPacket packetLocked(double now) const;
  void sendLoop();
  /// When the sender must look again: the schedule, a watchdog, a timeout. Caller holds mutex_.
  double nextWakeLocked(double now) const;
  void receiveLoop();
  /// Sends the controller's current packet; caller holds mutex_.
  void sendLocked(double now, bool publish);
  void handleDatagram(const std::uint8_t* data, std::size_t len, const transport::Endpoint& from);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void diagnoseSafety(diagnostic_updater::DiagnosticStatusWrapper& status, double now);

  ros::NodeHandle nh_, private_nh_;
  TeleopBridgeParams params_;
  transport::Endpoint robot_;
  transport::UdpSocket socket_;

  std::mutex mutex_;  // guards the cores (controller_, arm_, mux_, estop_, link_), owner_, odometry_,
                      // schedule_, joint_states_, last_sent_, last_error_, the tracks, the counters below, sends
  std::condition_variable wake_;
  std::unique_ptr<teleop::DriveController> controller_;
  std::unique_ptr<teleop::ArmController> arm_;
  std::shared_ptr<const kinematics::CollisionGuard> collision_guard_;  ///< null: ~collision_checking false
  std::unique_ptr<teleop::CommandMux> mux_;
  std::unique_ptr<teleop::EStopLatch> estop_;
  std::unique_ptr<teleop::LinkMonitor> link_;
  int owner_ = -1;                          // mux_'s owner as last followed
  teleop::TelemetryOrder telemetry_order_;  // under mutex_
  std::unique_ptr<teleop::EStopLatchFile> latch_file_;
  std::string latch_file_error_;                // the last write that failed ("" while they succeed); under mutex_
  std::atomic<bool> persisted_engaged_{false};  // what the parameter server says (timer thread, stop())
  std::string refused_release_from_;            // the last node whose false on e_stop was refused
  std::uint64_t refused_link_ = 0;              // commands refused: link not up
  std::uint64_t link_stops_ = 0;                // times the link went down while up
  std::vector<std::string> type_errors_;        // wrong-type topics seen (timer thread)
  std::unique_ptr<teleop::JointStateTracker> joint_states_;
  std::unique_ptr<teleop::SendSchedule> schedule_;
  teleop::DeadReckoning odometry_;
  protocol::ControlPacket last_sent_;  // the last packet that went out
  std::string last_error_;

  std::atomic<bool> running_{false};
  std::atomic<bool> started_{false};
  double start_time_ = 0.0;
  std::atomic<std::uint64_t> packets_sent_{0}, telemetry_received_{0}, malformed_{0}, rejected_{0};
  std::atomic<std::uint64_t> nonfinite_commands_{0}, refused_joint_commands_{0}, ignored_in_estop_{0};
  std::atomic<std::uint64_t> watchdog_stops_{0};

  std::thread sender_, receiver_;
  std::vector<ros::Subscriber> source_subs_;  // the sources' and locks' topics
  ros::Subscriber headlight_sub_, e_stop_sub_;
  ros::ServiceServer e_stop_srv_, release_srv_;
  ros::Publisher telemetry_pub_, joint_state_pub_, odom_pub_, e_stop_state_pub_, headlight_state_pub_;
  ros::Publisher active_source_pub_;
  ros::CallbackQueue slow_queue_;  // the master's calls (persistEStop, checkTopicTypes)
  std::unique_ptr<ros::AsyncSpinner> slow_spinner_;
  ros::WallTimer type_timer_, persist_timer_;
  bool published_light_ = false, have_published_light_ = false;  // guarded by mutex_
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  DiagnosticsTimer diagnostics_timer_;  // one forced update per report
};

}  // namespace servosila_engineer
