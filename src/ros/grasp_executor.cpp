#include "servosila_engineer/ros/grasp_executor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <ros/package.h>
#include <std_msgs/Int8.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>
#include <visualization_msgs/MarkerArray.h>

namespace servosila_engineer
{
namespace k = kinematics;

namespace
{
const std::vector<std::string> kJoints = {"waist", "shoulder", "elbow", "neck"};

std::string fixed(double v, int digits)
{
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

template <typename T>
void positive(const char* name, T v)
{
  if (!(std::isfinite(static_cast<double>(v)) && v > 0))
    throw std::runtime_error(std::string("grasp_executor: ~") + name + " = " + std::to_string(v) + ": must be > 0");
}

/// "" if a grasp target's numbers are all finite and its orientation a unit quaternion,
/// else why it is refused.
std::string targetRefusal(const geometry_msgs::Pose& tp)
{
  const double nums[7] = {tp.position.x,    tp.position.y,    tp.position.z,   tp.orientation.x,
                          tp.orientation.y, tp.orientation.z, tp.orientation.w};
  if (!std::all_of(std::begin(nums), std::end(nums), [](double v) { return std::isfinite(v); }))
    return "refused: the target has a non-finite number";
  const double qn = std::sqrt(tp.orientation.x * tp.orientation.x + tp.orientation.y * tp.orientation.y +
                              tp.orientation.z * tp.orientation.z + tp.orientation.w * tp.orientation.w);
  if (std::fabs(qn - 1.0) > 1e-3)
    return "refused: the target's orientation is not a unit quaternion (length " + fixed(qn, 4) + ")";
  return std::string();
}
}  // namespace

GraspExecutor::GraspExecutor(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), pnh_(private_nh), updater_(nh, private_nh, private_nh.getNamespace())
{
  nh_.setCallbackQueue(&queue_);
  pnh_.setCallbackQueue(&queue_);
}

GraspExecutor::~GraspExecutor()
{
  stop();
}

double GraspExecutor::steadyNow()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void GraspExecutor::readParams()
{
  GraspExecutorParams& p = params_;
  pnh_.param("base_frame", p.base_frame, p.base_frame);
  pnh_.param("tool_frame", p.tool_frame, p.tool_frame);
  pnh_.param("source_name", p.source_name, p.source_name);
  std::vector<double> posture;
  if (pnh_.getParam("observation_posture", posture))
  {
    if (posture.size() != 4)
      throw std::runtime_error("grasp_executor: ~observation_posture has " + std::to_string(posture.size()) +
                               " numbers; it needs 4 (waist, shoulder, elbow, neck in rad)");
    p.observation_posture = k::Joints(posture[0], posture[1], posture[2], posture[3]);
  }
  pnh_.param("rate", p.rate, p.rate);
  pnh_.param("limit_margin", p.limit_margin, p.limit_margin);
  pnh_.param("joint_states_timeout", p.joint_states_timeout, p.joint_states_timeout);
  pnh_.param("move_timeout", p.move_timeout, p.move_timeout);
  pnh_.param("gripper_open_time", p.gripper_open_time, p.gripper_open_time);
  pnh_.param("gripper_close_time", p.gripper_close_time, p.gripper_close_time);
  pnh_.param("grasp_pose_timeout", p.grasp_pose_timeout, p.grasp_pose_timeout);
  pnh_.param("transform_timeout", p.transform_timeout, p.transform_timeout);
  pnh_.param("max_speed", p.motion.max_speed, p.motion.max_speed);
  pnh_.param("gain", p.motion.gain, p.motion.gain);
  pnh_.param("min_speed", p.motion.min_speed, p.motion.min_speed);
  pnh_.param("settle_tolerance", p.motion.settle_tolerance, p.motion.settle_tolerance);
  pnh_.param("goal_tolerance", p.motion.goal_tolerance, p.motion.goal_tolerance);
  pnh_.param("elbow_neck_coupling", p.motion.coupling, p.motion.coupling);
  pnh_.param("stall_time", p.motion.stall_time, p.motion.stall_time);
  pnh_.param("pregrasp_distance", p.plan.pregrasp_distance, p.plan.pregrasp_distance);
  pnh_.param("lift_distance", p.plan.lift_distance, p.plan.lift_distance);
  pnh_.param("min_x", p.plan.min_x, p.plan.min_x);
  pnh_.param("min_z", p.plan.min_z, p.plan.min_z);
  pnh_.param("max_joint_step", p.plan.max_joint_step, p.plan.max_joint_step);
  pnh_.param("clearance", p.path.clearance, p.path.clearance);
  pnh_.param("alternative_approach", p.alternative_approach, p.alternative_approach);
  pnh_.param("via_height", p.via_height, p.via_height);
  if (!(std::isfinite(p.via_height) && p.via_height >= 0.0))
    throw std::runtime_error("grasp_executor: ~via_height = " + std::to_string(p.via_height) + ": must be >= 0 (m)");
  p.workspace_file = ros::package::getPath("servosila_engineer") + "/config/workspace_open.yaml";
  pnh_.param("workspace", p.workspace_file, p.workspace_file);
  if (!(std::isfinite(p.path.clearance) && p.path.clearance >= 0.0))
    throw std::runtime_error("grasp_executor: ~clearance = " + std::to_string(p.path.clearance) + ": must be >= 0 (m)");
  positive("rate", p.rate);
  positive("joint_states_timeout", p.joint_states_timeout);
  positive("move_timeout", p.move_timeout);
  positive("transform_timeout", p.transform_timeout);
  positive("grasp_pose_timeout", p.grasp_pose_timeout);
  if (!(std::isfinite(p.gripper_open_time) && p.gripper_open_time >= 0.0 && std::isfinite(p.gripper_close_time) &&
        p.gripper_close_time >= 0.0))
    throw std::runtime_error("grasp_executor: ~gripper_open_time and ~gripper_close_time must be >= 0");
  std::string e = k::validate(p.motion);
  if (e.empty())
    e = k::validate(p.plan);
  if (!e.empty())
    throw std::runtime_error("grasp_executor: ~" + e);
}

void GraspExecutor::start()
{
  readParams();
  std::string urdf;
  if (!nh_.getParam("robot_description", urdf))
    throw std::runtime_error("grasp_executor: no robot_description parameter (" + nh_.resolveName("robot_description") +
                             "): load urdf/servosila_engineer.urdf there, as robot.launch does");
  std::string e = k::ArmChain::fromUrdf(urdf, params_.base_frame, params_.tool_frame, kJoints, &chain_);
  if (!e.empty())
    throw std::runtime_error("grasp_executor: robot_description: " + e);
  e = k::ArmIk::create(chain_, params_.limit_margin, &ik_);
  if (!e.empty())
    throw std::runtime_error("grasp_executor: robot_description: " + e);
  k::Workspace ws;
  e = k::loadWorkspace(params_.workspace_file, &ws);
  if (!e.empty())
    throw std::runtime_error("grasp_executor: ~workspace: " + e);
  if (ws.frame != params_.base_frame)
    throw std::runtime_error("grasp_executor: ~workspace: " + params_.workspace_file + " is in '" + ws.frame +
                             "', the executor plans in ~base_frame '" + params_.base_frame + "'");
  e = k::CollisionModel::create(urdf, ws, {"waist"}, &collision_);
  if (!e.empty())
    throw std::runtime_error("grasp_executor: robot_description and ~workspace: " + e);
  for (std::size_t j = 0; j < 4; ++j)
    collision_arm_[j] = collision_.jointIndex(kJoints[j]);
  collision_flippers_ = collision_.jointIndex("flippers");
  limits_ = chain_.limits();
  for (k::JointLimits& l : limits_)
  {
    l.lower += params_.limit_margin;
    l.upper -= params_.limit_margin;
  }
  for (int j = 0; j < 4; ++j)
  {
    const double q = params_.observation_posture[j];
    const k::JointLimits& l = limits_[static_cast<std::size_t>(j)];
    if (!(std::isfinite(q) && q >= l.lower && q <= l.upper))
      throw std::runtime_error("grasp_executor: ~observation_posture: " + kJoints[static_cast<std::size_t>(j)] + " = " +
                               std::to_string(q) + " rad is outside " + std::to_string(l.lower) + " .. " +
                               std::to_string(l.upper) + " rad (its limits less ~limit_margin)");
  }
  predictor_ = k::JointPredictor(params_.motion.coupling);

  tf_buffer_.reset(new tf2_ros::Buffer());
  tf_listener_.reset(new tf2_ros::TransformListener(*tf_buffer_, nh_));
  cmd_pub_ = nh_.advertise<sensor_msgs::JointState>("joint_velocity_cmd", 10);
  gripper_pub_ = nh_.advertise<std_msgs::Int8>("gripper_cmd", 10);
  marker_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("markers", 1, true);
  joint_sub_ =
      nh_.subscribe("joint_states", 20, &GraspExecutor::jointStatesCallback, this, ros::TransportHints().tcpNoDelay());
  estop_sub_ =
      nh_.subscribe("e_stop_state", 5, &GraspExecutor::eStopCallback, this, ros::TransportHints().tcpNoDelay());
  source_sub_ = nh_.subscribe("active_source", 5, &GraspExecutor::activeSourceCallback, this);
  pose_sub_ = nh_.subscribe("grasp_pose", 5, &GraspExecutor::graspPoseCallback, this);
  grasp_srv_ = pnh_.advertiseService("grasp", &GraspExecutor::graspService, this);
  seen_srv_ = pnh_.advertiseService("grasp_seen", &GraspExecutor::graspSeenService, this);
  home_srv_ = pnh_.advertiseService("home", &GraspExecutor::homeService, this);
  cancel_srv_ = pnh_.advertiseService("cancel", &GraspExecutor::cancelService, this);
  updater_.setHardwareID(params_.base_frame + " -> " + params_.tool_frame);
  updater_.add("grasp", this, &GraspExecutor::diagnose);
  diag_timer_ =
      nh_.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_.force_update(); });
  // Four threads: a running job holds one, cancel, readings and the e-stop need others.
  spinner_.reset(new ros::AsyncSpinner(4, &queue_));
  spinner_->start();
  started_ = true;
  ROS_INFO(
      "grasp_executor: %s -> %s (joints waist, shoulder, elbow, neck), observation posture %.3f %.3f %.3f %.3f rad",
      params_.base_frame.c_str(), params_.tool_frame.c_str(), params_.observation_posture[0],
      params_.observation_posture[1], params_.observation_posture[2], params_.observation_posture[3]);
}

