// stream_client: an RTSP camera stream back into image_raw + camera_info (StreamClient).
#include "servosila_engineer/ros/adapter_nodelet.h"
#include "servosila_engineer/ros/stream_client.h"

int main(int argc, char** argv)
{
  return servosila_engineer::runNode<servosila_engineer::StreamClient>(argc, argv, "stream_client");
}
