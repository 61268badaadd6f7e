// FrameSource that replays raw frames from a file (concatenated frames of the
// configured format) at the configured rate, looping. For tests and demos without
// devices. ROS-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "servosila_engineer/camera/frame_source.h"

namespace servosila_engineer
{
namespace camera
{
class ReplaySource : public FrameSource
{
public:
  /// config.device is the file; its size must be a whole number of frames.
  explicit ReplaySource(const CaptureConfig& config);

  std::string open() override;
  void close() override;
  bool isOpen() const override { return open_; }
  std::string start() override;
  std::string stop() override;
  bool streaming() const override { return streaming_; }
  GrabResult grab(int timeout_ms, const FrameCallback& callback, std::string* error) override;
  FrameFormat format() const override { return format_; }
  CaptureStats stats() const override { return stats_; }
  std::string ioMethod() const override { return "replay"; }

  std::size_t frameCount() const { return frames_.size(); }

private:
  CaptureConfig config_;
  FrameFormat format_;
  CaptureStats stats_;
  std::vector<std::vector<std::uint8_t>> frames_;
  bool open_ = false, streaming_ = false;
  double next_time_ = 0.0;  // monotonic
  std::uint32_t sequence_ = 0;
};

}  // namespace camera
}  // namespace servosila_engineer
