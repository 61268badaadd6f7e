// A sensor_msgs/CameraInfo's calibration into a plain struct: the size, the distortion
// model, D, and K, R, P (row-major, as in the message). One copy for every struct that
// carries them: camera::Calibration (the driver's calibration server) and
// gui::CameraCalibration (the GUI's rectifier, whose library stays ROS-free).
#pragma once

#include <sensor_msgs/CameraInfo.h>

#include <algorithm>

namespace servosila_engineer
{
/// Calib has int width, height; std::string distortion_model; std::vector<double> D;
/// std::array<double, 9> K, R; std::array<double, 12> P.
template <class Calib>
void copyCameraInfo(const sensor_msgs::CameraInfo& info, Calib* c)
{
  c->width = static_cast<int>(info.width);
  c->height = static_cast<int>(info.height);
  c->distortion_model = info.distortion_model;
  c->D = info.D;
  std::copy(info.K.begin(), info.K.end(), c->K.begin());
  std::copy(info.R.begin(), info.R.end(), c->R.begin());
  std::copy(info.P.begin(), info.P.end(), c->P.begin());
}

}  // namespace servosila_engineer
