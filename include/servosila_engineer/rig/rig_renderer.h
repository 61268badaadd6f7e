// The rendered rig's renderer (issue 21): draws a scene through a camera with lens
// distortion. An undistorted pinhole image, wider than the camera's field of view and
// supersampled, is drawn with OSMesa (in tiles); each output pixel is then the mean of
// supersample x supersample samples of it, each at its undistorted position (the inverse
// of the lens model, cv::undistortPoints or cv::fisheye::undistortPoints): a pixel
// integrates the light over its area, as a sensor's does. The depth (z in the camera's
// frame) comes from the GL depth buffer. ROS-free.
#pragma once

#include <opencv2/core.hpp>

#include <memory>
#include <string>

#include "servosila_engineer/rig/rig_camera.h"
#include "servosila_engineer/rig/rig_scene.h"

namespace servosila_engineer
{
namespace grasp
{
class GlContext;
}
namespace rig
{
struct RenderOptions
{
  int supersample = 3;         ///< samples a pixel along each axis, 1..8
  double near_m = 0.05;        ///< the GL near plane (m); nothing nearer is drawn
  double far_m = 50.0;         ///< the GL far plane (m)
  int tile = 2048;             ///< the GL context's size (pixels); the wide image is drawn in tiles
  double max_wide_mpix = 120;  ///< refuse a wide image bigger than this (megapixels)
};

struct RenderedView
{
  cv::Mat rgb;    ///< CV_8UC3, R G B order, camera.height x camera.width
  cv::Mat depth;  ///< CV_32FC1, z in the camera's optical frame (m) at each pixel's centre; 0 = nothing
};

class RigRenderer
{
public:
  explicit RigRenderer(const RenderOptions& options = RenderOptions());
  ~RigRenderer();
  RigRenderer(const RigRenderer&) = delete;
  RigRenderer& operator=(const RigRenderer&) = delete;

  /// Draws scene as camera sees it from camera_to_world. "" on success, else what is
  /// wrong (bad camera or scene, a lens whose field of view a pinhole cannot hold, a GL
  /// error). The maps from the lens model are kept for the last few cameras.
  std::string render(const Scene& scene, const CameraModel& camera, const Pose& camera_to_world, RenderedView* out);
  const RenderOptions& options() const { return options_; }
  /// The GL renderer's name, once a render has made the context ("" before).
  std::string describe() const;

private:
  struct Lens;
  std::string lensFor(const CameraModel& camera, const Lens** lens);
  std::string drawWide(const Scene& scene, const Lens& lens, const Pose& camera_to_world, cv::Mat* rgb,
                       cv::Mat* inv_depth);

  RenderOptions options_;
  std::unique_ptr<grasp::GlContext> context_;
  std::vector<std::unique_ptr<Lens>> lenses_;
};

}  // namespace rig
}  // namespace servosila_engineer
