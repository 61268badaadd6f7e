// Board poses spread over the image for a well-posed calibration.
#include <opencv2/core.hpp>

#include <cmath>

#include "servosila_engineer/rig/rig_scene.h"

namespace servosila_engineer
{
namespace rig
{
namespace
{
constexpr double kPi = 3.14159265358979323846;

// Whether the board at board_to_rig is well inside camera's image and faces it.
bool boardFits(const BoardSpec& board, const RigCamera& camera, const Pose& board_to_rig)
{
  const Pose board_to_camera = camera.pose.inverse() * board_to_rig;
  // The camera must be on the board's face side (-z of the board), within 65 degrees.
  const cv::Vec3d eye = board_to_camera.inverse().t;  // the camera's origin in the board's frame
  const cv::Vec3d centre((board.cols - 1) * board.square / 2, (board.rows - 1) * board.square / 2, 0);
  const cv::Vec3d view = eye - centre;
  if (!(-view[2] > std::cos(65.0 * kPi / 180.0) * cv::norm(view)))
    return false;
  const int margins[2] = {20, 3};
  const std::vector<cv::Point3d> sets[2] = {boardCorners(board), boardOutline(board)};
  for (int s = 0; s < 2; ++s)
  {
    std::vector<cv::Point3d> in_camera;
    for (const auto& p : sets[s])
    {
      const cv::Vec3d q = board_to_camera.apply(cv::Vec3d(p.x, p.y, p.z));
      if (q[2] < 0.2)
        return false;
      in_camera.emplace_back(q[0], q[1], q[2]);
    }
    std::vector<cv::Point2d> px;
    if (!projectPoints(camera.model, in_camera, &px).empty())
      return false;
    const double m = margins[s];
    for (const auto& u : px)
      if (!(u.x >= m && u.y >= m && u.x <= camera.model.width - 1 - m && u.y <= camera.model.height - 1 - m))
        return false;
  }
  return true;
}

// A candidate: the board's centre on the first camera's ray through its image point
// (fu, fv) (fractions of the image) at distance d, tilted and rolled (rad).
Pose candidate(const BoardSpec& board, const RigCamera& first, double fu, double fv, double d, double tilt_x,
               double tilt_y, double roll)
{
  const CameraModel& m = first.model;
  std::vector<cv::Point2f> px{
      cv::Point2f(static_cast<float>(fu * (m.width - 1)), static_cast<float>(fv * (m.height - 1)))};
  std::vector<cv::Point2f> n;
  cv::Vec3d ray(0, 0, 1);
  if (undistortToNormalized(m, px, &n, 0.05).empty())
    ray = cv::Vec3d(n[0].x, n[0].y, 1.0);
  const cv::Vec3d centre_cam = ray * (d / cv::norm(ray));
  Pose tilt = Pose::fromRpy(tilt_x, tilt_y, roll, cv::Vec3d(0, 0, 0));
  const cv::Vec3d centre_board((board.cols - 1) * board.square / 2, (board.rows - 1) * board.square / 2, 0);
  Pose board_to_camera;
  board_to_camera.R = tilt.R;
  board_to_camera.t = centre_cam - tilt.R * centre_board;
  return first.pose * board_to_camera;
}
}  // namespace

std::string boardViews(const BoardSpec& board, const std::vector<RigCamera>& cameras, int n, unsigned seed,
                       std::vector<Pose>* board_poses)
{
  std::string e = board.validate();
  if (!e.empty())
    return e;
  if (cameras.empty())
    return "boardViews needs a camera";
  for (const auto& c : cameras)
    if (!(e = c.model.validate()).empty())
      return e;
  if (n < 1 || n > 10000)
    return "boardViews: the number of views must be 1..10000";
  board_poses->clear();
  cv::RNG rng(0xb0a2d5ULL + seed);
  const double deg = kPi / 180.0;
  for (int i = 0; i < n; ++i)
  {
    // Positions on a 4 x 3 grid over the image, visited in a scrambled order.
    const int cell = (i * 5) % 12, cell_u = cell % 4, cell_v = cell / 4;
    bool found = false;
    for (int attempt = 0; attempt < 400 && !found; ++attempt)
    {
      const double shrink = 1.0 - attempt / 500.0;  // later attempts move toward the centre
      const double fu = 0.5 + shrink * ((cell_u + 0.5) / 4.0 - 0.5 + rng.uniform(-0.08, 0.08));
      const double fv = 0.5 + shrink * ((cell_v + 0.5) / 3.0 - 0.5 + rng.uniform(-0.08, 0.08));
      const double d = rng.uniform(0.45, 1.3);
      const double sx = (i % 2 ? 1 : -1), sy = ((i / 2) % 2 ? 1 : -1);
      const double tx = sx * rng.uniform(5.0, 45.0) * deg, ty = sy * rng.uniform(5.0, 45.0) * deg;
      const double roll = rng.uniform(-25.0, 25.0) * deg;
      const Pose p = candidate(board, cameras[0], fu, fv, d, tx, ty, roll);
      found = true;
      for (const auto& c : cameras)
        found = found && boardFits(board, c, p);
      if (found)
        board_poses->push_back(p);
    }
    if (!found)
      return "boardViews: no pose fits view " + std::to_string(i) + " (is the board too big for the image?)";
  }
  return std::string();
}

}  // namespace rig
}  // namespace servosila_engineer
