// ROS adapter of the grasp network: camera images in, gripper poses out.
//  - subscribes image_raw (rgb8, bgr8, rgba8, bgra8, yuv422, yuv422_yuy2, bayer_*8);
//  - segments the object by hue, computes the 7 descriptors and runs the model from
//    ~model (a grasp_sim model file; a missing or broken file stops start-up);
//  - publishes grasp_pose (geometry_msgs/PoseStamped in ~world_frame: x, y, z, and
//    the orientation from the predicted roll and yaw 0), grasp_descriptors
//    (servosila_engineer/GraspDescriptors) and, only while subscribed, ~debug_image
//    (the mask over the image);
//  - "no object found" and unsupported encodings are diagnostics, as is the
//    processing time per frame; an image whose header does not describe its data
//    (sizes, step, data size, encoding: image::checkImage) is refused, counted
//    ("images refused") and named in a throttled WARN.
// Segmentation and the network are the ROS-free grasp core.
#pragma once

#include <ros/ros.h>

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <image_transport/image_transport.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "servosila_engineer/grasp/mlp.h"
#include "servosila_engineer/grasp/vision.h"

namespace servosila_engineer
{
struct GraspEstimatorParams
{
  std::string model;  // default: the package's config/grasp_model.yaml
  std::string world_frame = "grasp_world";
  grasp::SegmentParams segment;
  int queue_size = 1;
  // A model of the robot's view (its file has a robot_view block):
  std::string frame;                       // the frame in use (""; the model's): another refuses the model
  std::vector<double> posture;             // the observation posture in use (rad; empty: the model's)
  double posture_tolerance = 0.02;         // rad: a model for another posture is refused
  double camera_tolerance = 0.01;          // m: an image from a camera this far from the model's is not used
  double camera_angle_tolerance = 0.0175;  // rad: nor one turned this far
  double transform_timeout = 0.1;          // s to wait for tf at an image's stamp
};

/// The estimator's image entry, without a roscore: checks a sensor_msgs/Image's header
/// (image::checkImage, 64-bit: what every consumer of images in the package refuses)
/// and gives its pixels as packed RGB for the segmentation: rgb8 in place, the other
/// encodings image::toRgb takes converted. Counts the images it refuses.
class GraspImageInput
{
public:
  struct Pixels
  {
    const std::uint8_t* data = nullptr;  ///< the message's own data (rgb8) or the converted copy
    std::size_t stride = 0;              ///< bytes a row
    int width = 0, height = 0;           ///< px (at most image::kMaxImageSide)
  };
  /// "" and *out, valid while msg lives and until the next take(); or why the image is
  /// refused (counted in refused(), *out left empty).
  std::string take(const sensor_msgs::Image& msg, Pixels* out);
  /// Images refused since construction.
  std::uint64_t refused() const { return refused_; }

private:
  std::vector<std::uint8_t> rgb_;
  std::uint64_t refused_ = 0;
};

class GraspEstimator
{
public:
  GraspEstimator(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);
  /// Unsubscribes first (waiting for a callback in progress), then the rest goes.
  ~GraspEstimator();
  GraspEstimator(const GraspEstimator&) = delete;
  GraspEstimator& operator=(const GraspEstimator&) = delete;

  /// Reads the parameters and loads the model; throws std::runtime_error saying
  /// which parameter or which field of the model file is wrong.
  void start();
  /// Stops taking images (the destructor does it too).
  void stop();

private:
  GraspEstimatorParams readParams() const;
  void onImage(const sensor_msgs::ImageConstPtr& msg);
  // onImage's steps, all with mutex_ held (hence ...Locked):
  /// Robot view: true if the image was taken from the camera pose the model was
  /// trained for, else counts it, says why (last_problem_, a throttled WARN) and false.
  bool fromTrainedCameraPoseLocked(const sensor_msgs::Image& msg);
  /// Robot view: scales *view to the model's image size (into scaled_) if it is not
  /// that size; false (counted, last_problem_, a throttled ERROR) if its aspect differs.
  bool scaleToModelViewLocked(GraspImageInput::Pixels* view);
  /// Predicts the grasp from the descriptors and publishes grasp_pose (if finite),
  /// then grasp_descriptors.
  void publishGraspLocked(const sensor_msgs::Image& msg, const grasp::Descriptors& d);
  /// Robot view: "" if the image was taken from the camera pose the model was trained
  /// for (tf at the image's stamp), else why not.
  std::string checkCameraPose(const sensor_msgs::Image& msg);
  void publishDebug(const sensor_msgs::Image& in, const GraspImageInput::Pixels& px, bool found,
                    const grasp::Descriptors& d);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  GraspEstimatorParams params_;
  grasp::Model model_;
  image_transport::ImageTransport it_, pit_;
  image_transport::Subscriber sub_;
  image_transport::Publisher debug_pub_;
  ros::Publisher pose_pub_, descriptors_pub_;
  diagnostic_updater::Updater updater_;
  ros::Timer diag_timer_;

  std::mutex mutex_;  // the image callback against diagnostics
  grasp::RegionFinder finder_;
  GraspImageInput input_;
  unsigned long frames_ = 0, found_ = 0, not_found_ = 0, bad_ = 0;
  double ms_last_ = 0.0, ms_max_ = 0.0, ms_sum_ = 0.0;
  std::string last_problem_, encoding_;
  bool last_found_ = false;
  bool last_bad_ = false;
  bool robot_ = false;  // the model is of the robot's view
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::vector<std::uint8_t> scaled_;
  unsigned long other_posture_ = 0;
};

}  // namespace servosila_engineer
