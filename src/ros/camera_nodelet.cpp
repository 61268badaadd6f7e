// Nodelet wrapper of CameraDriver: four of them share one manager (and the frames
// they publish reach nodelets in the same manager without a copy).
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <memory>

#include "servosila_engineer/ros/camera_driver.h"

namespace servosila_engineer
{
class CameraNodelet : public nodelet::Nodelet
{
public:
  ~CameraNodelet() override
  {
    if (driver_)
    {
      driver_->stop();
    }
  }

private:
  void onInit() override
  {
    driver_.reset(new CameraDriver(getNodeHandle(), getPrivateNodeHandle()));
    try
    {
      driver_->start();
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      driver_.reset();
      throw;
    }
  }

  std::unique_ptr<CameraDriver> driver_;
};

}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::CameraNodelet, nodelet::Nodelet)
