// video_streamer: one camera's image_raw as H.264 over RTSP (VideoStreamer).
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/video_streamer.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::VideoStreamer>(argc, argv, "video_streamer");
}
