// The grasp scene as the robot's own front camera sees it (issue 22), ROS-free: a
// table in front of the robot in base_link (REP 103: x forward, y left, z up), the
// thesis's objects mapped onto it, a perspective pinhole camera placed where the
// URDF's front_zoom_optical_frame is at an observation posture of the arm, the
// ground-truth grasps in base_link, and the description of all of that as YAML (the
// "robot view", also stored in the model file). The camera pose itself comes from
// the arm's forward kinematics (kinematics::ArmChain, in the grasp_robot tool); here
// it is data. Units: metres, radians, except the network's pitch target (degrees).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "servosila_engineer/grasp/renderer.h"
#include "servosila_engineer/grasp/scene.h"

namespace servosila_engineer
{
namespace grasp
{
/// The frame of the thesis's scene (y up, the table at y = 0.435), as the ROS side names it.
constexpr const char* kThesisFrame = "grasp_world";

/// A pinhole camera without distortion (OpenCV's convention: the top-left pixel's
/// centre is (0, 0); optical frame x right, y down, z forward).
struct CameraIntrinsics
{
  int width = 1280, height = 720;
  double fx = 914.0, fy = 914.0, cx = 639.5, cy = 359.5;
  /// The same camera at another image size (pixel centres scaled, c' = (c + 0.5) s - 0.5).
  CameraIntrinsics scaled(int w, int h) const;
  /// "" if usable: size 1..8192, positive finite focal lengths, finite centre.
  std::string validate() const;
};

/// The front zoom camera's documented default when it has no calibration file:
/// 1280 x 720 (config/cameras.yaml), 70 degrees across (fx = fy = 640 / tan 35 deg =
/// 914.0 px), the centre in the middle of the image.
CameraIntrinsics defaultFrontZoomIntrinsics();
/// Reads K and the size from a camera_calibration_parsers YAML (image_width,
/// image_height, camera_matrix.data). Distortion is ignored (the renderer draws a
/// pinhole image). "" on success.
std::string loadCalibrationIntrinsics(const std::string& path, CameraIntrinsics* out);

/// A rigid transform, parent <- child: p_parent = R(q) p_child + t. q = (x, y, z, w).
struct RigidPose
{
  std::array<double, 3> t{{0, 0, 0}};
  std::array<double, 4> q{{0, 0, 0, 1}};
  std::array<double, 3> apply(const std::array<double, 3>& p) const;
  /// The child's axis k (0 x, 1 y, 2 z) in the parent frame.
  std::array<double, 3> axis(int k) const;
};

/// The table: its top surface's height, its centre and yaw (about z) in base_link,
/// its size. The object area is a rectangle centred on the table.
struct TablePose
{
  double top_z = 0.0;  ///< m; the ground is at z = -0.1
  double x = 0.44, y = 0.0;
  double yaw = 0.0;                             ///< rad
  double depth = 0.30, width = 0.50;            ///< m, along the table's x and y
  double area_depth = 0.10, area_width = 0.24;  ///< where object centres go (m)
};

/// The arm's observation posture: joint names and angles (rad).
struct ArmPosture
{
  std::vector<std::string> joints{"waist", "shoulder", "elbow", "neck"};
  std::vector<double> positions{0.0, 1.85, -1.5, 0.15};
};

/// Everything a robot-view network is trained for.
struct RobotView
{
  std::string frame = "base_link";                        ///< the targets' frame
  std::string camera_frame = "front_zoom_optical_frame";  ///< the camera's optical frame
  ArmPosture posture;
  RigidPose camera_pose;                      ///< frame <- camera_frame at the posture (forward kinematics)
  CameraIntrinsics intrinsics;                ///< of the images the network sees (rendered at this size)
  std::string intrinsics_source = "default";  ///< "default" or the calibration file's path
  TablePose table;
  std::size_t min_area = 213;  ///< segmentation: regions must be larger (px)
};

/// The default view: the default posture and table, the default intrinsics scaled to
/// 640 x 360, min_area 500 * (640 * 360) / (900 * 600) = 213 px, and the camera pose
/// the URDF gives at the default posture (kDefaultCameraPose; a test checks it
/// against the forward kinematics).
RobotView defaultRobotView();
RigidPose defaultCameraPose();

/// "" if the view is usable, else what is wrong.
std::string checkRobotView(const RobotView& v);
/// The view as YAML (a block at `indent` spaces, no trailing newline) and back. The
/// reader takes a node of yaml-cpp through an opaque wrapper in robot_view.cpp.
std::string robotViewYaml(const RobotView& v, int indent);
std::string saveRobotView(const RobotView& v, const std::string& path);
std::string loadRobotView(const std::string& path, RobotView* v);

/// Where a base_link point lands in the image (u right, v down, pixels); false if it
/// is behind the camera.
bool projectToImage(const RobotView& v, const std::array<double, 3>& p, double* u, double* w);

/// The table-frame position of an object of the thesis's sets: the thesis's x (0.25 ..
/// 0.73) goes linearly onto the area's width (the table's y, x = 0.25 at +y, the left
/// side), the thesis's z (0.3 .. 0.7) onto its depth (the table's x, z = 0.3 nearest
/// the robot). The box's length (the thesis's z extent) lies along the table's x,
/// towards and away from the robot, its 0.025 m width along y.
struct TablePosition
{
  double x = 0.0, y = 0.0;  ///< table frame, m
};
TablePosition tablePosition(const SceneObject& thesis_object, const TablePose& table);
/// The object's centre in base_link.
std::array<double, 3> objectCentreBase(const SceneObject& o, const TablePose& table);
/// The object's height (box: its height; cylinder 0.10, glass 0.08).
double objectHeight(const SceneObject& o);

/// The thesis's rule in base_link: a top grasp for boxes with length >= height or
/// height < 0.09 (the tool at the centre in x, y, at z = top - min(0.02, height / 2),
/// pitch -90 deg), else a side grasp (the tool at the centre, z = table top + height
/// / 2, pitch 0, approaching horizontally away from the robot); cylinders and glasses:
/// side grasps. x y z in m, pitch in degrees, yaw = the object's yaw in base_link
/// (degrees), roll 0.
GripperPose robotGroundTruth(const SceneObject& o, const TablePose& table);
bool isTopGrasp(const GripperPose& g);

/// The robot's datasets: the thesis's sets (datasetObjects) mapped onto the table,
/// and robot-mixed, the robot-view network's training and validation set: Table 5's
/// 49 boxes at per_object random positions each (as "positions"), plus per_object
/// cylinders and per_object glasses at random positions, all in the grid's area and
/// from the seed (the thesis's yaw, 0). robot-shapes: 49 * per_object boxes of random
/// height (0.025 .. 0.20) and length (0.03 .. 0.20) at random positions.
bool robotDatasetObjects(const std::string& set, std::uint64_t seed, int per_object, std::vector<SceneObject>* objects,
                         std::string* error);
/// datasetNames(), robot-mixed and robot-shapes.
std::string robotDatasetNames();

/// Draws the robot's view: the ground (z = -0.1), the chassis' front, the table and
/// the object, lit and coloured as the thesis's scene, through the view's pinhole
/// camera. Its own OSMesa context of the intrinsics' size.
class RobotSceneRenderer
{
public:
  explicit RobotSceneRenderer(const RobotView& view);
  bool ok() const { return context_ != nullptr && error_.empty(); }
  const std::string& error() const { return error_; }
  const RobotView& view() const { return view_; }
  /// Where the camera is for the next frames (frame <- camera_frame): sim_camera draws
  /// from the arm's pose of the moment (the camera is on the head).
  void setCameraPose(const RigidPose& pose) { view_.camera_pose = pose; }
  /// The frame (RGBA, top row first), valid until the next render. "" on success.
  std::string render(const SceneObject& object, RgbaFrame* frame);

private:
  RobotView view_;
  std::unique_ptr<GlContext> context_;
  std::string error_;
  std::vector<std::uint8_t> rows_;
};

}  // namespace grasp
}  // namespace servosila_engineer
