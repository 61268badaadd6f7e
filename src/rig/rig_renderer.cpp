#include "servosila_engineer/rig/rig_renderer.h"

#include <GL/osmesa.h>
// osmesa.h brings GL/gl.h (and glext.h).

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "servosila_engineer/grasp/renderer.h"

namespace servosila_engineer
{
namespace rig
{
namespace
{
/// A pinhole image (OpenCV convention intrinsics, pixels).
struct WideImage
{
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
}  // namespace

/// A camera's lens, for the renderer: the wide pinhole image that holds its field of
/// view (OpenCV convention intrinsics) and the maps from the output's samples into it.
struct RigRenderer::Lens
{
  CameraModel camera;
  int supersample = 1;
  WideImage wide;              ///< holds the camera's field of view
  cv::Mat map_x, map_y;        ///< CV_32FC1, (s * height) x (s * width): wide pixel of each sample
  cv::Mat centre_x, centre_y;  ///< CV_32FC1, height x width: wide pixel of each output pixel's centre
};

namespace
{
// The output's samples, (u, v) = ((m + 0.5) / s - 0.5, (n + 0.5) / s - 0.5) for m < s * width,
// n < s * height, row-major; only those on the image's rim if rim.
std::vector<cv::Point2f> samples(const CameraModel& camera, int s, bool rim)
{
  std::vector<cv::Point2f> px;
  const int w = camera.width * s, h = camera.height * s;
  px.reserve(rim ? 2 * (w + h) : static_cast<std::size_t>(w) * h);
  for (int n = 0; n < h; ++n)
    for (int m = 0; m < w; ++m)
    {
      if (rim && n != 0 && n != h - 1 && m != 0)
        m = w - 1;  // skip to the row's last sample
      px.emplace_back(static_cast<float>((m + 0.5) / s - 0.5), static_cast<float>((n + 0.5) / s - 0.5));
    }
  return px;
}

void toMaps(const std::vector<cv::Point2f>& rays, int w, int h, double fx, double fy, double cx, double cy,
            cv::Mat* map_x, cv::Mat* map_y)
{
  map_x->create(h, w, CV_32FC1);
  map_y->create(h, w, CV_32FC1);
  for (int r = 0; r < h; ++r)
  {
    float* mx = map_x->ptr<float>(r);
    float* my = map_y->ptr<float>(r);
    for (int c = 0; c < w; ++c)
    {
      const cv::Point2f& q = rays[static_cast<std::size_t>(r) * w + c];
      mx[c] = static_cast<float>(fx * q.x + cx);
      my[c] = static_cast<float>(fy * q.y + cy);
    }
  }
}

// The world-to-eye matrix of GL (x right, y up, z backward) for a camera-to-world pose,
// column-major.
void modelView(const Pose& camera_to_world, double m[16])
{
  const Pose w2c = camera_to_world.inverse();
  const double flip[3] = {1, -1, -1};
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
      m[c * 4 + r] = flip[r] * w2c.R(r, c);
    m[12 + r] = flip[r] * w2c.t[r];
    m[r * 4 + 3] = 0;
  }
  m[15] = 1;
}

// The GL state the rig draws with: unlit, textured (modulated by each quad's shade),
// depth-tested, both faces, no dithering.
void setUpGl(const cv::Vec3b& background)
{
  glDisable(GL_LIGHTING);
  glDisable(GL_CULL_FACE);
  glDisable(GL_DITHER);
  glDisable(GL_BLEND);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glEnable(GL_TEXTURE_2D);
  glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
  glHint(GL_PERSPECTIVE_CORRECTION_HINT, GL_NICEST);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glClearColor(background[0] / 255.0f, background[1] / 255.0f, background[2] / 255.0f, 1.0f);
}

std::vector<GLuint> uploadTextures(const Scene& scene)
{
  std::vector<GLuint> ids(scene.textures.size());
  if (ids.empty())
    return ids;
  glGenTextures(static_cast<GLsizei>(ids.size()), ids.data());
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  for (std::size_t i = 0; i < ids.size(); ++i)
  {
    const Texture& t = scene.textures[i];
    cv::Mat rgb = t.rgb.isContinuous() ? t.rgb : t.rgb.clone();
    glBindTexture(GL_TEXTURE_2D, ids[i]);
    const GLint wrap = t.repeat ? GL_REPEAT : GL_CLAMP_TO_EDGE;
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, wrap);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, wrap);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, t.mipmap ? GL_LINEAR_MIPMAP_LINEAR : GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_GENERATE_MIPMAP, t.mipmap ? GL_TRUE : GL_FALSE);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, rgb.cols, rgb.rows, 0, GL_RGB, GL_UNSIGNED_BYTE, rgb.data);
  }
  return ids;
}