void GraspExecutor::stop()
{
  if (!started_)
    return;
  started_ = false;
  stopping_ = true;
  // A running job sees stopping_ within one control period and commands zero speeds
  // (command() sends nothing else from now on).
  for (int i = 0; i < 200; ++i)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!job_active_)
        break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (spinner_)
    spinner_->stop();
  diag_timer_.stop();
  joint_sub_.shutdown();
  estop_sub_.shutdown();
  source_sub_.shutdown();
  pose_sub_.shutdown();
  grasp_srv_.shutdown();
  seen_srv_.shutdown();
  home_srv_.shutdown();
  cancel_srv_.shutdown();
}

void GraspExecutor::jointStatesCallback(const sensor_msgs::JointState::ConstPtr& msg)
{
  if (msg->position.size() != msg->name.size())
    return;
  k::Joints q;
  for (std::size_t j = 0; j < kJoints.size(); ++j)
  {
    const auto it = std::find(msg->name.begin(), msg->name.end(), kJoints[j]);
    if (it == msg->name.end())
      return;
    q[static_cast<int>(j)] = msg->position[static_cast<std::size_t>(it - msg->name.begin())];
  }
  if (!q.allFinite())
    return;
  const double now = steadyNow();
  std::lock_guard<std::mutex> lock(mutex_);
  const auto flippers = std::find(msg->name.begin(), msg->name.end(), "flippers");
  if (flippers != msg->name.end() &&
      std::isfinite(msg->position[static_cast<std::size_t>(flippers - msg->name.begin())]))
    flippers_ = msg->position[static_cast<std::size_t>(flippers - msg->name.begin())];
  if (predictor_.haveReading())
  {
    const double dt = std::min(5.0, now - predictor_.readingTime());
    reading_interval_ = reading_interval_ > 0.0 ? 0.7 * reading_interval_ + 0.3 * dt : dt;
  }
  predictor_.reading(q, now);
}

