// Shapes, GL state and read-back the grasp renderers share (renderer.cpp, robot_view.cpp). Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "servosila_engineer/grasp/renderer.h"

namespace servosila_engineer
{
namespace grasp
{
namespace detail
{
// The materials (GLfloat RGBA; shininess one GLfloat).
constexpr float kEnvAmbient[] = {0.7f, 0.7f, 0.7f, 0.1f};
constexpr float kEnvDiffuse[] = {1.0f, 1.0f, 1.0f, 0.1f};
constexpr float kSpecular[] = {1.0f, 1.0f, 1.0f, 1.0f};
constexpr float kShininess[] = {50.0f};
constexpr float kObject[] = {1.0f, 0.93f, 0.0f, 0.1f};

/// glutSolidCube(1): a unit cube about the origin with a normal per face.
void solidCube();

/// The quadrics of a standing cylinder or glass: unit height along z from the origin
/// (the caller scales and places them), drawn with culling off, then on again.
void standingQuadric(bool cylinder);

/// The current context's state for a scene: one light, smooth shading, the depth
/// test, back faces culled, the dark background, a width x height viewport.
void setUpSceneState(int width, int height);

/// Points *frame at the context's colour buffer (width x height, 4 bytes a pixel);
/// false (frame->data nullptr) if the context keeps it elsewhere.
bool frameInColourBuffer(const GlContext& context, int width, int height, RgbaFrame* frame);

/// Turns height rows of row_bytes each (as glReadPixels gives them: the bottom row
/// first) upside down.
void flipRows(std::size_t row_bytes, int height, std::vector<std::uint8_t>* rows);

}  // namespace detail
}  // namespace grasp
}  // namespace servosila_engineer
