// grasp_executor (issue 22): a grasp pose -> the arm there and back, through the
// bridge's joint_velocity_cmd and gripper_cmd only (so the e-stop, the limits and the
// watchdogs all apply), closed on joint_states.
//  - ~grasp (servosila_engineer/Grasp): plan (ArmIk on the URDF's chain base_frame ->
//    tool_frame), the pre-grasp pose pregrasp_distance back along the approach, the
//    approach, close the gripper, lift, report;
//  - ~grasp_seen (std_srvs/Trigger): the same for the latest grasp_pose;
//  - ~home (Trigger): back to ~observation_posture; ~cancel (Trigger): stop now.
// One job at a time; each runs on the service's own thread (the adapter's callback
// queue has several), the readings and the e-stop come in on the others.
#pragma once

#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "servosila_engineer/Grasp.h"
#include "servosila_engineer/kinematics/arm_kinematics.h"
#include "servosila_engineer/kinematics/grasp_plan.h"
#include "servosila_engineer/kinematics/joint_motion.h"
#include "servosila_engineer/kinematics/path_check.h"

namespace servosila_engineer
{
struct GraspExecutorParams
{
  std::string base_frame = "base_link";
  std::string tool_frame = "gripper_tool_frame";
  std::string source_name = "autonomy";  ///< the bridge's command source these topics are (active_source)
  kinematics::Joints observation_posture = kinematics::Joints(0.0, 1.85, -1.5, 0.15);
  double rate = 20.0;                 ///< Hz, the control loop and its commands
  double limit_margin = 0.0873;       ///< rad inside every joint limit (the bridge stops at 3 degrees)
  double joint_states_timeout = 3.0;  ///< s without a reading: abort
  double move_timeout = 60.0;         ///< s for one move
  double gripper_open_time = 1.5;     ///< s of gripper_cmd +1
  double gripper_close_time = 1.5;    ///< s of gripper_cmd -1
  double grasp_pose_timeout = 2.0;    ///< s: ~grasp_seen takes a grasp_pose no older
  double transform_timeout = 0.5;     ///< s to wait for tf
  kinematics::MotionConfig motion;
  kinematics::GraspPlanConfig plan;
  /// Issue 30: the whole staged path is checked against the collision model
  /// (~clearance, ~workspace; docs/collision.md).
  kinematics::PathCheckConfig path;
  std::string workspace_file;  ///< config/workspace_open.yaml by default
  /// A side grasp refused (reach, limits, collision): the same object from above,
  /// its height from the support surface under it.
  bool alternative_approach = true;
  /// m: where both stagings of a move to the pre-grasp (or home) collide, it may go
  /// through the lower end's tool pose raised by this much.
  double via_height = 0.15;
};

class GraspExecutor
{
public:
  GraspExecutor(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
  ~GraspExecutor();
  GraspExecutor(const GraspExecutor&) = delete;
  GraspExecutor& operator=(const GraspExecutor&) = delete;

  /// Reads the parameters and the robot model; throws std::runtime_error naming what
  /// is wrong (a parameter, robot_description, the chain, its joints).
  void start();
  void stop();

private:
  struct Result
  {
    bool success = false;
    std::string message;
    double position_error = -1.0, angle_error = -1.0, duration = 0.0;
  };
  void readParams();
  void jointStatesCallback(const sensor_msgs::JointState::ConstPtr& msg);
  void eStopCallback(const std_msgs::Bool::ConstPtr& msg);
  void activeSourceCallback(const std_msgs::String::ConstPtr& msg);
  void graspPoseCallback(const geometry_msgs::PoseStamped::ConstPtr& msg);
  bool graspService(Grasp::Request& req, Grasp::Response& res);
  bool graspSeenService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool homeService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool cancelService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);