void GraspExecutor::eStopCallback(const std_msgs::Bool::ConstPtr& msg)
{
  std::lock_guard<std::mutex> lock(mutex_);
  estop_ = msg->data;
  have_estop_ = true;
  estop_count_ += msg->data ? 1 : 0;
}

void GraspExecutor::activeSourceCallback(const std_msgs::String::ConstPtr& msg)
{
  std::lock_guard<std::mutex> lock(mutex_);
  active_source_ = msg->data;
  have_source_ = true;
}

void GraspExecutor::graspPoseCallback(const geometry_msgs::PoseStamped::ConstPtr& msg)
{
  std::lock_guard<std::mutex> lock(mutex_);
  latest_pose_ = *msg;
  latest_pose_time_ = steadyNow();
}

bool GraspExecutor::latestReading(k::Joints* q, double* t)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (!predictor_.haveReading())
    return false;
  *q = predictor_.lastReading();
  *t = predictor_.readingTime();
  return true;
}

void GraspExecutor::setPhase(const std::string& phase)
{
  std::lock_guard<std::mutex> lock(mutex_);
  phase_ = phase;
}

std::string GraspExecutor::abortReason(double now)
{
  std::lock_guard<std::mutex> lock(mutex_);
  return abortReasonLocked(now);
}

std::string GraspExecutor::abortReasonLocked(double now) const
{
  if (stopping_)
    return "aborted: grasp_executor is shutting down";
  if (estop_ || estop_count_ != job_estop_mark_)
    return "aborted: e-stop";
  if (cancel_count_ != job_cancel_mark_)
    return "aborted: cancelled";
  if (!active_source_.empty() && active_source_ != "none" && active_source_ != params_.source_name)
    return "aborted: preempted by " + active_source_;
  // Once it has commanded for a second, the bridge must be taking its commands (a
  // lock, or a bridge that does not know the source, leaves them unheard).
  if (job_first_command_ >= 0.0 && now - job_first_command_ > 1.0 && active_source_ != params_.source_name)
    return "aborted: the bridge does not take " + params_.source_name + "'s commands (active_source is '" +
           active_source_ + "')";
  const double age = now - predictor_.readingTime();
  if (age > params_.joint_states_timeout)
    return "aborted: no joint_states for " + fixed(age, 1) + " s";
  return std::string();
}

