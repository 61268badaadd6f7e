// The adapters of the nodelets library as nodelets (AdapterNodelet<T>, ros/adapter_nodelet.h:
// onInit constructs T with the nodelet's handles and start()s it; a bad parameter makes the
// load fail with the reason; the destructor stops it). One registration per class of
// nodelet_plugins.xml:
//  - Camera: CameraDriver. Four share one manager, and the frames they publish reach
//    nodelets in the same manager without a copy;
//  - GamepadTeleop, for an operator's nodelet manager;
//  - SimCamera and GraspEstimator: in one manager the rendered frames reach the estimator
//    without a copy (launch/grasp_sim.launch);
//  - VideoStreamer in the cameras' manager (frames arrive without a copy), StreamClient on
//    the operator's machine;
//  - TeleopBridge: unloading it sends the zero-speed packets.
#include <pluginlib/class_list_macros.hpp>

#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/camera_driver.h"
#include "servosila_engineer/ros/gamepad_teleop.h"
#include "servosila_engineer/ros/grasp_estimator.h"
#include "servosila_engineer/ros/sim_camera.h"
#include "servosila_engineer/ros/stream_client.h"
#include "servosila_engineer/ros/teleop_bridge.h"
#include "servosila_engineer/ros/video_streamer.h"

namespace servosila_engineer
{
using CameraNodelet = AdapterNodelet<CameraDriver>;
using GamepadTeleopNodelet = AdapterNodelet<GamepadTeleop>;
using SimCameraNodelet = AdapterNodelet<SimCamera>;
using GraspEstimatorNodelet = AdapterNodelet<GraspEstimator>;
using VideoStreamerNodelet = AdapterNodelet<VideoStreamer>;
using StreamClientNodelet = AdapterNodelet<StreamClient>;
using TeleopBridgeNodelet = AdapterNodelet<TeleopBridge>;
}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::CameraNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::GamepadTeleopNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::SimCameraNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::GraspEstimatorNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::VideoStreamerNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::StreamClientNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::TeleopBridgeNodelet, nodelet::Nodelet)
