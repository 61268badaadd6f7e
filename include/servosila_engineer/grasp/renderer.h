// Off-screen rendering of the thesis's grasp scene (Appendix A of the thesis): a
// GL context behind a small interface (OSMesa today; an EGL surfaceless context can
// take its place, as Mesa has dropped OSMesa upstream) and the scene drawn with
// the thesis's projection, camera, light and materials. ROS-free.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "servosila_engineer/grasp/scene.h"

namespace servosila_engineer
{
namespace grasp
{
/// An off-screen GL 1.x (compatibility) context with a colour and a 24-bit depth buffer.
class GlContext
{
public:
  virtual ~GlContext() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  /// Makes the context current on the calling thread; "" on success.
  virtual std::string makeCurrent() = 0;
  /// What the context's renderer is ("llvmpipe (LLVM 15.0.6, 256 bits)").
  virtual std::string describe() const = 0;
  /// The colour buffer in memory (R, G, B, A bytes, top row first, width * 4 bytes a
  /// row), complete after glFinish; nullptr if the context keeps it elsewhere, and the
  /// renderer then reads it back with glReadPixels.
  virtual const std::uint8_t* colourBuffer() const { return nullptr; }
};

/// A rendered frame: 4 bytes a pixel (R, G, B, A), top row first. Valid until the
/// renderer draws again.
struct RgbaFrame
{
  const std::uint8_t* data = nullptr;
  int width = 0, height = 0;
  std::size_t stride = 0;  ///< bytes a row
};

/// The frame as packed RGB, top row first: width * height * 3 bytes into out.
void rgbaToRgb(const RgbaFrame& frame, std::uint8_t* out);

/// An OSMesa context (OSMesaCreateContextAttribs, RGBA, 24-bit depth, compatibility
/// profile) of width x height; nullptr and *error if OSMesa refuses.
std::unique_ptr<GlContext> createOsMesaContext(int width, int height, std::string* error);

class SceneRenderer
{
public:
  /// Default: the thesis's 900 x 600 window.
  explicit SceneRenderer(std::unique_ptr<GlContext> context);
  /// OSMesa at width x height; check ok() (and error()) before use.
  SceneRenderer(int width = 900, int height = 600);

  bool ok() const { return context_ != nullptr && error_.empty(); }
  const std::string& error() const { return error_; }
  int width() const;
  int height() const;
  const GlContext* context() const { return context_.get(); }

  /// Draws the scene with the object, and the gripper at *gripper if given, and
  /// reads it back as packed RGB, top row first (width * height * 3 bytes). "" on
  /// success.
  std::string render(const SceneObject& object, const GripperPose* gripper, std::vector<std::uint8_t>* rgb);
  /// The same frame without a copy where the context allows it (OSMesa renders into
  /// memory the renderer owns): what the dataset loop uses.
  std::string renderRgba(const SceneObject& object, const GripperPose* gripper, RgbaFrame* frame);

private:
  std::string draw(const SceneObject& object, const GripperPose* gripper);
  std::string setUp();
  std::unique_ptr<GlContext> context_;
  std::string error_;
  std::vector<std::uint8_t> rows_;
};

}  // namespace grasp
}  // namespace servosila_engineer