void GraspExecutor::command(const k::Joints& wanted, double now)
{
  // Checked and published under the lock: after an e-stop, a ~cancel or stop() no
  // speed but zero goes out, even from a control tick computed just before.
  std::lock_guard<std::mutex> lock(mutex_);
  k::Joints v = wanted;
  if (v != k::Joints::Zero() && (!job_active_ || !abortReasonLocked(now).empty()))
    v = k::Joints::Zero();
  if (v != k::Joints::Zero() && job_first_command_ < 0.0)
    job_first_command_ = now;
  predictor_.commanded(v, now);
  sensor_msgs::JointState m;
  m.header.stamp = ros::Time::now();
  m.name = kJoints;
  m.velocity.assign(v.data(), v.data() + 4);
  cmd_pub_.publish(m);
}

void GraspExecutor::commandGripper(int direction)
{
  std_msgs::Int8 m;
  m.data = static_cast<std::int8_t>(direction);
  gripper_pub_.publish(m);
}

std::string GraspExecutor::runLoop(const std::function<std::string(double now, bool* finished)>& tick)
{
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / params_.rate));
  auto next = std::chrono::steady_clock::now();
  while (true)
  {
    const double now = steadyNow();
    std::string why = abortReason(now);
    bool finished = false;
    if (why.empty())
      why = tick(now, &finished);
    if (!why.empty())
    {
      command(k::Joints::Zero(), now);
      commandGripper(0);
      return why;
    }
    if (finished)
      return std::string();
    next += period;
    std::this_thread::sleep_until(next);
  }
}

std::string GraspExecutor::move(const k::Joints& goal, const char* phase, bool neck_first)
{
  k::Joints q;
  double t = 0.0;
  if (!latestReading(&q, &t))
    return "aborted: no joint_states";
  k::JointMotion motion(params_.motion, limits_);
  const std::string e = motion.start(q, goal, neck_first);
  if (!e.empty())
    return std::string("refused: ") + phase + ": " + e;
  const double begin = steadyNow();
  return runLoop(
      [&](double now, bool* finished)
      {
        if (now - begin > params_.move_timeout)
          return std::string("aborted: ") + phase + " took more than " + fixed(params_.move_timeout, 0) + " s (" +
                 k::moveStageName(motion.stage()) + ")";
        k::Joints estimate, reading;
        double reading_time = 0.0, interval = 0.0;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          estimate = predictor_.predict(now);
          reading = predictor_.lastReading();
          reading_time = predictor_.readingTime();
          interval = reading_interval_;
          phase_ = std::string(phase) + ": " + k::moveStageName(motion.stage());
          last_error_ = goal - reading;
        }
        // With rare readings a gain of more than about 1/interval would overshoot what
        // the bridge's limit look-ahead allows near a limit; the prediction keeps it
        // stable.
        const double gain = interval > 0.0 ? std::min(params_.motion.gain, 0.8 / interval) : params_.motion.gain;
        const k::JointMotion::Tick tick = motion.step(estimate, reading, reading_time, now, gain);
        if (tick.failed)
          return std::string("aborted: ") + phase + ": " + motion.error();
        command(tick.velocity, now);
        *finished = tick.done;
        return std::string();
      });
}

