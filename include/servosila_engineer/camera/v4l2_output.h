// Writes frames into a V4L2 output device (a v4l2loopback device's writer side):
// the test machine's frame producer and the simulated camera's feeder. ROS-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace camera
{
class V4L2Output
{
public:
  V4L2Output() = default;
  ~V4L2Output();
  V4L2Output(const V4L2Output&) = delete;
  V4L2Output& operator=(const V4L2Output&) = delete;

  /// Opens device for writing and sets the output format (VIDIOC_S_FMT on the
  /// OUTPUT queue) and the frame rate. "" on success.
  std::string open(const std::string& device, std::uint32_t width, std::uint32_t height, std::uint32_t fourcc,
                   double fps);
  void close();
  bool isOpen() const { return fd_ >= 0; }
  std::size_t frameSize() const { return frame_size_; }

  /// Writes one complete frame (frameSize() bytes). "" on success.
  std::string write(const std::uint8_t* data, std::size_t size);

private:
  int fd_ = -1;
  std::string device_;
  std::size_t frame_size_ = 0;
};

/// A deterministic test frame: every byte is a function of its position and of
/// counter % kTestFramePhases, and the first 8 bytes hold counter (little-endian
/// uint32, twice), so a checker can tell which frame it got and whether every byte
/// is right.
constexpr std::uint32_t kTestFramePhases = 16;
std::vector<std::uint8_t> makeTestFrame(std::size_t size, std::uint32_t counter);

/// makeTestFrame() without recomputing: the kTestFramePhases bodies are made once
/// and only the 8 header bytes change per frame, so a producer costs a write().
class TestFrameGenerator
{
public:
  explicit TestFrameGenerator(std::size_t size);
  /// The frame for counter; valid until the next call with the same phase.
  const std::vector<std::uint8_t>& frame(std::uint32_t counter);

private:
  std::vector<std::vector<std::uint8_t>> bodies_;
};
/// The counter of a test frame, or -1 if the frame is not a valid test frame.
std::int64_t checkTestFrame(const std::uint8_t* data, std::size_t size);

}  // namespace camera
}  // namespace servosila_engineer
