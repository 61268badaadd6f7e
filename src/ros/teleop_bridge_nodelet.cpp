// Nodelet wrapper of TeleopBridge. A bad parameter makes onInit throw, so the
// nodelet manager reports the load as failed with the reason.
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <memory>

#include "servosila_engineer/ros/teleop_bridge.h"

namespace servosila_engineer
{
class TeleopBridgeNodelet : public nodelet::Nodelet
{
public:
  ~TeleopBridgeNodelet() override
  {
    if (bridge_)
    {
      bridge_->stop();  // zero-speed packets on unload
    }
  }

private:
  void onInit() override
  {
    bridge_.reset(new TeleopBridge(getNodeHandle(), getPrivateNodeHandle()));
    try
    {
      bridge_->start();
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL("%s", e.what());
      bridge_.reset();
      throw;
    }
  }

  std::unique_ptr<TeleopBridge> bridge_;
};

}  // namespace servosila_engineer

PLUGINLIB_EXPORT_CLASS(servosila_engineer::TeleopBridgeNodelet, nodelet::Nodelet)