std::string GraspExecutor::hold(double seconds, int gripper, const char* phase)
{
  setPhase(phase);
  const double begin = steadyNow();
  return runLoop(
      [&](double now, bool* finished)
      {
        *finished = now - begin >= seconds;
        command(k::Joints::Zero(), now);
        commandGripper(*finished ? 0 : gripper);
        return std::string();
      });
}

std::string GraspExecutor::checkMoves(const k::Joints& q_now, std::vector<k::MoveRequest>* moves,
                                      std::vector<Eigen::Vector3d>* tool_path)
{
  Eigen::VectorXd others = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(collision_.jointNames().size()));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (collision_flippers_ >= 0)
      others[collision_flippers_] = flippers_;
  }
  k::MovePlanConfig c;
  c.motion = params_.motion;
  c.limits = limits_;
  c.path = params_.path;
  c.via_height = params_.via_height;
  const std::size_t asked = moves->size();
  std::string refused = k::planMoves(collision_, collision_arm_, others, ik_, c, q_now, moves, tool_path);
  if (refused.empty() && moves->size() != asked)
    ROS_INFO("grasp_executor: a move goes through the tool raised %.2f m: the direct way collides", params_.via_height);
  return refused;
}

bool GraspExecutor::topGraspInstead(const Eigen::Isometry3d& side, Eigen::Isometry3d* top, double* height) const
{
  if (k::approachPitch(side) < -M_PI / 4)
    return false;  // a top grasp already
  // The support surface under the target: the highest top face below it.
  const k::Workspace& ws = collision_.workspace();
  const Eigen::Vector3d c = side.translation();
  double support = -std::numeric_limits<double>::infinity();
  for (const std::string& name : ws.support.surfaces)
  {
    if (name == "ground" && ws.ground && ws.ground_z < c.z())
      support = std::max(support, ws.ground_z);
    for (const k::WorldObject& o : ws.objects)
    {
      if (o.name != name || o.shape.type != k::Primitive::Type::kBox)
        continue;
      const Eigen::Vector3d local = o.pose.inverse() * c;
      const Eigen::Vector3d& h = o.shape.half_extents;
      const double top_z = o.pose.translation().z() + h.z();
      if (std::fabs(local.x()) <= h.x() && std::fabs(local.y()) <= h.y() && top_z < c.z())
        support = std::max(support, top_z);
    }
  }
  if (!std::isfinite(support))
    return false;
  // A side grasp holds the object at its middle: it stands 2 (z - support) tall. The
  // top grasp is the thesis's: min(0.02, h / 2) below its top, the same azimuth.
  *height = 2.0 * (c.z() - support);
  const Eigen::Vector3d x = side.linear().col(0);
  const double azimuth = std::atan2(x.y(), x.x());
  *top = Eigen::Isometry3d::Identity();
  top->translation() = Eigen::Vector3d(c.x(), c.y(), support + *height - std::min(0.02, *height / 2.0));
  top->linear() = k::toolOrientation(azimuth, -M_PI / 2).toRotationMatrix();
  return true;
}

std::string GraspExecutor::planAndCheck(const Eigen::Isometry3d& target, const k::Joints& q_now, k::GraspPlan* plan,
                                        std::vector<k::MoveRequest>* moves)
{
  *plan = k::planGrasp(ik_, params_.plan, target, q_now);
  if (!plan->ok)
    return plan->reason;
  moves->clear();
  moves->push_back({plan->q_pregrasp, "the move to the pre-grasp", "pre-grasp", false, true});
  moves->push_back({plan->q_grasp, "the approach", "approach", true, false});
  moves->push_back({plan->q_lift, "the lift", "lift", true, false});
  std::vector<Eigen::Vector3d> tool_path;
  std::string blocked = checkMoves(q_now, moves, &tool_path);
  publishMarkers(*plan, tool_path);
  return blocked;
}

