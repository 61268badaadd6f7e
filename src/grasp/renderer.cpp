#include "servosila_engineer/grasp/renderer.h"

#include "gl_shapes.h"

#include <GL/osmesa.h>
// osmesa.h before glu.h: it brings GL/gl.h.
#include <GL/glu.h>

#include <algorithm>
#include <cstring>

namespace servosila_engineer
{
namespace grasp
{
namespace
{
class OsMesaContext : public GlContext
{
public:
  OsMesaContext(OSMesaContext ctx, int w, int h) : ctx_(ctx), w_(w), h_(h), buffer_(static_cast<std::size_t>(w) * h * 4)
  {
  }
  ~OsMesaContext() override { OSMesaDestroyContext(ctx_); }
  int width() const override { return w_; }
  int height() const override { return h_; }
  std::string makeCurrent() override
  {
    if (!OSMesaMakeCurrent(ctx_, buffer_.data(), GL_UNSIGNED_BYTE, w_, h_))
      return "OSMesaMakeCurrent failed (" + std::to_string(w_) + "x" + std::to_string(h_) + ")";
    OSMesaPixelStore(OSMESA_Y_UP, 0);  // the buffer's first row is the top one
    return std::string();
  }
  const std::uint8_t* colourBuffer() const override { return buffer_.data(); }
  std::string describe() const override
  {
    const auto* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const auto* v = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    return std::string("OSMesa: ") + (r ? r : "?") + ", GL " + (v ? v : "?");
  }

private:
  OSMesaContext ctx_;
  int w_, h_;
  std::vector<std::uint8_t> buffer_;
};

}  // namespace

namespace detail
{
// glutSolidCube(1): a unit cube about the origin with a normal per face.
void solidCube()
{
  static const GLfloat n[6][3] = {{-1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  static const GLint f[6][4] = {{0, 1, 2, 3}, {3, 2, 6, 7}, {7, 6, 5, 4}, {4, 5, 1, 0}, {5, 6, 2, 1}, {7, 4, 0, 3}};
  GLfloat v[8][3];
  v[0][0] = v[1][0] = v[2][0] = v[3][0] = -0.5f;
  v[4][0] = v[5][0] = v[6][0] = v[7][0] = 0.5f;
  v[0][1] = v[1][1] = v[4][1] = v[5][1] = -0.5f;
  v[2][1] = v[3][1] = v[6][1] = v[7][1] = 0.5f;
  v[0][2] = v[3][2] = v[4][2] = v[7][2] = -0.5f;
  v[1][2] = v[2][2] = v[5][2] = v[6][2] = 0.5f;
  glBegin(GL_QUADS);
  for (int i = 5; i >= 0; --i)
  {
    glNormal3fv(n[i]);
    for (int k = 0; k < 4; ++k)
      glVertex3fv(v[f[i][k]]);
  }
  glEnd();
}

void standingQuadric(bool cylinder)
{
  glDisable(GL_CULL_FACE);
  GLUquadric* q = gluNewQuadric();
  if (cylinder)
  {
    gluCylinder(q, 1.0, 1.0, 1.0, 30, 30);
    gluDisk(q, 0.0, 1.0, 30, 30);
  }
  else
  {
    gluCylinder(q, 0.7, 0.5, 1.0, 30, 30);
    glTranslated(0, 0, 0.98);
    gluDisk(q, 0.0, 0.7, 30, 30);
  }
  gluDeleteQuadric(q);
  glEnable(GL_CULL_FACE);
}

void setUpSceneState(int width, int height)
{
  glEnable(GL_LIGHTING);
  glEnable(GL_LIGHT0);
  const GLfloat intensity[] = {0.7f, 0.7f, 0.7f, 0.1f};
  glLightfv(GL_LIGHT0, GL_DIFFUSE, intensity);
  glShadeModel(GL_SMOOTH);
  glDepthFunc(GL_LESS);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_NORMALIZE);
  // The scene's cubes are closed and seen from outside, so their back faces are
  // hidden, and culling them saves llvmpipe much of its work. (The thesis did not cull. Of the 1225
  // training images, 19 differ, each by a silhouette pixel where a back face's
  // fragment showed; no descriptor moves by more than 0.025.) The quadrics are open
  // tubes whose inside shows, so they are drawn with culling off.
  glEnable(GL_CULL_FACE);
  glClearColor(0.1f, 0.1f, 0.1f, 0.0f);
  glViewport(0, 0, width, height);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
}

bool frameInColourBuffer(const GlContext& context, int width, int height, RgbaFrame* frame)
{
  frame->width = width;
  frame->height = height;
  frame->stride = static_cast<std::size_t>(width) * 4;
  frame->data = context.colourBuffer();
  return frame->data != nullptr;
}

void flipRows(std::size_t row_bytes, int height, std::vector<std::uint8_t>* rows)
{
  for (int r = 0; r < height / 2; ++r)
    std::swap_ranges(rows->begin() + static_cast<long>(row_bytes * r),
                     rows->begin() + static_cast<long>(row_bytes * (r + 1)),
                     rows->begin() + static_cast<long>(row_bytes * (height - 1 - r)));
}

}  // namespace detail

namespace
{
using detail::kEnvAmbient;
using detail::kEnvDiffuse;
using detail::kObject;
using detail::kShininess;
using detail::kSpecular;
using detail::solidCube;

void gripperHand(double thick, double len)
{
  glPushMatrix();
  glTranslated(0, -len / 2.0, 0);
  glScaled(thick, len, thick);
  solidCube();
  glPopMatrix();
}

// Appendix A's gripper(0.05, 0.01, 0.05, 0.005, 0.05).
void gripper(double top_width, double top_thick, double top_height, double hand_thick, double hand_len)
{
  glPushMatrix();
  glScaled(top_width, top_thick, top_height);
  solidCube();
  glPopMatrix();
  const double distx = 0.8 * top_width / 2.0 - hand_thick / 2.0;
  const double distz = 0.8 * top_height / 2.0 - hand_thick / 2.0;
  glPushMatrix();
  glPushMatrix();
  glTranslated(0, hand_len / 2.0, 0);
  gripperHand(hand_thick * 2.0, hand_len / 2.0);
  glPopMatrix();
  glTranslated(distx, 0, 0);
  gripperHand(hand_thick, hand_len);
  glTranslated(-2 * distx, 0, -distz);
  gripperHand(hand_thick, hand_len);
  glTranslated(0, 0, 2 * distz);
  gripperHand(hand_thick, hand_len);
  glPopMatrix();
}

void wall(double thickness)
{
  glPushMatrix();
  glTranslated(2.5, 0, 2.5);
  glScaled(5.0, thickness, 5.0);
  solidCube();
  glPopMatrix();
}

void tableLeg(double thick, double len)
{
  glPushMatrix();
  glTranslated(0, len / 2, 0);
  glScaled(thick, len, thick);
  solidCube();
  glPopMatrix();
}

void table(double top_width, double top_thick, double leg_thick, double leg_len)
{
  glPushMatrix();
  glTranslated(0.1, 0.125, 0.1);
  glPushMatrix();
  glTranslated(0, leg_len, 0);
  glScaled(top_width, top_thick, top_width);
  solidCube();
  glPopMatrix();
  const double dist = 0.95 * top_width / 2.0 - leg_thick / 2.0;
  glPushMatrix();
  glTranslated(dist, 0, dist);
  tableLeg(leg_thick, leg_len);
  glTranslated(0, 0, -2 * dist);
  tableLeg(leg_thick, leg_len);
  glTranslated(-2 * dist, 0, 2 * dist);
  tableLeg(leg_thick, leg_len);
  glTranslated(0, 0, -2 * dist);
  tableLeg(leg_thick, leg_len);
  glPopMatrix();
  glPopMatrix();
}

// The projection, the light and the view, for a w x h image.
void placeCamera(int w, int h)
{
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  const double scr = 0.3, aspect = static_cast<double>(w) / h;
  glOrtho(-scr * aspect, scr * aspect, -scr, scr, -10, 100);
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  // As Appendix A: the light is placed before gluLookAt, so (2, 6, 3) is a direction
  // in eye coordinates.
  const GLfloat light_position[] = {2.0f, 6.0f, 3.0f, 0.0f};
  glLightfv(GL_LIGHT0, GL_POSITION, light_position);
  gluLookAt(2.0, 0.8, 2.0, 0.0, 0.3, 0.0, 0.0, 1.0, 0.0);
  glMaterialfv(GL_FRONT, GL_SPECULAR, kSpecular);
  glMaterialfv(GL_FRONT, GL_SHININESS, kShininess);
}

// The object on the table: a box, or a standing cylinder or glass.
void drawObject(const SceneObject& object)
{
  glPushMatrix();
  glMaterialfv(GL_FRONT, GL_DIFFUSE, kObject);
  glMaterialfv(GL_FRONT, GL_AMBIENT, kObject);
  const double y = objectCentreY(object);
  if (object.type == ObjectType::kBox)
  {
    glTranslated(object.x, y, object.z);
    glRotated(object.yaw, 0.0, 1.0, 0.0);
    glScaled(SceneObject::kBoxWidth, object.height, object.length);
    solidCube();
  }
  else
  {
    // Standing quadrics, drawn from their top (as Appendix A: rotated 90 about x).
    const bool cylinder = object.type == ObjectType::kCylinder;
    const double height = cylinder ? 0.10 : 0.08, scale = cylinder ? 0.015 : 0.025;
    glTranslated(object.x, kTableTop + height, object.z);
    glRotated(90, 1.0, 0.0, 0.0);
    glScaled(scale, scale, height);
    detail::standingQuadric(cylinder);
  }
  glPopMatrix();
}

// The three walls and the table.
void drawEnvironment()
{
  glMaterialfv(GL_FRONT, GL_DIFFUSE, kEnvDiffuse);
  glMaterialfv(GL_FRONT, GL_AMBIENT, kEnvAmbient);
  glPushMatrix();
  wall(0.25);
  glPopMatrix();
  glPushMatrix();
  glRotated(90, 0, 0.0, 1.0);
  wall(0.25);
  glPopMatrix();
  glPushMatrix();
  glRotated(-90, 1.0, 0, 0);
  wall(0.25);
  glPopMatrix();
  glPushMatrix();
  glTranslated(0.5, 0, 0.5);
  table(0.9, 0.02, 0.04, 0.3);
  glPopMatrix();
}

void drawGripper(const GripperPose& pose)
{
  glPushMatrix();
  glTranslated(pose.x, pose.y, pose.z);
  glRotated(pose.yaw, 0.0, 1.0, 0.0);
  glRotated(pose.roll, 1.0, 0.0, 0.0);
  glRotated(pose.pitch, 0.0, 0.0, 1.0);
  gripper(0.05, 0.01, 0.05, 0.005, 0.05);
  glPopMatrix();
}

}  // namespace

std::unique_ptr<GlContext> createOsMesaContext(int width, int height, std::string* error)
{
  if (width < 1 || height < 1 || width > 8192 || height > 8192)
  {
    *error = "OSMesa: size " + std::to_string(width) + "x" + std::to_string(height) + " is out of range 1..8192";
    return nullptr;
  }
  const int attribs[] = {OSMESA_FORMAT,
                         OSMESA_RGBA,
                         OSMESA_DEPTH_BITS,
                         24,
                         OSMESA_STENCIL_BITS,
                         0,
                         OSMESA_PROFILE,
                         OSMESA_COMPAT_PROFILE,
                         0};
  OSMesaContext ctx = OSMesaCreateContextAttribs(attribs, nullptr);
  if (ctx == nullptr)
  {
    *error = "OSMesaCreateContextAttribs failed (RGBA, 24-bit depth, compatibility profile)";
    return nullptr;
  }
  return std::unique_ptr<GlContext>(new OsMesaContext(ctx, width, height));
}

SceneRenderer::SceneRenderer(std::unique_ptr<GlContext> context) : context_(std::move(context))
{
  if (!context_)
    error_ = "no GL context";
  else
    error_ = setUp();
}

SceneRenderer::SceneRenderer(int width, int height)
{
  context_ = createOsMesaContext(width, height, &error_);
  if (context_)
    error_ = setUp();
}

int SceneRenderer::width() const
{
  return context_ ? context_->width() : 0;
}

int SceneRenderer::height() const
{
  return context_ ? context_->height() : 0;
}

std::string SceneRenderer::setUp()
{
  std::string e = context_->makeCurrent();
  if (!e.empty())
    return e;
  detail::setUpSceneState(context_->width(), context_->height());
  const GLenum err = glGetError();
  return err == GL_NO_ERROR ? std::string() : "GL error " + std::to_string(err) + " while setting up the scene";
}

std::string SceneRenderer::render(const SceneObject& object, const GripperPose* pose, std::vector<std::uint8_t>* rgb)
{
  RgbaFrame f;
  std::string e = renderRgba(object, pose, &f);
  if (!e.empty())
    return e;
  rgb->resize(static_cast<std::size_t>(f.width) * f.height * 3);
  rgbaToRgb(f, rgb->data());
  return std::string();
}

void rgbaToRgb(const RgbaFrame& f, std::uint8_t* out)
{
  for (int r = 0; r < f.height; ++r)
  {
    const std::uint8_t* in = f.data + static_cast<std::size_t>(r) * f.stride;
    for (int c = 0; c < f.width; ++c, in += 4, out += 3)
    {
      out[0] = in[0];
      out[1] = in[1];
      out[2] = in[2];
    }
  }
}

std::string SceneRenderer::renderRgba(const SceneObject& object, const GripperPose* pose, RgbaFrame* frame)
{
  std::string e = draw(object, pose);
  if (!e.empty())
    return e;
  const int w = context_->width(), h = context_->height();
  if (detail::frameInColourBuffer(*context_, w, h, frame))
    return std::string();
  // Read back and flip: GL's first row is the bottom one.
  const std::size_t row = frame->stride;
  rows_.resize(row * h);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rows_.data());
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR)
    return "GL error " + std::to_string(err) + " while reading the frame back";
  detail::flipRows(row, h, &rows_);
  frame->data = rows_.data();
  return std::string();
}

std::string SceneRenderer::draw(const SceneObject& object, const GripperPose* pose)
{
  if (!ok())
    return error_.empty() ? std::string("no GL context") : error_;
  std::string e = context_->makeCurrent();
  if (!e.empty())
    return e;
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  placeCamera(context_->width(), context_->height());
  drawObject(object);
  drawEnvironment();
  if (pose)
    drawGripper(*pose);
  glFinish();
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR)
    return "GL error " + std::to_string(err) + " while rendering";
  return std::string();
}

}  // namespace grasp
}  // namespace servosila_engineer
