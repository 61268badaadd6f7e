// Nodelet wrappers of SimCamera and GraspEstimator: in one manager the rendered
// frames reach the estimator without a copy (launch/grasp_sim.launch).
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <memory>

#include "servosila_engineer/ros/grasp_estimator.h"
#include "servosila_engineer/ros/sim_camera.h"

namespace servosila_engineer
{
class SimCameraNodelet : public nodelet::Nodelet
{
private:
  void onInit() override
  {
    camera_.reset(new SimCamera(getNodeHandle(), getPrivateNodeHandle()));
    try
    {
      camera_->start();
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      camera_.reset();
      throw;
    }
  }

  std::unique_ptr<SimCamera> camera_;
};

class GraspEstimatorNodelet : public nodelet::Nodelet
{
private:
  void onInit() override
  {
    estimator_.reset(new GraspEstimator(getNodeHandle(), getPrivateNodeHandle()));
    try
    {
      estimator_->start();
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      estimator_.reset();
      throw;
    }
  }

  std::unique_ptr<GraspEstimator> estimator_;
};

}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::SimCameraNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::GraspEstimatorNodelet, nodelet::Nodelet)
