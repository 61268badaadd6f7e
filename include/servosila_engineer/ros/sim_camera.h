// ROS adapter of the grasp scene renderer: a simulated camera looking at the thesis's
// scene with one object on the table. A render thread owns the GL context and draws
// at ~rate while anyone listens (or always, when it feeds a V4L2 output device):
//  - image_raw (rgb8) + camera_info,
//  - grasp_truth (geometry_msgs/PoseStamped): the thesis's ground-truth gripper pose
//    for the object, in ~world_frame, with the image's stamp,
//  - optionally the same frames as YUYV into a V4L2 output device (v4l2loopback), so
//    that the project's camera nodelet can capture them.
// The scene comes from parameters and the service ~set_scene. Rendering, the scene and
// the ground-truth rule are the ROS-free grasp core.
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/PoseStamped.h>
#include <image_transport/image_transport.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "servosila_engineer/SetScene.h"
#include "servosila_engineer/grasp/renderer.h"
#include "servosila_engineer/grasp/robot_view.h"
#include "servosila_engineer/grasp/scene.h"

namespace servosila_engineer
{
namespace camera
{
class V4L2Output;
}

struct SimCameraParams
{
  grasp::SceneObject object;
  bool gripper = false;  // draw the gripper at the ground-truth pose
  double rate = 10.0;    // Hz
  int width = 900, height = 600;
  std::string frame_id = "grasp_camera";
  std::string world_frame = "grasp_world";
  std::string output_device;  // a V4L2 output device to feed YUYV frames into; "" for none
  // ~view: "thesis" (the thesis's orthographic scene) or "robot" (the robot's front
  // camera, eye in hand: the view of ~model's robot_view block, the camera where tf
  // has it, the table in front of the robot, grasp_truth in the view's frame).
  bool robot_view = false;
  std::string model;   // robot view: the model file whose robot_view block is drawn
  bool use_tf = true;  // robot view: the camera's pose from tf (false: the view's own)
  grasp::RobotView view;
};

class SimCamera
{
public:
  SimCamera(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
  ~SimCamera();
  SimCamera(const SimCamera&) = delete;
  SimCamera& operator=(const SimCamera&) = delete;

  /// Reads and checks the parameters, creates the GL context and opens the output
  /// device (in the render thread) and starts rendering. Throws std::runtime_error
  /// naming a bad parameter, or saying why OSMesa or the device failed.
  void start();
  void stop();

private:
  SimCameraParams readParams() const;
  /// The render thread: the GL context and the device are its own; *ready gets ""
  /// once it has them, or why not (then it returns).
  void renderLoop(std::promise<std::string>* ready);
  void robotRenderLoop(std::promise<std::string>* ready);
  /// A render loop's frame: counted and timed, or its error logged once (until another).
  void recordFrame(const std::string& error, double render_ms, bool to_output);
  /// The camera's pose now (frame <- camera_frame) and its stamp; false and *why if tf
  /// does not have it.
  bool cameraPose(grasp::RigidPose* pose, ros::Time* stamp, std::string* why);
  void publishRobotTruth(const grasp::GripperPose& pose, const ros::Time& stamp);
  void publishImage(const grasp::RgbaFrame& frame, const ros::Time& stamp);
  /// grasp_truth: the ground-truth pose of the image of this stamp, in ~world_frame.
  void publishTruth(const grasp::GripperPose& pose, const ros::Time& stamp);
  bool setScene(SetScene::Request& req, SetScene::Response& res);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  SimCameraParams params_;
  image_transport::ImageTransport it_;
  image_transport::CameraPublisher image_pub_;
  ros::Publisher truth_pub_;
  ros::ServiceServer scene_srv_;
  diagnostic_updater::Updater updater_;
  ros::Timer diag_timer_;

  std::mutex mutex_;  // guards scene_, scene_serial_ and the statistics
  grasp::SceneObject scene_;
  unsigned scene_serial_ = 0;
  unsigned long frames_ = 0, output_frames_ = 0;
  double render_ms_ = 0.0;
  std::string last_error_;

  std::thread thread_;
  std::atomic<bool> running_{false};
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  unsigned long no_pose_ = 0;  // robot view: frames skipped, no camera pose from tf
};

}  // namespace servosila_engineer
