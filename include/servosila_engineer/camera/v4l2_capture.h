// FrameSource over a V4L2 capture device with mmap'd buffers. ROS-free; one
// instance per device, no global state.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "servosila_engineer/camera/frame_source.h"

struct v4l2_buffer;  // <linux/videodev2.h>

namespace servosila_engineer
{
namespace camera
{
/// One of a device's user controls, as VIDIOC_QUERY_EXT_CTRL reports it.
struct ControlInfo
{
  enum class Type
  {
    kInteger,
    kBoolean,
    kMenu
  };
  std::string name;   ///< controlKey() of the driver's name, e.g. "brightness"
  std::string label;  ///< the driver's own name, e.g. "Brightness"
  Type type = Type::kInteger;
  std::int64_t minimum = 0, maximum = 0, step = 1, default_value = 0, value = 0;
  std::vector<std::pair<std::int64_t, std::string>> menu;  ///< index -> item, for kMenu
  bool read_only = false;
};

/// A driver's control name as a parameter name: lower case, non-alphanumerics as
/// '_' ("White Balance Automatic" -> white_balance_automatic).
std::string controlKey(const char* name);

/// Frames come zero-copy through V4L2 USERPTR when the device takes it (vivid,
/// uvcvideo): the device writes into a pool of FrameMemory, and a frame is lent out
/// as FrameInfo::memory until its last holder lets it go. Otherwise (v4l2loopback,
/// or io_method kMmap) through mmap'd buffers that are queued again right after the
/// callback.
class V4L2Capture : public FrameSource
{
public:
  explicit V4L2Capture(const CaptureConfig& config);
  ~V4L2Capture() override;
  V4L2Capture(const V4L2Capture&) = delete;
  V4L2Capture& operator=(const V4L2Capture&) = delete;

  /// QUERYCAP (capture + streaming required), S_FMT (an adjusted format is an error
  /// listing what the device offers), S_PARM for fps, REQBUFS + mmap.
  std::string open() override;
  void close() override;
  bool isOpen() const override { return fd_ >= 0; }
  std::string start() override;
  std::string stop() override;
  bool streaming() const override { return streaming_; }
  GrabResult grab(int timeout_ms, const FrameCallback& callback, std::string* error) override;
  FrameFormat format() const override { return format_; }
  CaptureStats stats() const override { return stats_; }
  std::string notes() const override { return notes_; }
  /// "userptr" or "mmap", once open; "" before.
  std::string ioMethod() const override;
  /// VIDIOC_QUERYCAP on the open fd: fails once the device is gone (ENODEV) or no
  /// longer offers capture (a v4l2loopback whose producer left).
  std::string probe() override;

  /// The device's formats and frame sizes, e.g. "YUYV 640x480 1280x720; GREY 640x480".
  std::string describeFormats() const;

  /// A control by its name as the driver reports it (VIDIOC_QUERY_EXT_CTRL), in
  /// lower case with non-alphanumerics as '_' ("Brightness" -> brightness,
  /// "White Balance Automatic" -> white_balance_automatic). "" on success.
  std::string setControl(const std::string& name, std::int64_t value);
  /// Names and current values of the device's integer, boolean and menu controls.
  std::vector<std::pair<std::string, std::int64_t>> listControls() const;
  /// The device's integer, boolean and menu controls with their ranges and values.
  std::vector<ControlInfo> queryControls() const;

private:
  struct Buffer
  {
    void* start = nullptr;
    std::size_t length = 0;
  };
  struct Pool;  // the USERPTR buffers and who holds them; shared with the lent-out frames
  std::string fail(const std::string& what);
  int xioctl(unsigned long request, void* arg) const;
  std::string setFormat();       // VIDIOC_S_FMT: exactly the configured format, or the reason
  void setFrameRate();           // VIDIOC_S_PARM: what the driver does not take goes to notes_
  std::string requestBuffers();  // USERPTR where config_.io_method and the driver allow, else mmap
  std::string requestUserptr(bool* refused);
  std::string requestMmap();
  void unmapBuffers();
  void releaseQueued();
  GrabResult checkBuffer(const ::v4l2_buffer& b, std::size_t length);
  GrabResult grabUserptr(int timeout_ms, const FrameCallback& callback, std::string* error);
  // Waits for a frame and dequeues its buffer (memory: V4L2_MEMORY_MMAP or _USERPTR).
  GrabResult dequeue(std::uint32_t memory, int timeout_ms, ::v4l2_buffer* b, std::string* error);
  FrameInfo frameInfo(const ::v4l2_buffer& b);

  CaptureConfig config_;
  int fd_ = -1;
  bool streaming_ = false;
  std::vector<Buffer> buffers_;
  FrameFormat format_;
  CaptureStats stats_;
  std::string notes_;
  bool have_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
  double last_monotonic_ = 0.0;
  double last_dequeue_ = 0.0;   // CLOCK_MONOTONIC s of the last dequeued frame, 0: none since start
  std::shared_ptr<Pool> pool_;  // non-null while open with USERPTR
};

}  // namespace camera
}  // namespace servosila_engineer
