#include "servosila_engineer/rig/rig_scene.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace servosila_engineer
{
namespace rig
{
namespace
{
constexpr double kPi = 3.14159265358979323846;
constexpr int kTexelsPerSquare = 16;

double deg(double d)
{
  return d * kPi / 180.0;
}

// A quad from its first corner and two edges (m); texture coordinates (0,0) at the first
// corner, u along edge_u, v along edge_v, scaled by repeats.
void addQuad(Scene* scene, const cv::Vec3d& origin, const cv::Vec3d& edge_u, const cv::Vec3d& edge_v, int texture,
             double shade, const cv::Vec2d& repeats = cv::Vec2d(1, 1))
{
  Quad q;
  q.p[0] = origin;
  q.p[1] = origin + edge_u;
  q.p[2] = origin + edge_u + edge_v;
  q.p[3] = origin + edge_v;
  q.uv[0] = cv::Vec2d(0, 0);
  q.uv[1] = cv::Vec2d(repeats[0], 0);
  q.uv[2] = cv::Vec2d(repeats[0], repeats[1]);
  q.uv[3] = cv::Vec2d(0, repeats[1]);
  q.texture = texture;
  q.shade = shade;
  scene->quads.push_back(q);
}

// High-contrast random texture: fine random texels mixed with coarser blobs, tinted.
cv::Mat randomTexture(cv::RNG& rng, int cols, int rows, const cv::Vec3d& tint)
{
  cv::Mat fine(rows, cols, CV_32F), coarse_small(std::max(2, rows / 6), std::max(2, cols / 6), CV_32F), coarse;
  rng.fill(fine, cv::RNG::UNIFORM, 0.0, 1.0);
  rng.fill(coarse_small, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::resize(coarse_small, coarse, fine.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat rgb(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
    {
      const double v =
          0.12 +
          0.88 *
              std::min(1.0, std::max(0.0, 1.4 * (0.55 * fine.at<float>(r, c) + 0.45 * coarse.at<float>(r, c)) - 0.2));
      rgb.at<cv::Vec3b>(r, c) =
          cv::Vec3b(cv::saturate_cast<uchar>(255 * v * tint[0]), cv::saturate_cast<uchar>(255 * v * tint[1]),
                    cv::saturate_cast<uchar>(255 * v * tint[2]));
    }
  return rgb;
}

int addTexture(Scene* scene, const cv::Mat& rgb, bool mipmap, bool repeat)
{
  Texture t;
  t.rgb = rgb;
  t.mipmap = mipmap;
  t.repeat = repeat;
  scene->textures.push_back(t);
  return static_cast<int>(scene->textures.size()) - 1;
}

// A wall of size_u x size_v metres (origin its top-left corner seen from inside, the
// edges along its width and down its height), textured at 1 cm texels.
int addWall(Scene* scene, cv::RNG& rng, const cv::Vec3d& origin, const cv::Vec3d& edge_u, const cv::Vec3d& edge_v,
            const cv::Vec3d& tint, double shade, cv::Mat* texture_out = nullptr)
{
  const double texel = 0.01;
  const int cols = static_cast<int>(std::lround(cv::norm(edge_u) / texel));
  const int rows = static_cast<int>(std::lround(cv::norm(edge_v) / texel));
  cv::Mat tex = randomTexture(rng, cols, rows, tint);
  if (texture_out)
    *texture_out = tex;
  const int id = addTexture(scene, tex, true, false);
  addQuad(scene, origin, edge_u, edge_v, id, shade);
  return id;
}

// A dark stripe painted on a wall's texture, from texel rectangle r (1 cm texels).
void stripe(Scene* scene, int texture, const cv::Rect& r)
{
  cv::rectangle(scene->textures[texture].rgb, r, cv::Scalar(12, 12, 12), cv::FILLED);
}

void boxLines(const cv::Vec3d& mn, const cv::Vec3d& mx, RoomTruth* truth)
{
  // The front face's vertical and horizontal edges (the face toward the camera, y = mn[1]).
  truth->lines.push_back({cv::Vec3d(mn[0], mn[1], mn[2]), cv::Vec3d(mn[0], mn[1], mx[2])});
  truth->lines.push_back({cv::Vec3d(mx[0], mn[1], mn[2]), cv::Vec3d(mx[0], mn[1], mx[2])});
  truth->lines.push_back({cv::Vec3d(mn[0], mn[1], mx[2]), cv::Vec3d(mx[0], mn[1], mx[2])});
}

void addRoomWalls(Scene* scene, cv::RNG& rng, RoomTruth* truth)
{
  const double x0 = -2.5, x1 = 2.5, y0 = -1.0, y1 = 4.5, z1 = 2.6;
  // Back wall (seen from the camera: left to right, top to bottom), with straight stripes.
  const int back = addWall(scene, rng, cv::Vec3d(x0, y1, z1), cv::Vec3d(x1 - x0, 0, 0), cv::Vec3d(0, 0, -z1),
                           cv::Vec3d(0.95, 0.9, 0.8), 1.0);
  stripe(scene, back, cv::Rect(0, 160, 500, 5));  // z = 1.00 .. 0.95
  stripe(scene, back, cv::Rect(0, 80, 500, 4));   // z = 1.80 .. 1.76
  stripe(scene, back, cv::Rect(410, 0, 5, 260));  // x = 1.60 .. 1.65
  cv::line(scene->textures[back].rgb, cv::Point(40, 250), cv::Point(300, 10), cv::Scalar(12, 12, 12), 5, cv::LINE_AA);
  truth->lines.push_back({cv::Vec3d(x0, y1, 1.0), cv::Vec3d(x1, y1, 1.0)});
  truth->lines.push_back({cv::Vec3d(x0, y1, 0.95), cv::Vec3d(x1, y1, 0.95)});
  truth->lines.push_back({cv::Vec3d(1.6, y1, 0), cv::Vec3d(1.6, y1, z1)});
  // Side walls, floor, ceiling and the wall behind the camera.
  const int left = addWall(scene, rng, cv::Vec3d(x0, y0, z1), cv::Vec3d(0, y1 - y0, 0), cv::Vec3d(0, 0, -z1),
                           cv::Vec3d(0.8, 0.9, 1.0), 0.85);
  const int right = addWall(scene, rng, cv::Vec3d(x1, y1, z1), cv::Vec3d(0, y0 - y1, 0), cv::Vec3d(0, 0, -z1),
                            cv::Vec3d(1.0, 0.85, 0.8), 0.8);
  for (int k = 1; k <= 4; ++k)
  {
    stripe(scene, left, cv::Rect(k * 110, 0, 4, 260));
    stripe(scene, right, cv::Rect(k * 110, 0, 4, 260));
  }
  const int floor = addWall(scene, rng, cv::Vec3d(x0, y0, 0), cv::Vec3d(x1 - x0, 0, 0), cv::Vec3d(0, y1 - y0, 0),
                            cv::Vec3d(0.9, 0.8, 0.7), 0.9);
  for (int k = 1; k <= 4; ++k)
    stripe(scene, floor, cv::Rect(k * 100 - 2, 0, 4, 550));
  addWall(scene, rng, cv::Vec3d(x0, y0, z1), cv::Vec3d(x1 - x0, 0, 0), cv::Vec3d(0, y1 - y0, 0),
          cv::Vec3d(0.9, 0.9, 0.9), 0.95);  // ceiling
  addWall(scene, rng, cv::Vec3d(x1, y0, z1), cv::Vec3d(x0 - x1, 0, 0), cv::Vec3d(0, 0, -z1), cv::Vec3d(0.8, 0.8, 0.8),
          0.8);  // behind the camera
}
}  // namespace

std::string Scene::validate() const
{
  for (std::size_t i = 0; i < textures.size(); ++i)
    if (textures[i].rgb.empty() || textures[i].rgb.type() != CV_8UC3)
      return "texture " + std::to_string(i) + " is not a non-empty CV_8UC3 image";
  for (std::size_t i = 0; i < quads.size(); ++i)
    if (quads[i].texture < 0 || quads[i].texture >= static_cast<int>(textures.size()))
      return "quad " + std::to_string(i) + " names texture " + std::to_string(quads[i].texture) + " of " +
             std::to_string(textures.size());
  return std::string();
}

void addBox(Scene* scene, const Pose& pose, const cv::Vec3d& mn, const cv::Vec3d& mx, int texture, double texel_m)
{
  const cv::Mat& tex = scene->textures[texture].rgb;
  const double su = 1.0 / (texel_m * tex.cols), sv = 1.0 / (texel_m * tex.rows);
  const cv::Vec3d e[3] = {pose.R * cv::Vec3d(mx[0] - mn[0], 0, 0), pose.R * cv::Vec3d(0, mx[1] - mn[1], 0),
                          pose.R * cv::Vec3d(0, 0, mx[2] - mn[2])};
  const double len[3] = {mx[0] - mn[0], mx[1] - mn[1], mx[2] - mn[2]};
  const cv::Vec3d o = pose.apply(mn);
  // Faces at the min corner (ends of the two edges from it), then the opposite ones.
  const double shade[6] = {0.9, 1.0, 0.8, 0.75, 0.95, 0.85};
  int k = 0;
  for (int a = 0; a < 3; ++a)
  {
    const int b = (a + 1) % 3, c = (a + 2) % 3;  // the face spanned by edges b and c, normal along a
    const cv::Vec2d rep(len[b] * su, len[c] * sv);
    addQuad(scene, o, e[b], e[c], texture, shade[k++], rep);
    addQuad(scene, o + e[a], e[b], e[c], texture, shade[k++], rep);
  }
}

std::string BoardSpec::validate() const
{
  if (cols < 2 || rows < 2 || cols > 64 || rows > 64)
    return "board inner corners must be 2..64 each way";
  if (!(square > 0 && square < 10) || !(border >= 0 && border < 10))
    return "board square must be in (0, 10) m and its border in [0, 10) m";
  return std::string();
}

std::vector<cv::Point3d> boardCorners(const BoardSpec& board)
{
  std::vector<cv::Point3d> out;
  for (int j = 0; j < board.rows; ++j)
    for (int i = 0; i < board.cols; ++i)
      out.emplace_back(i * board.square, j * board.square, 0.0);
  return out;
}

std::vector<cv::Point3d> boardOutline(const BoardSpec& board)
{
  const int bt = static_cast<int>(std::lround(board.border / board.square * kTexelsPerSquare));
  const double b = board.square + bt * board.square / kTexelsPerSquare;
  const double x0 = -b, y0 = -b, x1 = board.cols * board.square + b - board.square,
               y1 = board.rows * board.square + b - board.square;
  return {{x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0}};
}

Scene makeBoardScene(const BoardSpec& board, const Pose& board_pose)
{
  // Texels: the border (whole texels), then (cols + 1) x (rows + 1) squares of 16.
  const int p = kTexelsPerSquare, bt = static_cast<int>(std::lround(board.border / board.square * p));
  const int w = (board.cols + 1) * p + 2 * bt, h = (board.rows + 1) * p + 2 * bt;
  cv::Mat tex(h, w, CV_8UC3, cv::Scalar(230, 230, 230));
  for (int r = bt; r < h - bt; ++r)
    for (int c = bt; c < w - bt; ++c)
      if (((c - bt) / p + (r - bt) / p) % 2 == 0)
        tex.at<cv::Vec3b>(r, c) = cv::Vec3b(25, 25, 25);
  Scene scene;
  addTexture(&scene, tex, false, false);
  const std::vector<cv::Point3d> o = boardOutline(board);
  Quad q;
  const cv::Vec2d uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int k = 0; k < 4; ++k)
  {
    q.p[k] = board_pose.apply(cv::Vec3d(o[k].x, o[k].y, o[k].z));
    q.uv[k] = uv[k];
  }
  scene.quads.push_back(q);
  return scene;
}

StereoRig labStereoRig()
{
  StereoRig rig;
  rig.left.fx = 340.6;
  rig.left.fy = 340.1;
  rig.left.cx = 371.2;
  rig.left.cy = 239.6;
  rig.left.d = {-0.052, 0.0081, 3.1e-4, -2.2e-4, 0.0};
  rig.right.fx = 339.4;
  rig.right.fy = 339.0;
  rig.right.cx = 373.1;
  rig.right.cy = 241.3;
  rig.right.d = {-0.049, 0.0076, -1.8e-4, 2.7e-4, 0.0};
  rig.baseline = 0.218;
  rig.right_to_left = Pose::fromRpy(deg(0.08), deg(-0.15), deg(0.25), cv::Vec3d(rig.baseline, 0, 0));
  return rig;
}

CameraModel wideAngleCamera()
{
  CameraModel c;
  c.fx = 380.0;
  c.fy = 380.0;
  c.cx = 372.4;
  c.cy = 239.1;
  c.model = DistortionModel::kEquidistant;
  c.d = {0.021, -0.0062, 0.0013, -0.0002};
  return c;
}

std::string stereoTruth(const StereoRig& rig, CameraInfo* left, CameraInfo* right)
{
  std::string e = rig.left.validate();
  if (e.empty())
    e = rig.right.validate();
  if (!e.empty())
    return e;
  if (cv::norm(rig.right_to_left.t - cv::Vec3d(rig.baseline, 0, 0)) > 1e-12 || !(rig.baseline > 0))
    return "the right camera must be baseline (> 0) m along the left camera's x axis";
  *left = monoCameraInfo(rig.left, "left");
  *right = monoCameraInfo(rig.right, "right");
  const double f = rig.left.fy;
  const cv::Matx34d p(f, 0, rig.left.cx, 0, 0, f, rig.left.cy, 0, 0, 0, 1, 0);
  left->R = cv::Matx33d::eye();
  left->P = p;
  right->R = rig.right_to_left.R;
  right->P = p;
  right->P(0, 3) = -f * rig.baseline;
  return std::string();
}

Scene makeRoomScene(unsigned seed, RoomTruth* truth)
{
  Scene scene;
  cv::RNG rng(0x5e7a5117ULL ^ seed);
  *truth = RoomTruth();
  // The left camera, 1.2 m up, looking along +y (optical x = world x, y = -z, z = y).
  truth->left_camera.R = cv::Matx33d(1, 0, 0, 0, 0, 1, 0, -1, 0);
  truth->left_camera.t = cv::Vec3d(0, 0, 1.2);
  addRoomWalls(&scene, rng, truth);
  // Boxes on the floor, their faces toward the camera at y = 1.0 and 2.0 (z in the camera).
  const int box_tex = addTexture(&scene, randomTexture(rng, 120, 120, cv::Vec3d(1.0, 0.7, 0.5)), true, true);
  const int box2_tex = addTexture(&scene, randomTexture(rng, 120, 120, cv::Vec3d(0.6, 0.8, 1.0)), true, true);
  const cv::Vec3d near_min(-0.8, truth->near_face_z, 0), near_max(-0.42, truth->near_face_z + 0.3, 1.5);
  const cv::Vec3d far_min(-0.2, truth->far_face_z, 0), far_max(0.15, truth->far_face_z + 0.4, 1.6);
  addBox(&scene, Pose(), near_min, near_max, box_tex, 0.005);
  addBox(&scene, Pose(), far_min, far_max, box2_tex, 0.005);
  const double h = truth->left_camera.t[2];
  truth->near_face_xy = cv::Vec4d(near_min[0], near_max[0], h - near_max[2], h - near_min[2]);
  truth->far_face_xy = cv::Vec4d(far_min[0], far_max[0], h - far_max[2], h - far_min[2]);
  boxLines(near_min, near_max, truth);
  boxLines(far_min, far_max, truth);
  // The table (the thesis's: a 0.9 m square top on four legs), top textured.
  const int table_tex = addTexture(&scene, randomTexture(rng, 180, 180, cv::Vec3d(0.9, 1.0, 0.7)), true, true);
  const int leg_tex = addTexture(&scene, randomTexture(rng, 40, 40, cv::Vec3d(0.5, 0.5, 0.5)), true, true);
  const double tx0 = 0.7, ty0 = 2.3, top = 0.45;
  addBox(&scene, Pose(), cv::Vec3d(tx0, ty0, top - 0.03), cv::Vec3d(tx0 + 0.9, ty0 + 0.9, top), table_tex, 0.005);
  truth->table_top_y = h - top;  // the camera looks along +y: world y is its z, world x its x
  truth->table_top_xz = cv::Vec4d(tx0, tx0 + 0.9, ty0, ty0 + 0.9);
  for (int k = 0; k < 4; ++k)
  {
    const int col = k % 2, row = k / 2;  // the leg's corner of the top
    const double lx = tx0 + 0.02 + col * 0.82, ly = ty0 + 0.02 + row * 0.82;
    addBox(&scene, Pose(), cv::Vec3d(lx, ly, 0), cv::Vec3d(lx + 0.04, ly + 0.04, top - 0.03), leg_tex, 0.005);
  }
  truth->lines.push_back({cv::Vec3d(tx0, ty0, top), cv::Vec3d(tx0 + 0.9, ty0, top)});
  scene.background = cv::Vec3b(0, 0, 0);
  return scene;
}

}  // namespace rig
}  // namespace servosila_engineer
