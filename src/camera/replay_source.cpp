#include "servosila_engineer/camera/replay_source.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <thread>

#include "servosila_engineer/camera/pixel_format.h"

namespace servosila_engineer
{
namespace camera
{
ReplaySource::ReplaySource(const CaptureConfig& config) : config_(config) {}

std::string ReplaySource::open()
{
  close();
  const std::size_t size = packedFrameSize(config_.fourcc, config_.width, config_.height);
  if (size == 0)
  {
    return config_.device + ": pixel format " + fourccToString(config_.fourcc) +
           " is not supported (supported: " + supportedPixelFormats() + ")";
  }
  if (!(config_.fps > 0.0))
  {
    return config_.device + ": fps must be > 0";
  }
  std::ifstream f(config_.device, std::ios::binary);
  if (!f)
  {
    return config_.device + ": cannot open the replay file";
  }
  const std::vector<std::uint8_t> all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (all.empty() || all.size() % size != 0)
  {
    return config_.device + ": " + std::to_string(all.size()) + " bytes is not a whole number of " +
           std::to_string(size) + "-byte " + fourccToString(config_.fourcc) + " frames";
  }
  for (std::size_t off = 0; off < all.size(); off += size)
  {
    frames_.emplace_back(all.begin() + static_cast<std::ptrdiff_t>(off),
                         all.begin() + static_cast<std::ptrdiff_t>(off + size));
  }
  format_.width = config_.width;
  format_.height = config_.height;
  format_.fourcc = config_.fourcc;
  format_.bytes_per_line = static_cast<std::uint32_t>(packedBytesPerLine(config_.fourcc, config_.width));
  format_.size_image = static_cast<std::uint32_t>(size);
  format_.fps = config_.fps;
  open_ = true;
  return std::string();
}

void ReplaySource::close()
{
  frames_.clear();
  open_ = streaming_ = false;
}

std::string ReplaySource::start()
{
  if (!open_)
  {
    return config_.device + ": start: not open";
  }
  streaming_ = true;
  next_time_ = MonotonicToRealtime::monotonicNow() + 1.0 / config_.fps;
  return std::string();
}

std::string ReplaySource::stop()
{
  streaming_ = false;
  return std::string();
}

FrameSource::GrabResult ReplaySource::grab(int timeout_ms, const FrameCallback& callback, std::string* error)
{
  if (!streaming_)
  {
    *error = config_.device + ": not streaming";
    return GrabResult::kError;
  }
  const double now = MonotonicToRealtime::monotonicNow();
  const double wait = next_time_ - now;
  if (wait > timeout_ms / 1000.0)
  {
    std::this_thread::sleep_for(std::chrono::milliseconds(std::max(0, timeout_ms)));
    ++stats_.timeouts;
    return GrabResult::kTimeout;
  }
  if (wait > 0.0)
  {
    std::this_thread::sleep_for(std::chrono::duration<double>(wait));
  }
  FrameInfo info;
  info.sequence = sequence_;
  info.monotonic = next_time_;
  info.stamp = next_time_ + MonotonicToRealtime::offsetNow() + config_.time_offset;
  const auto& frame = frames_[sequence_ % frames_.size()];
  info.bytes_used = frame.size();
  ++sequence_;
  ++stats_.frames;
  next_time_ += 1.0 / config_.fps;
  callback(frame.data(), frame.size(), info);
  return GrabResult::kFrame;
}

}  // namespace camera
}  // namespace servosila_engineer
