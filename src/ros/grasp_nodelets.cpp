// SimCamera and GraspEstimator as nodelets: in one manager the rendered frames reach
// the estimator without a copy (launch/grasp_sim.launch).
#include <pluginlib/class_list_macros.hpp>

#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/grasp_estimator.h"
#include "servosila_engineer/ros/sim_camera.h"

namespace servosila_engineer
{
using SimCameraNodelet = AdapterNodelet<SimCamera>;
using GraspEstimatorNodelet = AdapterNodelet<GraspEstimator>;
}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::SimCameraNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::GraspEstimatorNodelet, nodelet::Nodelet)