void drawQuads(const Scene& scene, const std::vector<GLuint>& ids)
{
  for (const Quad& q : scene.quads)
  {
    glBindTexture(GL_TEXTURE_2D, ids[static_cast<std::size_t>(q.texture)]);
    const GLfloat s = static_cast<GLfloat>(q.shade);
    glColor3f(s, s, s);
    glBegin(GL_QUADS);
    for (int k = 0; k < 4; ++k)
    {
      glTexCoord2d(q.uv[k][0], q.uv[k][1]);
      glVertex3d(q.p[k][0], q.p[k][1], q.p[k][2]);
    }
    glEnd();
  }
}

// Inverse depth at (x, y) of the wide image: bilinear where the four neighbours are one
// surface, else the nearest (no depth is blended across an occluding edge). 0 = nothing.
float sampleInverseDepth(const cv::Mat& inv, float x, float y)
{
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= inv.cols || y0 + 1 >= inv.rows)
    return 0.0f;
  const float a = inv.at<float>(y0, x0), b = inv.at<float>(y0, x0 + 1), c = inv.at<float>(y0 + 1, x0),
              d = inv.at<float>(y0 + 1, x0 + 1);
  const float lo = std::min(std::min(a, b), std::min(c, d)), hi = std::max(std::max(a, b), std::max(c, d));
  const float fx = x - x0, fy = y - y0;
  if (lo <= 0.0f || hi - lo > 0.01f * hi)
  {
    const int nx = fx < 0.5f ? x0 : x0 + 1, ny = fy < 0.5f ? y0 : y0 + 1;
    return inv.at<float>(ny, nx);
  }
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}
// Draws the tile (pixels of the wide image) and reads it back into rgb and inv_depth
// (1 / z, 0 where nothing was drawn). The tile is an off-axis frustum of the wide pinhole
// image: pixel (u, v)'s centre is GL's window point (u + 0.5, height - v - 0.5).
std::string drawTile(const Scene& scene, const std::vector<GLuint>& ids, const WideImage& wide,
                     const Pose& camera_to_world, const cv::Rect& tile, const RenderOptions& o, cv::Mat* rgb,
                     cv::Mat* inv_depth)
{
  const double n = o.near_m, f = o.far_m, cx = wide.cx - tile.x, cy = wide.cy - tile.y;
  setUpGl(scene.background);
  glViewport(0, 0, tile.width, tile.height);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glFrustum(-(cx + 0.5) / wide.fx * n, (tile.width - 0.5 - cx) / wide.fx * n, -(tile.height - 0.5 - cy) / wide.fy * n,
            (cy + 0.5) / wide.fy * n, n, f);
  glMatrixMode(GL_MODELVIEW);
  double m[16];
  modelView(camera_to_world, m);
  glLoadMatrixd(m);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  drawQuads(scene, ids);
  glFinish();
  std::vector<std::uint8_t> colour(static_cast<std::size_t>(tile.width) * tile.height * 3);
  std::vector<float> depth(static_cast<std::size_t>(tile.width) * tile.height);
  glReadPixels(0, 0, tile.width, tile.height, GL_RGB, GL_UNSIGNED_BYTE, colour.data());
  glReadPixels(0, 0, tile.width, tile.height, GL_DEPTH_COMPONENT, GL_FLOAT, depth.data());
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR)
    return "GL error " + std::to_string(err) + " while drawing the rig's scene";
  // GL's rows are bottom first.
  for (int r = 0; r < tile.height; ++r)
  {
    const std::size_t gl_row = static_cast<std::size_t>(tile.height - 1 - r) * tile.width;
    std::copy_n(colour.data() + gl_row * 3, static_cast<std::size_t>(tile.width) * 3,
                rgb->ptr<std::uint8_t>(tile.y + r) + static_cast<std::size_t>(tile.x) * 3);
    float* out = inv_depth->ptr<float>(tile.y + r) + tile.x;
    for (int c = 0; c < tile.width; ++c)
    {
      const double d = depth[gl_row + c];
      // Window depth d in [0, 1] back to eye distance z: z = 2nf / (f + n - (2d - 1)(f - n)).
      out[c] = d >= 1.0 ? 0.0f : static_cast<float>((f + n - (2.0 * d - 1.0) * (f - n)) / (2.0 * n * f));
    }
  }
  return std::string();
}
}  // namespace

RigRenderer::RigRenderer(const RenderOptions& options) : options_(options) {}

RigRenderer::~RigRenderer() = default;

std::string RigRenderer::describe() const
{
  return context_ ? context_->describe() : std::string();
}

