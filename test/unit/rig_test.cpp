// The rendered rig (issue 21): what it renders is where the true camera model says.
// Checkerboard corners found by OpenCV (findChessboardCorners + cornerSubPix) against
// cv::projectPoints of the true corners, with plumb_bob and equidistant lenses; an edge's
// position from the pixels' coverage; the depth truth against the room's geometry; the
// Bayer GRBG layout; the stereo truth; bad input refused with a reason.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "servosila_engineer/rig/rig_camera.h"
#include "servosila_engineer/rig/rig_renderer.h"
#include "servosila_engineer/rig/rig_scene.h"

namespace rig = servosila_engineer::rig;

namespace
{
struct CornerError
{
  double rms = 0, max = 0;
  int views = 0;
};

std::vector<cv::Point2d> trueCorners(const rig::BoardSpec& board, const rig::CameraModel& camera,
                                     const rig::Pose& board_to_camera)
{
  std::vector<cv::Point3d> pts;
  for (const auto& p : rig::boardCorners(board))
  {
    const cv::Vec3d q = board_to_camera.apply(cv::Vec3d(p.x, p.y, p.z));
    pts.emplace_back(q[0], q[1], q[2]);
  }
  std::vector<cv::Point2d> px;
  EXPECT_EQ("", rig::projectPoints(camera, pts, &px));
  return px;
}

// Finds the board in grey and compares with truth (either corner order): the errors
// (pixels) appended to errors, the corners in truth's order into *ordered if given;
// false if not found.
bool compareCorners(const cv::Mat& grey, const rig::BoardSpec& board, const std::vector<cv::Point2d>& truth,
                    std::vector<double>* errors, std::vector<cv::Point2f>* ordered = nullptr)
{
  std::vector<cv::Point2f> found;
  if (!cv::findChessboardCorners(grey, cv::Size(board.cols, board.rows), found,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
    return false;
  cv::cornerSubPix(grey, found, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  double forward = 0, backward = 0;
  const std::size_t n = found.size();
  for (std::size_t k = 0; k < n; ++k)
  {
    forward += cv::norm(cv::Point2d(found[k]) - truth[k]);
    backward += cv::norm(cv::Point2d(found[n - 1 - k]) - truth[k]);
  }
  if (ordered)
    ordered->clear();
  for (std::size_t k = 0; k < n; ++k)
  {
    const cv::Point2f& f = found[forward <= backward ? k : n - 1 - k];
    errors->push_back(cv::norm(cv::Point2d(f) - truth[k]));
    if (ordered)
      ordered->push_back(f);
  }
  return true;
}

// Renders views board views through camera and measures the corners' error, from the
// RGB image's grey and (bayer) from the demosaiced Bayer mosaic.
CornerError cornerError(const rig::CameraModel& camera, int views, bool bayer)
{
  rig::BoardSpec board;
  std::vector<rig::Pose> poses;
  EXPECT_EQ("", rig::boardViews(board, {{camera, rig::Pose()}}, views, 7, &poses));
  rig::RigRenderer renderer;
  std::vector<double> errors;
  CornerError out;
  for (const rig::Pose& pose : poses)
  {
    rig::RenderedView view;
    EXPECT_EQ("", renderer.render(rig::makeBoardScene(board, pose), camera, rig::Pose(), &view));
    cv::Mat grey, rgb = view.rgb;
    if (bayer)
      cv::cvtColor(rig::toBayerGrbg(view.rgb), rgb, cv::COLOR_BayerGB2RGB);
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    if (compareCorners(grey, board, trueCorners(board, camera, pose), &errors))
      ++out.views;
  }
  double sum = 0;
  for (double e : errors)
  {
    sum += e * e;
    out.max = std::max(out.max, e);
  }
  out.rms = errors.empty() ? 0 : std::sqrt(sum / errors.size());
  return out;
}

// The ray through pixel (u, v) of camera, in its frame (z = 1).
cv::Vec3d ray(const rig::CameraModel& camera, double u, double v)
{
  std::vector<cv::Point2f> n;
  EXPECT_EQ("", rig::undistortToNormalized(camera, {cv::Point2f(static_cast<float>(u), static_cast<float>(v))}, &n));
  return cv::Vec3d(n[0].x, n[0].y, 1.0);
}
}  // namespace

TEST(RigRender, PlumbBobCornersLandWhereTheTrueModelProjectsThem)
{
  const rig::CameraModel camera = rig::labStereoRig().left;
  const CornerError e = cornerError(camera, 6, false);
  EXPECT_EQ(6, e.views);
  EXPECT_LT(e.max, 0.1) << "rms " << e.rms;
  EXPECT_LT(e.rms, 0.06);
  RecordProperty("corner_rms_px", std::to_string(e.rms));
  RecordProperty("corner_max_px", std::to_string(e.max));
}

TEST(RigRender, EquidistantCornersLandWhereTheTrueModelProjectsThem)
{
  const rig::CameraModel camera = rig::wideAngleCamera();
  const CornerError e = cornerError(camera, 5, false);
  EXPECT_EQ(5, e.views);
  EXPECT_LT(e.max, 0.12) << "rms " << e.rms;
  EXPECT_LT(e.rms, 0.07);
}

TEST(RigRender, CornersThroughTheBayerMosaicAreStillSubPixel)
{
  // Demosaicing (OpenCV's bilinear, as image_proc's) costs a few hundredths of a pixel.
  const CornerError e = cornerError(rig::labStereoRig().right, 4, true);
  EXPECT_EQ(4, e.views);
  EXPECT_LT(e.rms, 0.1);
  EXPECT_LT(e.max, 0.2);
}

TEST(RigRender, AnEdgeSitsWhereThePinholePutsIt)
{
  // A pinhole camera facing a plane at z = 1 m whose right half (x > 0.1037 m) is white:
  // each row's white coverage (the sum of its pixels' fractions) puts the edge at
  // u = cx + fx * 0.1037, to a few thousandths of a pixel.
  rig::CameraModel camera;
  camera.width = 200;
  camera.height = 40;
  camera.fx = camera.fy = 300;
  camera.cx = 80.3;
  camera.cy = 19.7;
  rig::Scene scene;
  rig::Texture t;
  t.rgb = cv::Mat(8, 8, CV_8UC3, cv::Scalar(0, 0, 0));
  t.rgb.colRange(4, 8).setTo(cv::Scalar(255, 255, 255));
  scene.textures.push_back(t);
  // 8 texels from x = 0.1037 - 0.4 to 0.1037 + 0.4: the step at texel 4 is at x = 0.1037.
  rig::Quad q;
  const double x0 = 0.1037 - 0.4, x1 = 0.1037 + 0.4;
  q.p[0] = cv::Vec3d(x0, -0.4, 1);
  q.p[1] = cv::Vec3d(x1, -0.4, 1);
  q.p[2] = cv::Vec3d(x1, 0.4, 1);
  q.p[3] = cv::Vec3d(x0, 0.4, 1);
  q.uv[0] = cv::Vec2d(0, 0);
  q.uv[1] = cv::Vec2d(1, 0);
  q.uv[2] = cv::Vec2d(1, 1);
  q.uv[3] = cv::Vec2d(0, 1);
  scene.quads.push_back(q);
  rig::RigRenderer renderer;
  rig::RenderedView view;
  ASSERT_EQ("", renderer.render(scene, camera, rig::Pose(), &view));
  const double expected = camera.cx + camera.fx * 0.1037;
  for (int v = 5; v < 35; v += 10)
  {
    double white = 0;
    for (int u = 0; u < camera.width; ++u)
      white += view.rgb.at<cv::Vec3b>(v, u)[1] / 255.0;
    // The row spans u in [-0.5, width - 0.5]; white covers (edge, width - 0.5].
    EXPECT_NEAR(expected, camera.width - 0.5 - white, 0.01) << "row " << v;
  }
  EXPECT_NEAR(1.0, view.depth.at<float>(20, 100), 1e-5);
}

TEST(RigRender, RoomDepthIsTheGeometrysDepth)
{
  rig::RoomTruth truth;
  const rig::Scene scene = rig::makeRoomScene(1, &truth);
  const rig::StereoRig lab = rig::labStereoRig();
  rig::RigRenderer renderer;
  rig::RenderedView view;
  ASSERT_EQ("", renderer.render(scene, lab.left, truth.left_camera, &view));
  // Pixels well inside each box's face toward the camera: depth is the face's z.
  const std::pair<cv::Vec4d, double> faces[2] = {{truth.near_face_xy, truth.near_face_z},
                                                 {truth.far_face_xy, truth.far_face_z}};
  for (const auto& f : faces)
  {
    std::vector<cv::Point2d> px;
    const cv::Vec4d r = f.first;
    const double z = f.second;
    ASSERT_EQ("", rig::projectPoints(lab.left,
                                     {cv::Point3d(0.8 * r[0] + 0.2 * r[1], 0.8 * r[2] + 0.2 * r[3], z),
                                      cv::Point3d(0.2 * r[0] + 0.8 * r[1], 0.5 * r[2] + 0.5 * r[3], z)},
                                     &px));
    for (const auto& p : px)
      EXPECT_NEAR(z, view.depth.at<float>(static_cast<int>(std::lround(p.y)), static_cast<int>(std::lround(p.x))),
                  2e-5 * z);
  }
  // The floor (z = 0 in the world) on the ray through a pixel's centre, low in the image.
  const rig::Pose& cam = truth.left_camera;
  for (const auto& uv : {cv::Point(600, 470), cv::Point(700, 440), cv::Point(420, 465)})
  {
    const cv::Vec3d d = cam.R * ray(lab.left, uv.x, uv.y);
    const double s = -cam.t[2] / d[2];  // world z of cam.t + s * d is 0; z in the camera frame is s
    EXPECT_NEAR(s, view.depth.at<float>(uv.y, uv.x), 1e-4 * s) << uv;
  }
  // The back wall is 4.5 m away along the camera's axis (y = 4.5 in the world).
  EXPECT_NEAR(4.5, view.depth.at<float>(200, 470), 1e-4);
  // And every pixel sees something (the room is closed).
  double lo = 0;
  cv::minMaxLoc(view.depth, &lo);
  EXPECT_GT(lo, 0.9);
}

TEST(RigRender, BayerMosaicIsGrbg)
{
  cv::Mat rgb(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));  // R = 10, G = 20, B = 30
  const cv::Mat m = rig::toBayerGrbg(rgb);
  ASSERT_EQ(CV_8UC1, m.type());
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 6; ++c)
    {
      const int expected = (r % 2 == 0) ? (c % 2 == 0 ? 20 : 10) : (c % 2 == 0 ? 30 : 20);
      EXPECT_EQ(expected, m.at<std::uint8_t>(r, c)) << r << "," << c;
    }
  // OpenCV names the layout by its second row's start: GRBG demosaics with BayerGB.
  cv::Mat big(16, 16, CV_8UC3, cv::Scalar(10, 20, 30)), back;
  cv::cvtColor(rig::toBayerGrbg(big), back, cv::COLOR_BayerGB2RGB);
  EXPECT_EQ(cv::Vec3b(10, 20, 30), back.at<cv::Vec3b>(8, 8));
  EXPECT_TRUE(rig::toBayerGrbg(cv::Mat(4, 4, CV_8UC1)).empty());
}

TEST(RigRender, StereoTruthRectifiesTheRenderedPair)
{
  // The board seen by both cameras: its corners, undistorted and rectified with the
  // truth's K, D, R, P, lie on the same rows (the epipolar error) in both.
  const rig::StereoRig lab = rig::labStereoRig();
  rig::CameraInfo l, r;
  ASSERT_EQ("", rig::stereoTruth(lab, &l, &r));
  EXPECT_DOUBLE_EQ(-l.P(0, 0) * 0.218, r.P(0, 3));
  EXPECT_EQ(cv::Matx33d::eye(), l.R);
  rig::BoardSpec board;
  std::vector<rig::Pose> poses;
  ASSERT_EQ("", rig::boardViews(board, {{lab.left, rig::Pose()}, {lab.right, lab.right_to_left}}, 2, 3, &poses));
  rig::RigRenderer renderer;
  for (const rig::Pose& pose : poses)
  {
    std::vector<cv::Point2f> rect[2];
    const rig::CameraModel* models[2] = {&lab.left, &lab.right};
    const rig::CameraInfo* infos[2] = {&l, &r};
    const rig::Pose to_camera[2] = {pose, lab.right_to_left.inverse() * pose};
    for (int c = 0; c < 2; ++c)
    {
      rig::RenderedView view;
      ASSERT_EQ("", renderer.render(rig::makeBoardScene(board, to_camera[c]), *models[c], rig::Pose(), &view));
      cv::Mat grey;
      cv::cvtColor(view.rgb, grey, cv::COLOR_RGB2GRAY);
      std::vector<double> errors;
      const std::vector<cv::Point2d> truth = trueCorners(board, *models[c], to_camera[c]);
      std::vector<cv::Point2f> found;
      ASSERT_TRUE(compareCorners(grey, board, truth, &errors, &found));
      cv::undistortPoints(found, rect[c], infos[c]->K, infos[c]->d, infos[c]->R, infos[c]->P);
    }
    double sum = 0;
    for (std::size_t k = 0; k < rect[0].size(); ++k)
    {
      EXPECT_NEAR(rect[0][k].y, rect[1][k].y, 0.2) << k;
      sum += (rect[0][k].y - rect[1][k].y) * (rect[0][k].y - rect[1][k].y);
    }
    EXPECT_LT(std::sqrt(sum / rect[0].size()), 0.08);
  }
}

TEST(RigRender, BadInputIsRefusedWithAReason)
{
  rig::RigRenderer renderer;
  rig::RenderedView view;
  rig::CameraModel c;
  c.d = {0.1, 0.2};
  EXPECT_NE(std::string::npos, renderer.render(rig::Scene(), c, rig::Pose(), &view).find("takes 5"));
  c = rig::CameraModel();
  c.width = 0;
  EXPECT_NE("", renderer.render(rig::Scene(), c, rig::Pose(), &view));
  rig::Scene bad;
  bad.quads.resize(1);
  EXPECT_NE(std::string::npos, renderer.render(bad, rig::CameraModel(), rig::Pose(), &view).find("texture"));
  // A fisheye wider than a pinhole can hold (past 90 degrees off axis).
  c = rig::wideAngleCamera();
  c.fx = c.fy = 150;
  EXPECT_NE("", renderer.render(rig::Scene(), c, rig::Pose(), &view));
  rig::StereoRig lab = rig::labStereoRig();
  lab.right_to_left.t[1] = 0.01;
  rig::CameraInfo l, r;
  EXPECT_NE("", rig::stereoTruth(lab, &l, &r));
  rig::BoardSpec board;
  board.square = 0.5;  // 4.5 m wide: never fits
  std::vector<rig::Pose> poses;
  EXPECT_NE("", rig::boardViews(board, {{rig::CameraModel(), rig::Pose()}}, 1, 1, &poses));
}