void GraspExecutor::publishMarkers(const k::GraspPlan& plan, const std::vector<Eigen::Vector3d>& tool_path)
{
  visualization_msgs::MarkerArray a;
  const ros::Time stamp = ros::Time::now();
  auto base = [&](int id, int type, const char* ns)
  {
    visualization_msgs::Marker m;
    m.header.frame_id = params_.base_frame;
    m.header.stamp = stamp;
    m.ns = ns;
    m.id = id;
    m.type = type;
    m.action = visualization_msgs::Marker::ADD;
    m.pose.orientation.w = 1.0;
    m.color.a = 1.0;
    return m;
  };
  auto point = [](const Eigen::Vector3d& v)
  {
    geometry_msgs::Point p;
    p.x = v.x();
    p.y = v.y();
    p.z = v.z();
    return p;
  };
  // The target: an arrow along the approach, ending at the grasp point.
  visualization_msgs::Marker target = base(0, visualization_msgs::Marker::ARROW, "target");
  const Eigen::Vector3d& d = plan.approach;  // the approach the arm will have
  target.points = {point(plan.grasp.position - 0.08 * d), point(plan.grasp.position)};
  target.scale.x = 0.01;
  target.scale.y = 0.02;
  target.color.r = 1.0;
  a.markers.push_back(target);
  // The tool's path as the stages will run it (JointMotion's corners, sampled by the
  // collision check).
  visualization_msgs::Marker path = base(1, visualization_msgs::Marker::LINE_STRIP, "path");
  path.scale.x = 0.005;
  path.color.g = 1.0;
  for (const Eigen::Vector3d& p : tool_path)
    path.points.push_back(point(p));
  a.markers.push_back(path);
  visualization_msgs::Marker poses = base(2, visualization_msgs::Marker::SPHERE_LIST, "poses");
  poses.scale.x = poses.scale.y = poses.scale.z = 0.015;
  poses.color.b = 1.0;
  poses.points = {point(plan.pregrasp.position), point(plan.lift.position)};
  a.markers.push_back(poses);
  marker_pub_.publish(a);
}

std::string GraspExecutor::targetInBase(const geometry_msgs::PoseStamped& target_msg,
                                        geometry_msgs::PoseStamped* in_base)
{
  const std::string frame = target_msg.header.frame_id.empty() ? params_.base_frame : target_msg.header.frame_id;
  if (frame == params_.base_frame)
  {
    *in_base = target_msg;
  }
  else
  {
    try
    {
      // At the target's stamp (0: the latest): a pose seen in a camera frame moves with the head.
      const geometry_msgs::TransformStamped tf = tf_buffer_->lookupTransform(
          params_.base_frame, frame, target_msg.header.stamp, ros::Duration(params_.transform_timeout));
      tf2::doTransform(target_msg, *in_base, tf);
    }
    catch (const tf2::TransformException& e)
    {
      return "refused: cannot transform the target from '" + frame + "' to '" + params_.base_frame + "': " + e.what();
    }
  }
  return std::string();
}

std::string GraspExecutor::executePlan(const k::GraspPlan& plan, const std::vector<k::MoveRequest>& moves, Result* r)
{
  double t = 0.0;
  // Open while nothing moves (the bridge sends the gripper with the joints, but a
  // gripper opening into the scene is what a person would stop first), then go, each
  // move staged as the collision check found it clear; close before the lift.
  std::string why = hold(params_.gripper_open_time, +1, "opening the gripper");
  bool closed = false;
  for (const k::MoveRequest& m : moves)
  {
    if (!why.empty())
      break;
    if (m.phase == "lift" && !closed)
    {
      // The errors at the grasp, from a reading taken there.
      k::Joints q;
      latestReading(&q, &t);
      k::graspError(chain_, q, plan.grasp, &r->position_error, &r->angle_error);
      why = hold(params_.gripper_close_time, -1, "closing the gripper");
      closed = true;
      if (!why.empty())
        break;
    }
    why = move(m.goal, m.phase.c_str(), m.neck_first);
  }
  return why;
}