std::string RigRenderer::lensFor(const CameraModel& camera, const Lens** out)
{
  for (const auto& l : lenses_)
    if (l->camera == camera && l->supersample == options_.supersample)
    {
      *out = l.get();
      return std::string();
    }
  const int s = options_.supersample;
  // The rim first (cheap): a field of view no pinhole image can hold fails here.
  std::vector<cv::Point2f> rays;
  std::string e = undistortToNormalized(camera, samples(camera, s, true), &rays);
  if (e.empty())
  {
    std::vector<cv::Point2f> rim = rays;
    e = undistortToNormalized(camera, samples(camera, s, false), &rays);
    rays.insert(rays.end(), rim.begin(), rim.end());  // the box holds both
  }
  if (!e.empty())
    return e;
  float x0 = std::numeric_limits<float>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const auto& q : rays)
  {
    x0 = std::min(x0, q.x);
    x1 = std::max(x1, q.x);
    y0 = std::min(y0, q.y);
    y1 = std::max(y1, q.y);
  }
  auto lens = std::make_unique<Lens>();
  lens->camera = camera;
  lens->supersample = s;
  WideImage& wide = lens->wide;
  wide.fx = s * camera.fx;
  wide.fy = s * camera.fy;
  const int margin = 3;
  const double w = std::ceil((x1 - x0) * wide.fx) + 2 * margin + 1, h = std::ceil((y1 - y0) * wide.fy) + 2 * margin + 1;
  if (!(w * h <= options_.max_wide_mpix * 1e6) || !(w <= 32768 && h <= 32768))
    return "the lens's field of view needs a pinhole image of " + std::to_string(static_cast<long>(w)) + "x" +
           std::to_string(static_cast<long>(h)) + " pixels at supersample " + std::to_string(s) +
           ", more than RenderOptions::max_wide_mpix allows";
  wide.width = static_cast<int>(w);
  wide.height = static_cast<int>(h);
  wide.cx = -x0 * wide.fx + margin;
  wide.cy = -y0 * wide.fy + margin;
  toMaps(rays, camera.width * s, camera.height * s, wide.fx, wide.fy, wide.cx, wide.cy, &lens->map_x, &lens->map_y);
  std::vector<cv::Point2f> px, centres;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u)
      px.emplace_back(static_cast<float>(u), static_cast<float>(v));
  if (!(e = undistortToNormalized(camera, px, &centres)).empty())
    return e;
  toMaps(centres, camera.width, camera.height, wide.fx, wide.fy, wide.cx, wide.cy, &lens->centre_x, &lens->centre_y);
  if (lenses_.size() >= 4)
    lenses_.erase(lenses_.begin());
  lenses_.push_back(std::move(lens));
  *out = lenses_.back().get();
  return std::string();
}

std::string RigRenderer::render(const Scene& scene, const CameraModel& camera, const Pose& camera_to_world,
                                RenderedView* out)
{
  if (options_.supersample < 1 || options_.supersample > 8)
    return "RenderOptions::supersample must be 1..8";
  if (!(options_.near_m > 0 && options_.far_m > options_.near_m) || options_.tile < 16 || options_.tile > 8192)
    return "RenderOptions: need 0 < near_m < far_m and a tile of 16..8192 pixels";
  std::string e = scene.validate();
  if (!e.empty())
    return e;
  const Lens* lens = nullptr;
  if (!(e = lensFor(camera, &lens)).empty())
    return e;
  cv::Mat wide_rgb, wide_inv;
  if (!(e = drawWide(scene, *lens, camera_to_world, &wide_rgb, &wide_inv)).empty())
    return e;
  const cv::Vec3b bg = scene.background;
  cv::Mat super;
  cv::remap(wide_rgb, super, lens->map_x, lens->map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(bg[0], bg[1], bg[2]));
  cv::resize(super, out->rgb, cv::Size(camera.width, camera.height), 0, 0, cv::INTER_AREA);
  out->depth.create(camera.height, camera.width, CV_32FC1);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u)
    {
      const float inv = sampleInverseDepth(wide_inv, lens->centre_x.at<float>(v, u), lens->centre_y.at<float>(v, u));
      out->depth.at<float>(v, u) = inv > 0 ? 1.0f / inv : 0.0f;
    }
  return std::string();
}

std::string RigRenderer::drawWide(const Scene& scene, const Lens& lens, const Pose& camera_to_world, cv::Mat* rgb,
                                  cv::Mat* inv_depth)
{
  std::string e;
  if (!context_)
  {
    context_ = grasp::createOsMesaContext(options_.tile, options_.tile, &e);
    if (!context_)
      return e;
  }
  if (!(e = context_->makeCurrent()).empty())
    return e;
  const WideImage& wide = lens.wide;
  rgb->create(wide.height, wide.width, CV_8UC3);
  inv_depth->create(wide.height, wide.width, CV_32FC1);
  const std::vector<GLuint> ids = uploadTextures(scene);
  for (int y = 0; y < wide.height && e.empty(); y += options_.tile)
    for (int x = 0; x < wide.width && e.empty(); x += options_.tile)
    {
      const cv::Rect tile(x, y, std::min(options_.tile, wide.width - x), std::min(options_.tile, wide.height - y));
      e = drawTile(scene, ids, wide, camera_to_world, tile, options_, rgb, inv_depth);
    }
  if (!ids.empty())
    glDeleteTextures(static_cast<GLsizei>(ids.size()), ids.data());
  return e;
}

}  // namespace rig
}  // namespace servosila_engineer
