// ROS adapter of the grasp network: camera images in, gripper poses out.
//  - subscribes image_raw (rgb8, bgr8, rgba8, bgra8, yuv422, yuv422_yuy2, bayer_*8);
//  - segments the object by hue, computes the 7 descriptors and runs the model from
//    ~model (a grasp_sim model file; a missing or broken file stops start-up);
//  - publishes grasp_pose (geometry_msgs/PoseStamped in ~world_frame: x, y, z, and
//    the orientation from the predicted roll and yaw 0), grasp_descriptors
//    (servosila_engineer/GraspDescriptors) and, only while subscribed, ~debug_image
//    (the mask over the image);
//  - "no object found" and unsupported encodings are diagnostics, as is the
//    processing time per frame.
// Segmentation and the network are the ROS-free grasp core.
#pragma once

#include <ros/ros.h>

#include <mutex>
#include <string>

#include <diagnostic_updater/diagnostic_updater.h>
#include <image_transport/image_transport.h>
#include <sensor_msgs/Image.h>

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
  void publishDebug(const sensor_msgs::Image& in, const std::vector<std::uint8_t>& rgb, bool found,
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
  std::vector<std::uint8_t> rgb_;
  unsigned long frames_ = 0, found_ = 0, not_found_ = 0, bad_ = 0;
  double ms_last_ = 0.0, ms_max_ = 0.0, ms_sum_ = 0.0;
  std::string last_problem_, encoding_;
  bool last_found_ = false;
  bool last_bad_ = false;
};

}  // namespace servosila_engineer