GraspExecutor::Result GraspExecutor::grasp(const geometry_msgs::PoseStamped& target_msg)
{
  Result r;
  const double begin = steadyNow();
  auto done = [&](Result res)
  {
    res.duration = steadyNow() - begin;
    return res;
  };
  setPhase("planning");
  const std::string invalid = targetRefusal(target_msg.pose);
  if (!invalid.empty())
  {
    r.message = invalid;
    return done(r);
  }
  geometry_msgs::PoseStamped in_base;
  const std::string untransformed = targetInBase(target_msg, &in_base);
  if (!untransformed.empty())
  {
    r.message = untransformed;
    return done(r);
  }
  Eigen::Isometry3d target;
  tf2::fromMsg(in_base.pose, target);
  k::Joints q_now;
  double t = 0.0;
  if (!latestReading(&q_now, &t))
  {
    r.message = "refused: no joint_states yet";
    return done(r);
  }
  k::GraspPlan plan;
  std::vector<k::MoveRequest> moves;
  std::string refused = planAndCheck(target, q_now, &plan, &moves);
  std::string instead;
  Eigen::Isometry3d top;
  double height = 0.0;
  if (!refused.empty() && params_.alternative_approach && topGraspInstead(target, &top, &height))
  {
    // The approach the network did not pick: the same object from above.
    const std::string side = refused.rfind("refused: ", 0) == 0 ? refused.substr(9) : refused;
    const std::string again = planAndCheck(top, q_now, &plan, &moves);
    if (again.empty())
    {
      instead = "a top grasp instead of the side grasp asked (" + side + "), " + fixed(height, 3) + " m tall object";
      refused.clear();
      ROS_INFO("grasp_executor: %s", instead.c_str());
    }
    else
    {
      refused += "; a top grasp instead: " + (again.rfind("refused: ", 0) == 0 ? again.substr(9) : again);
    }
  }
  if (!refused.empty())
  {
    r.message = refused;
    return done(r);
  }
  ROS_INFO("grasp_executor: grasping at (%.3f, %.3f, %.3f) m, approach pitch %.1f deg", plan.grasp.position.x(),
           plan.grasp.position.y(), plan.grasp.position.z(), plan.grasp.pitch * 180.0 / M_PI);
  const std::string why = executePlan(plan, moves, &r);
  command(k::Joints::Zero(), steadyNow());
  if (!why.empty())
  {
    r.message = why;
    return done(r);
  }
  r = done(r);
  r.success = true;
  r.message = "grasped" + (instead.empty() ? std::string() : " (" + instead + ")") + ": position error " +
              fixed(r.position_error * 1000.0, 1) + " mm, angle error " + fixed(r.angle_error * 180.0 / M_PI, 2) +
              " deg, " + fixed(r.duration, 1) + " s";
  return r;
}

GraspExecutor::Result GraspExecutor::home()
{
  Result r;
  const double begin = steadyNow();
  k::Joints q_now;
  double t_now = 0.0;
  std::string why;
  std::vector<Eigen::Vector3d> tool_path;
  if (!latestReading(&q_now, &t_now))
    why = "refused: no joint_states yet";
  std::vector<k::MoveRequest> moves = {{params_.observation_posture, "the move home", "home", false, true}};
  if (why.empty())
    why = checkMoves(q_now, &moves, &tool_path);
  for (const k::MoveRequest& m : moves)
    if (why.empty())
      why = move(m.goal, "home", m.neck_first);
  command(k::Joints::Zero(), steadyNow());
  r.duration = steadyNow() - begin;
  r.success = why.empty();
  k::Joints q;
  double t = 0.0;
  if (latestReading(&q, &t))
  {
    r.angle_error = (q - params_.observation_posture).cwiseAbs().maxCoeff();
  }
  r.message = r.success ? "home: at the observation posture (largest joint error " + fixed(r.angle_error, 4) +
                              " rad), " + fixed(r.duration, 1) + " s"
                        : why;
  return r;
}

std::string GraspExecutor::beginJob()
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (job_active_)
    return "refused: busy (" + phase_ + ")";
  if (stopping_)
    return "refused: grasp_executor is shutting down";
  if (!have_estop_ || estop_)
    return have_estop_ ? "refused: the e-stop is engaged"
                       : "refused: no e_stop_state from the bridge yet (" + nh_.resolveName("e_stop_state") + ")";
  if (!have_source_)
    return "refused: no active_source from the bridge yet (" + nh_.resolveName("active_source") + ")";
  if (!predictor_.haveReading())
    return "refused: no joint_states yet";
  const double now = steadyNow();
  const double age = now - predictor_.readingTime();
  if (age > params_.joint_states_timeout)
    return "refused: the last joint_states is " + fixed(age, 1) + " s old";
  if (!active_source_.empty() && active_source_ != "none" && active_source_ != params_.source_name)
    return "refused: " + active_source_ + " owns the robot (active_source); " + params_.source_name +
           "'s commands would be dropped";
  job_active_ = true;
  job_estop_mark_ = estop_count_;
  job_cancel_mark_ = cancel_count_;
  job_first_command_ = -1.0;
  job_start_ = now;
  return std::string();
}

