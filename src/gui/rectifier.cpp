#include "servosila_engineer/gui/rectifier.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace servosila_engineer
{
namespace gui
{
namespace
{
// A pixel coordinate under a centre-aligned resampling by s (camera_info_scaling.cpp's).
double centre(double c, double s)
{
  return (c + 0.5) * s - 0.5;
}

bool allZero(const double* v, std::size_t n)
{
  return std::all_of(v, v + n, [](double x) { return x == 0.0; });
}

}  // namespace

CameraCalibration scaledCalibration(const CameraCalibration& calib, int width, int height)
{
  CameraCalibration out = calib;
  if (calib.width == width && calib.height == height)
    return out;
  out.width = width;
  out.height = height;
  if (!calib.calibrated())
  {
    out.K = {};
    out.P = {};
    return out;
  }
  const double sx = static_cast<double>(width) / calib.width;
  const double sy = static_cast<double>(height) / calib.height;
  out.K[0] = calib.K[0] * sx;
  out.K[1] = calib.K[1] * sx;
  out.K[2] = centre(calib.K[2], sx);
  out.K[4] = calib.K[4] * sy;
  out.K[5] = centre(calib.K[5], sy);
  out.P[0] = calib.P[0] * sx;
  out.P[1] = calib.P[1] * sx;
  out.P[2] = centre(calib.P[2], sx);
  out.P[3] = calib.P[3] * sx;
  out.P[5] = calib.P[5] * sy;
  out.P[6] = centre(calib.P[6], sy);
  out.P[7] = calib.P[7] * sy;
  return out;
}

/// The maps of one (calibration, frame size), or why there are none.
struct Rectifier::Maps
{
  std::uint64_t generation = 0;
  int width = 0, height = 0;
  cv::Mat map1, map2;  // CV_16SC2 and CV_16UC1, as image_geometry's
  QString note;        // "rectified ..." if the maps are good, else why not
  bool ok = false;
};

Rectifier::Rectifier() = default;
Rectifier::~Rectifier() = default;

void Rectifier::setCalibration(const CameraCalibration& calib)
{
  std::lock_guard<std::mutex> l(mutex_);
  if (known_ && calib == calibration_)
    return;  // (every camera_info: the maps stay)
  known_ = true;
  calibration_ = calib;
  ++generation_;
}

void Rectifier::clearCalibration()
{
  std::lock_guard<std::mutex> l(mutex_);
  if (!known_)
    return;
  known_ = false;
  calibration_ = CameraCalibration();
  ++generation_;
}

std::shared_ptr<const Rectifier::Maps> Rectifier::build(const CameraCalibration& calib, int width, int height,
                                                        std::uint64_t generation)
{
  auto m = std::make_shared<Maps>();
  m->generation = generation;
  m->width = width;
  m->height = height;
  const bool same_size = calib.width == width && calib.height == height;
  const CameraCalibration c = same_size ? calib : scaledCalibration(calib, width, height);
  // image_geometry's: R zero is the identity, and P's left 3x3 the new camera matrix
  // (its Tx, a stereo baseline, does not move the picture). A P never filled is K.
  cv::Matx33d K(c.K.data()), R = cv::Matx33d::eye(), P;
  if (!allZero(c.R.data(), c.R.size()))
    R = cv::Matx33d(c.R.data());
  if (allZero(c.P.data(), c.P.size()))
    P = K;
  else
    P = cv::Matx33d(c.P[0], c.P[1], c.P[2], c.P[4], c.P[5], c.P[6], c.P[8], c.P[9], c.P[10]);
  const cv::Mat D = c.D.empty() ? cv::Mat() : cv::Mat(c.D).reshape(1, 1).clone();
  const cv::Size size(width, height);
  try
  {
    if (c.distortion_model == "equidistant")
    {
      if (c.D.size() != 4)
      {
        m->note = QString("equidistant with %1 coefficients (not 4): not rectified").arg(c.D.size());
        return m;
      }
      cv::fisheye::initUndistortRectifyMap(K, D, R, P, size, CV_16SC2, m->map1, m->map2);
    }
    else if (c.distortion_model == "plumb_bob" || c.distortion_model == "rational_polynomial" ||
             (c.distortion_model.empty() && c.D.empty()))
      cv::initUndistortRectifyMap(K, D, R, P, size, CV_16SC2, m->map1, m->map2);
    else
    {
      m->note = QString("distortion model '%1': not rectified").arg(QString::fromStdString(c.distortion_model));
      return m;
    }
  }
  catch (const cv::Exception& e)
  {
    m->note = QString("cannot rectify: %1").arg(QString::fromStdString(e.msg));
    return m;
  }
  m->ok = true;
  m->note =
      same_size ? QString("rectified") : QString("rectified (calibrated at %1x%2)").arg(calib.width).arg(calib.height);
  return m;
}

QImage Rectifier::apply(const QImage& rgb, QString* note)
{
  QString dummy;
  QString& why = note ? *note : dummy;
  why.clear();
  if (!enabled_ || rgb.isNull())
    return rgb;
  const int w = rgb.width(), h = rgb.height();
  std::shared_ptr<const Maps> maps;
  CameraCalibration calib;
  std::uint64_t generation = 0;
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (!known_)
    {
      why = QStringLiteral("no camera_info yet");
      return rgb;
    }
    if (!calibration_.calibrated())
    {
      why = QStringLiteral("uncalibrated: not rectified");
      return rgb;
    }
    generation = generation_;
    if (maps_ && maps_->generation == generation && maps_->width == w && maps_->height == h)
      maps = maps_;
    else
      calib = calibration_;
  }
  if (!maps)
  {
    // Outside the lock: a camera_info arriving meanwhile does not wait on the build.
    maps = build(calib, w, h, generation);
    ++builds_;
    std::lock_guard<std::mutex> l(mutex_);
    if (generation_ == generation)
      maps_ = maps;
  }
  why = maps->note;
  if (!maps->ok)
    return rgb;
  const QImage in = rgb.format() == QImage::Format_RGB888 ? rgb : rgb.convertToFormat(QImage::Format_RGB888);
  QImage out(w, h, QImage::Format_RGB888);
  const cv::Mat src(h, w, CV_8UC3, const_cast<uchar*>(in.constBits()), static_cast<std::size_t>(in.bytesPerLine()));
  cv::Mat dst(h, w, CV_8UC3, out.bits(), static_cast<std::size_t>(out.bytesPerLine()));
  cv::remap(src, dst, maps->map1, maps->map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

}  // namespace gui
}  // namespace servosila_engineer