  /// The whole grasp of a target pose, on the calling thread.
  Result grasp(const geometry_msgs::PoseStamped& target);
  /// grasp()'s target in base_frame (through tf at its stamp when it is in another
  /// frame): "" and *in_base, or why it is refused.
  std::string targetInBase(const geometry_msgs::PoseStamped& target, geometry_msgs::PoseStamped* in_base);
  /// grasp()'s motions: open the gripper, pre-grasp, approach, the errors at the grasp
  /// into *r, close the gripper, lift; "" or why it stopped (the first step that did).
  std::string executePlan(const kinematics::GraspPlan& plan, const std::vector<kinematics::MoveRequest>& moves,
                          Result* r);
  Result home();
  /// Under one lock: refuses (the reason) when a job runs or the robot cannot be
  /// commanded, else marks a job as running from now; "".
  std::string beginJob();
  /// Zero speeds, and the job is over (also when the job threw).
  void endJob();
  struct JobGuard
  {
    explicit JobGuard(GraspExecutor* e) : executor(e) {}
    ~JobGuard() { executor->endJob(); }
    JobGuard(const JobGuard&) = delete;
    JobGuard& operator=(const JobGuard&) = delete;
    GraspExecutor* executor;
  };
  /// Calls tick at ~rate until it finishes or returns a reason to stop, or
  /// abortReason() gives one (then zero speeds and a gripper stop go out); "" or why.
  std::string runLoop(const std::function<std::string(double now, bool* finished)>& tick);
  /// One move; "" or why it stopped ("aborted: e-stop").
  std::string move(const kinematics::Joints& goal, const char* phase, bool neck_first);
  /// Holds still (explicit zero speeds) for seconds, with gripper_cmd = gripper; "" or
  /// why it stopped.
  std::string hold(double seconds, int gripper, const char* phase);
  /// Why the job must stop now, or "" (abortReasonLocked: with mutex_ held).
  std::string abortReason(double now);
  std::string abortReasonLocked(double now) const;
  void command(const kinematics::Joints& v, double now);
  void commandGripper(int direction);
  bool latestReading(kinematics::Joints* q, double* t);
  /// The markers: the target, and the tool's path as the stages will run it.
  void publishMarkers(const kinematics::GraspPlan& plan, const std::vector<Eigen::Vector3d>& tool_path);
  /// Moves (each from the previous goal, from q_now first) as JointMotion stages them,
  /// checked against the collision model; "" or "refused: ..." naming the stage, the
  /// two bodies and where. tool_path: the tool's samples, for the markers.
  std::string checkMoves(const kinematics::Joints& q_now, std::vector<kinematics::MoveRequest>* moves,
                         std::vector<Eigen::Vector3d>* tool_path);
  /// The grasp's plan and its checked moves (markers published); "" or why refused.
  std::string planAndCheck(const Eigen::Isometry3d& target, const kinematics::Joints& q_now,
                           kinematics::GraspPlan* plan, std::vector<kinematics::MoveRequest>* moves);
  /// A side grasp's object (its middle at the target, standing on the support surface
  /// under it, as the thesis's boxes) grasped from above instead: false for a top grasp
  /// or with no support surface under it.
  bool topGraspInstead(const Eigen::Isometry3d& side, Eigen::Isometry3d* top, double* height) const;
  void setPhase(const std::string& phase);
  void finish(const Result& r);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  static double steadyNow();

  ros::NodeHandle nh_, pnh_;
  ros::CallbackQueue queue_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  GraspExecutorParams params_;
  kinematics::ArmChain chain_;
  kinematics::ArmIk ik_;
  std::vector<kinematics::JointLimits> limits_;
  kinematics::CollisionModel collision_;
  std::array<int, 4> collision_arm_{{-1, -1, -1, -1}};  ///< the model's index of waist .. neck
  int collision_flippers_ = -1;                         ///< and of the flippers (-1: none)
  double flippers_ = 0.0;                               ///< rad, from joint_states (0 until read)
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;

  ros::Subscriber joint_sub_, estop_sub_, source_sub_, pose_sub_;
  ros::Publisher cmd_pub_, gripper_pub_, marker_pub_;
  ros::ServiceServer grasp_srv_, seen_srv_, home_srv_, cancel_srv_;
  diagnostic_updater::Updater updater_;
  ros::WallTimer diag_timer_;

  std::mutex mutex_;  // everything below
  kinematics::JointPredictor predictor_{-1.0083};
  double reading_interval_ = 0.0;  ///< s between readings (smoothed)
  bool estop_ = false;
  bool have_estop_ = false, have_source_ = false;
  std::string active_source_;
  // Every e-stop engagement and every ~cancel is counted; a job records the counts when
  // it starts and stops when either changes, so a press released between two control
  // periods still stops it, and a cancel cannot be lost to a job starting.
  unsigned long estop_count_ = 0, cancel_count_ = 0;
  unsigned long job_estop_mark_ = 0, job_cancel_mark_ = 0;
  bool job_active_ = false;
  double job_first_command_ = -1.0;  ///< when the job first commanded a speed; < 0: not yet
  geometry_msgs::PoseStamped latest_pose_;
  double latest_pose_time_ = -1.0;
  std::string phase_ = "idle";
  std::string last_result_;
  kinematics::Joints last_error_ = kinematics::Joints::Zero();
  double job_start_ = 0.0;
  int jobs_ = 0, succeeded_ = 0;

  std::atomic<bool> stopping_{false};
  bool started_ = false;
};

}  // namespace servosila_engineer
