// The rendered rig's scenes and rigs (issue 21): a checkerboard calibration target at a
// 6-DoF pose, the thesis's room made matchable for stereo (seeded random textures, boxes
// at known distances, long straight edges), the lab's stereo pair and its exact truth,
// and board poses spread over the image for a well-posed calibration. ROS-free.
//
// Units: metres and radians; world frames are right-handed.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "servosila_engineer/rig/rig_camera.h"

namespace servosila_engineer
{
namespace rig
{
/// An image stuck on quads: CV_8UC3 (R G B), row 0 at texture coordinate v = 0. Sampled
/// bilinearly (GL_LINEAR); mipmapped if mipmap (for far, oblique surfaces); repeated
/// beyond [0, 1] if repeat, else clamped to its edge.
struct Texture
{
  cv::Mat rgb;
  bool mipmap = false;
  bool repeat = false;
};

/// A planar quad in world coordinates (m), corners in order around it, each with its
/// texture coordinate; shade (0..1) scales the texture's colour (a fixed, unlit shading).
struct Quad
{
  cv::Vec3d p[4];
  cv::Vec2d uv[4];
  int texture = 0;  ///< index into Scene::textures
  double shade = 1.0;
};

struct Scene
{
  std::vector<Texture> textures;
  std::vector<Quad> quads;
  cv::Vec3b background = cv::Vec3b(110, 110, 110);  ///< R G B where nothing is drawn
  /// "" if every quad names a texture and every texture is a non-empty CV_8UC3 image.
  std::string validate() const;
};

/// A box, axis-aligned in its own frame, from min to max corner (m), placed by pose
/// (box-to-world): six quads with texture coordinates in metres / texel_m (so a texture
/// with repeat keeps its texel size, texel_m metres, on every face), faces shaded apart.
void addBox(Scene* scene, const Pose& pose, const cv::Vec3d& min, const cv::Vec3d& max, int texture, double texel_m);

/// A checkerboard target: cols x rows inner corners (OpenCV's pattern size), squares of
/// square metres, a white margin of border metres around the outer squares.
struct BoardSpec
{
  int cols = 8, rows = 6;
  double square = 0.06;
  double border = 0.03;
  std::string validate() const;
};

/// The inner corners in the board's frame (m): corner (i, j), i < cols along x, j < rows
/// along y, at (i * square, j * square, 0), index j * cols + i. The board's dark squares
/// are those whose top-left corner (i, j) has i + j even (the corner at (-1, -1) square
/// included); its face is the side toward -z.
std::vector<cv::Point3d> boardCorners(const BoardSpec& board);
/// The board's outline (with its white border) in the board's frame (m), 4 corners.
std::vector<cv::Point3d> boardOutline(const BoardSpec& board);
/// A scene holding only the board, board-to-world pose board_pose, on a plain background.
/// Squares are 16 texels wide, sampled bilinearly (their edges are exact, not aliased).
Scene makeBoardScene(const BoardSpec& board, const Pose& board_pose);

/// The lab's stereo pair: the left camera and the right one, right-to-left pose (the
/// right camera baseline metres along the left's x axis, turned a little).
struct StereoRig
{
  CameraModel left, right;
  Pose right_to_left;
  double baseline = 0.218;  ///< m, along the left camera's x axis
};

/// The robot's pair: 744x480, fx = fy ~ 340 px, centre ~ (372, 240), plumb_bob with
/// small distortion and k3 = 0, 0.218 m apart; the right camera turned by a few tenths
/// of a degree (as a real mount is).
StereoRig labStereoRig();
/// A wide-angle camera with the equidistant (fisheye) model: 744x480, fx = fy = 380 px,
/// about 112 degrees across.
CameraModel wideAngleCamera();
/// The exact stereo truth as camera_info: the rectified frame is the left camera's
/// (R_left = I, R_right = rotation right-to-left), both rectified with the left camera's
/// fy as fx' = fy' and its principal point, P_right(0, 3) = -fx' * baseline. "" on
/// success; an error if the right camera is not baseline along the left's x axis.
std::string stereoTruth(const StereoRig& rig, CameraInfo* left, CameraInfo* right);

/// A camera placed in a rig: its model and camera-to-rig pose.
struct RigCamera
{
  CameraModel model;
  Pose pose;
};

/// n board poses (board-to-rig) spread over the image of the first camera: positions on
/// a grid over the image, distances 0.45..1.3 m, tilted up to about 45 degrees about
/// both axes and rolled, each with every inner corner at least 20 px and the outline
/// inside the image of every camera, facing each of them. Deterministic in seed. "" on
/// success.
std::string boardViews(const BoardSpec& board, const std::vector<RigCamera>& cameras, int n, unsigned seed,
                       std::vector<Pose>* board_poses);

/// What the room's truth is: the left camera's pose in the room, and the boxes' faces
/// toward the camera, at z = near_face_z and far_face_z in the left camera's frame (m).
struct RoomTruth
{
  Pose left_camera;  ///< left camera-to-world
  double near_face_z = 1.0, far_face_z = 2.0;
  /// The faces' rectangles in the left camera's frame (m): x0, x1 (left to right), y0, y1
  /// (top to bottom; optical y is down).
  cv::Vec4d near_face_xy, far_face_xy;
  /// The table's top in the left camera's frame: the plane y = table_top_y (m below the
  /// camera), x0, x1, z0, z1 its extent (m).
  double table_top_y = 0.0;
  cv::Vec4d table_top_xz;
  /// Long straight edges in the world (m): the stripes' and boxes' edges, pairs of ends.
  std::vector<std::pair<cv::Vec3d, cv::Vec3d>> lines;
};

/// The thesis's room (three walls, floor, ceiling, a table) made matchable for stereo:
/// each surface has its own seeded high-contrast random texture (1 cm texels on the
/// walls, 5 mm on the boxes and table), dark straight stripes on the walls and floor,
/// a table whose top is textured and two boxes whose faces toward the left camera are
/// at 1.0 m and 2.0 m. World frame: z up, the left camera 1.2 m above the floor looking
/// along +y. Deterministic in seed.
Scene makeRoomScene(unsigned seed, RoomTruth* truth);

}  // namespace rig
}  // namespace servosila_engineer
