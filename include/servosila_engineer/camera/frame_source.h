// The camera's hardware seam: a source of frames, with a V4L2 implementation
// (v4l2_capture.h) and a replay implementation (replay_source.h) behind the same
// interface, so the driver and its tests run with or without devices. ROS-free;
// every call returns errors as text, nothing throws or exits.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace servosila_engineer
{
namespace camera
{
/// Memory a frame is captured into when the device writes into the user's memory
/// (V4L2 USERPTR). The ROS layer makes it a sensor_msgs::Image's data, so publishing
/// hands over the bytes the kernel wrote. data() stays the same for the object's life.
class FrameMemory
{
public:
  virtual ~FrameMemory() = default;
  virtual std::uint8_t* data() = 0;
  virtual std::size_t size() const = 0;
};
/// Makes the memory for one buffer of `bytes`; called when a source allocates its pool.
using FrameMemoryFactory = std::function<std::unique_ptr<FrameMemory>(std::size_t bytes)>;

/// How a V4L2 device's frames reach the user.
enum class IoMethod
{
  kAuto,     ///< kUserptr if the device takes it, else kMmap
  kUserptr,  ///< zero-copy: the device writes into pooled user memory (FrameMemory)
  kMmap,     ///< the device's mmap'd buffers: the user copies a frame it keeps
};
/// "auto", "userptr", "mmap"; false for any other text.
bool parseIoMethod(const std::string& text, IoMethod* method);

struct CaptureConfig
{
  std::string device = "/dev/video0";  ///< /dev/videoN or a /dev/v4l/by-path or by-id link
  std::uint32_t width = 640;
  std::uint32_t height = 480;
  double fps = 30.0;
  std::uint32_t fourcc = 0x56595559;  ///< 'YUYV'
  unsigned buffers = 4;               ///< mmap buffers, 2..32
  double time_offset = 0.0;           ///< s added to every stamp (exposure / readout)
  IoMethod io_method = IoMethod::kAuto;
  FrameMemoryFactory memory_factory;  ///< kUserptr's buffers; empty: plain heap memory
};

/// The format the source delivers.
struct FrameFormat
{
  std::uint32_t width = 0, height = 0, fourcc = 0;
  std::uint32_t bytes_per_line = 0;  ///< may exceed the packed width (padding)
  std::uint32_t size_image = 0;      ///< bytes of a complete frame
  double fps = 0.0;                  ///< as the driver reports it, 0 if unknown
};

struct FrameInfo
{
  std::uint32_t sequence = 0;  ///< the driver's frame counter
  double stamp = 0.0;          ///< capture time, s since the epoch (CLOCK_REALTIME), time_offset applied
  double monotonic = 0.0;      ///< capture time, CLOCK_MONOTONIC s
  std::size_t bytes_used = 0;
  /// Zero-copy (kUserptr): the frame's own memory. Keeping a copy of it keeps the
  /// frame: its buffer goes back to the device only when the last copy is gone, so
  /// nothing overwrites a frame that is still held. Null: the data is valid only
  /// during the callback.
  std::shared_ptr<FrameMemory> memory;
};

/// Counters since the source was created; they survive reopening.
struct CaptureStats
{
  std::uint64_t frames = 0;             ///< delivered to the callback
  std::uint64_t dropped = 0;            ///< frames missing from the sequence numbers
  std::uint64_t error_buffers = 0;      ///< V4L2_BUF_FLAG_ERROR, not delivered
  std::uint64_t short_buffers = 0;      ///< bytesused below the frame size, not delivered
  std::uint64_t oversized_buffers = 0;  ///< bytesused or the frame size beyond the mapped buffer, not delivered
  std::uint64_t dequeue_stamped = 0;    ///< no monotonic kernel stamp: stamped at the dequeue instead
  std::uint64_t timeouts = 0;           ///< grab() timeouts while streaming
  std::uint64_t gaps = 0;               ///< times the sequence jumped (each adds its size to dropped)
  std::uint32_t last_gap_from = 0, last_gap_to = 0;  ///< the last jump's sequence numbers
  /// CLOCK_MONOTONIC s between the dequeues on either side of the last jump: how long
  /// the reader was away while the frames were lost
  double last_gap_interval = 0.0;
  double max_dequeue_interval = 0.0;  ///< the longest time between two dequeued frames, s
  /// grab() calls that found every buffer held by the frames' users (kHeld): the
  /// device had nothing to capture into, so it dropped frames (counted in dropped)
  std::uint64_t held_waits = 0;
};

/// Called with the frame while its buffer is held; data is valid only during the call.
using FrameCallback = std::function<void(const std::uint8_t* data, std::size_t size, const FrameInfo& info)>;

class FrameSource
{
public:
  virtual ~FrameSource() = default;

  /// Opens and configures the device; "" on success, else why (naming the device).
  virtual std::string open() = 0;
  virtual void close() = 0;
  virtual bool isOpen() const = 0;

  /// Starts streaming; anything captured before is discarded.
  virtual std::string start() = 0;
  /// Stops streaming; the device stays open and configured.
  virtual std::string stop() = 0;
  virtual bool streaming() const = 0;

  enum class GrabResult
  {
    kFrame,    ///< the callback was called
    kTimeout,  ///< no frame within the timeout
    kSkipped,  ///< a buffer came but was bad (error flag, short): counted, not delivered
    kHeld,     ///< every buffer is held by the frames' users (FrameInfo::memory): nothing to capture into
    kGone,     ///< the device went away or failed (ENODEV, EIO): close and reopen
    kError,    ///< any other failure; *error says what
  };
  /// Waits up to timeout_ms for one frame and hands it to callback.
  virtual GrabResult grab(int timeout_ms, const FrameCallback& callback, std::string* error) = 0;

  virtual FrameFormat format() const = 0;
  virtual CaptureStats stats() const = 0;
  /// Checks, without streaming, that an open device is still there (an unplug is
  /// otherwise noticed only at the next STREAMON). "" if fine, else why.
  virtual std::string probe() { return std::string(); }
  /// Human-readable notes from open() (e.g. the driver chose another frame rate).
  virtual std::string notes() const { return std::string(); }
  /// How frames reach the user, for logs and diagnostics: "userptr" (zero-copy),
  /// "mmap", or the source's own kind ("replay").
  virtual std::string ioMethod() const { return "memory"; }
};

/// Converts CLOCK_MONOTONIC times to CLOCK_REALTIME with an offset measured from
/// paired clock reads at every call, so there is no drift and no one-time shift.
class MonotonicToRealtime
{
public:
  /// realtime - monotonic, measured now (the tightest of up to eight read pairs).
  static double offsetNow();
  static double monotonicNow();
  static double realtimeNow();
};

}  // namespace camera
}  // namespace servosila_engineer
