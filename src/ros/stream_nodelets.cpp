// Nodelets of the camera streams: VideoStreamer in the cameras' manager (frames
// arrive without a copy), StreamClient on the operator's machine.
#include <pluginlib/class_list_macros.hpp>

#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/stream_client.h"
#include "servosila_engineer/ros/video_streamer.h"

namespace servosila_engineer
{
using VideoStreamerNodelet = AdapterNodelet<VideoStreamer>;
using StreamClientNodelet = AdapterNodelet<StreamClient>;
}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::VideoStreamerNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(servosila_engineer::StreamClientNodelet, nodelet::Nodelet)