void GraspExecutor::endJob()
{
  const double now = steadyNow();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_active_ = false;
  }
  command(k::Joints::Zero(), now);
  commandGripper(0);
}

void GraspExecutor::finish(const Result& r)
{
  std::lock_guard<std::mutex> lock(mutex_);
  phase_ = "idle";
  last_result_ = r.message;
  ++jobs_;
  succeeded_ += r.success ? 1 : 0;
}

bool GraspExecutor::graspService(Grasp::Request& req, Grasp::Response& res)
{
  const std::string refused = beginJob();
  if (!refused.empty())
  {
    res.success = false;
    res.message = refused;
    ROS_WARN("grasp_executor: ~grasp %s", res.message.c_str());
    return true;
  }
  Result r;
  {
    const JobGuard guard(this);  // ends the job (zero speeds) however grasp() returns
    r = grasp(req.target);
  }
  res.success = r.success;
  res.message = r.message;
  res.position_error = r.position_error;
  res.angle_error = r.angle_error;
  res.duration = r.duration;
  finish(r);
  if (r.success)
    ROS_INFO("grasp_executor: %s", r.message.c_str());
  else
    ROS_WARN("grasp_executor: ~grasp %s", r.message.c_str());
  return true;
}

bool GraspExecutor::graspSeenService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  geometry_msgs::PoseStamped pose;
  double age = -1.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (latest_pose_time_ >= 0.0)
    {
      pose = latest_pose_;
      age = steadyNow() - latest_pose_time_;
    }
  }
  if (age < 0.0 || age > params_.grasp_pose_timeout)
  {
    res.success = false;
    res.message = age < 0.0 ? "refused: no grasp_pose received (" + nh_.resolveName("grasp_pose") + ")"
                            : "refused: the latest grasp_pose is " + fixed(age, 1) + " s old (~grasp_pose_timeout " +
                                  fixed(params_.grasp_pose_timeout, 1) + " s)";
    return true;
  }
  Grasp::Request req;
  Grasp::Response out;
  req.target = pose;
  graspService(req, out);
  res.success = out.success;
  res.message = out.message;
  return true;
}

bool GraspExecutor::homeService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  const std::string refused = beginJob();
  if (!refused.empty())
  {
    res.success = false;
    res.message = refused;
    ROS_WARN("grasp_executor: ~home %s", res.message.c_str());
    return true;
  }
  Result r;
  {
    const JobGuard guard(this);
    r = home();
  }
  res.success = r.success;
  res.message = r.message;
  finish(r);
  return true;
}

bool GraspExecutor::cancelService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  bool was_busy = false;
  std::string phase;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    was_busy = job_active_;
    phase = phase_;
    ++cancel_count_;  // the running job's mark no longer matches: it stops
  }
  // Zero speeds now, from this thread too; command() sends nothing else for that job.
  command(k::Joints::Zero(), steadyNow());
  res.success = true;
  res.message = was_busy ? "cancelled: " + phase : "nothing to cancel: the arm was idle (zero speeds sent)";
  return true;
}

void GraspExecutor::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::lock_guard<std::mutex> lock(mutex_);
  status.summary(estop_ ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK,
                 phase_ + (estop_ ? " (e-stop engaged)" : ""));
  status.add("phase", phase_);
  status.add("last result", last_result_.empty() ? std::string("none yet") : last_result_);
  status.add("jobs", jobs_);
  status.add("succeeded", succeeded_);
  status.add("elapsed (s)", job_active_ ? steadyNow() - job_start_ : 0.0);
  for (std::size_t j = 0; j < kJoints.size(); ++j)
    status.add(kJoints[j] + " error (rad)", last_error_[static_cast<int>(j)]);
  status.add("reading interval (s)", reading_interval_);
  status.add("active source", active_source_);
}

}  // namespace servosila_engineer
