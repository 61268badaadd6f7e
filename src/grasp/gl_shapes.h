// Shapes the grasp renderers share (renderer.cpp, robot_view.cpp). Internal.
#pragma once

namespace servosila_engineer
{
namespace grasp
{
namespace detail
{
/// glutSolidCube(1): a unit cube about the origin with a normal per face.
void solidCube();

}  // namespace detail
}  // namespace grasp
}  // namespace servosila_engineer
