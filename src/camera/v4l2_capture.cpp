#include "servosila_engineer/camera/v4l2_capture.h"
#include "servosila_engineer/common/clock.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <mutex>
#include <sstream>

#include "servosila_engineer/camera/pixel_format.h"

namespace servosila_engineer
{
namespace camera
{
bool parseIoMethod(const std::string& text, IoMethod* method)
{
  if (text == "auto")
    *method = IoMethod::kAuto;
  else if (text == "userptr")
    *method = IoMethod::kUserptr;
  else if (text == "mmap")
    *method = IoMethod::kMmap;
  else
    return false;
  return true;
}

namespace
{
// Plain heap memory for USERPTR buffers, when the user gives no factory.
class HeapMemory : public FrameMemory
{
public:
  explicit HeapMemory(std::size_t n) : bytes_(n) {}
  std::uint8_t* data() override { return bytes_.data(); }
  std::size_t size() const override { return bytes_.size(); }

private:
  std::vector<std::uint8_t> bytes_;
};

int ioctlRetry(int fd, unsigned long request, void* arg)
{
  int r = 0;
  do
  {
    r = ::ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

}  // namespace

// The USERPTR buffers. A slot's memory is either in the pool (queued in the device or
// waiting to be) or lent out as a frame's FrameInfo::memory; a lent-out frame comes
// back through Return, from whichever thread lets go of it last, and is queued
// again at once. Shared with the frames, so it outlives the capture if they do.
struct V4L2Capture::Pool
{
  std::mutex mutex;
  int fd = -1;                                      // -1 once the capture has closed: frames coming back are freed
  bool streaming = false;                           // frames coming back are queued only while streaming
  std::size_t length = 0;                           // bytes in each buffer
  std::vector<std::unique_ptr<FrameMemory>> slots;  // null while lent out
  std::vector<bool> queued;
  unsigned queued_count = 0;
  std::string queue_error;  // the last QBUF failure of a returning frame
  int queue_errno = 0;
  std::condition_variable returned;  // a frame came back

  bool queueLocked(unsigned i)
  {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_USERPTR;
    b.index = i;
    b.m.userptr = reinterpret_cast<unsigned long>(slots[i]->data());
    b.length = static_cast<std::uint32_t>(length);
    if (ioctlRetry(fd, VIDIOC_QBUF, &b) != 0)
    {
      queue_errno = errno;
      queue_error = std::string("VIDIOC_QBUF (userptr) failed: ") + std::strerror(errno);
      return false;
    }
    queued[i] = true;
    ++queued_count;
    return true;
  }

  // Queues every slot that is in the pool and not queued; false on the first failure.
  bool queueAllLocked()
  {
    for (unsigned i = 0; i < slots.size(); ++i)
      if (slots[i] && !queued[i] && !queueLocked(i))
        return false;
    return true;
  }

  struct Return
  {
    std::shared_ptr<Pool> pool;
    unsigned index;
    void operator()(FrameMemory* m) const
    {
      std::unique_ptr<FrameMemory> owned(m);
      std::lock_guard<std::mutex> l(pool->mutex);
      if (pool->fd < 0 || index >= pool->slots.size() || pool->slots[index])
        return;  // the capture closed (or reallocated): the memory is freed here
      pool->slots[index] = std::move(owned);
      if (pool->streaming)
        pool->queueLocked(index);  // a failure is seen by the next grab()
      pool->returned.notify_all();
    }
  };
};

std::string V4L2Capture::ioMethod() const
{
  if (fd_ < 0)
    return std::string();
  return pool_ ? "userptr" : "mmap";
}

std::string controlKey(const char* name)
{
  std::string k;
  for (const char* p = name; *p != '\0'; ++p)
  {
    const char c = *p;
    if ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'))
      k += c;
    else if (c >= 'A' && c <= 'Z')
      k += static_cast<char>(c - 'A' + 'a');
    else if (!k.empty() && k.back() != '_')
      k += '_';
  }
  while (!k.empty() && k.back() == '_')
    k.pop_back();
  return k;
}

double MonotonicToRealtime::monotonicNow()
{
  return monotonicSeconds();
}

double MonotonicToRealtime::realtimeNow()
{
  return realtimeSeconds();
}

double MonotonicToRealtime::offsetNow()
{
  // The realtime read sits between two monotonic reads; the pair with the smallest
  // gap bounds the error best (a preemption between reads widens the gap).
  // Up to eight pairs, stopping at the first one read within 20 us.
  double best_gap = 1e9, best = 0.0;
  for (int i = 0; i < 8 && best_gap > 20e-6; ++i)
  {
    const double m1 = monotonicSeconds();
    const double r = realtimeSeconds();
    const double m2 = monotonicSeconds();
    if (m2 - m1 < best_gap)
    {
      best_gap = m2 - m1;
      best = r - 0.5 * (m1 + m2);
    }
  }
  return best;
}

V4L2Capture::V4L2Capture(const CaptureConfig& config) : config_(config) {}

V4L2Capture::~V4L2Capture()
{
  close();
}

int V4L2Capture::xioctl(unsigned long request, void* arg) const
{
  int r = 0;
  do
  {
    r = ::ioctl(fd_, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

std::string V4L2Capture::fail(const std::string& what)
{
  std::string e = config_.device + ": " + what;
  close();
  return e;
}

std::string V4L2Capture::describeFormats() const
{
  std::ostringstream s;
  v4l2_fmtdesc fd{};
  fd.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  for (fd.index = 0; xioctl(VIDIOC_ENUM_FMT, &fd) == 0; ++fd.index)
  {
    s << (fd.index ? "; " : "") << fourccToString(fd.pixelformat);
    v4l2_frmsizeenum fs{};
    fs.pixel_format = fd.pixelformat;
    for (fs.index = 0; xioctl(VIDIOC_ENUM_FRAMESIZES, &fs) == 0; ++fs.index)
    {
      if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE)
      {
        s << ' ' << fs.discrete.width << 'x' << fs.discrete.height;
      }
      else
      {
        s << ' ' << fs.stepwise.min_width << 'x' << fs.stepwise.min_height << ".." << fs.stepwise.max_width << 'x'
          << fs.stepwise.max_height;
        break;
      }
      if (fs.index >= 16)
      {
        s << " ...";
        break;
      }
    }
  }
  const std::string r = s.str();
  return r.empty() ? "no capture formats" : r;
}

std::string V4L2Capture::open()
{
  close();
  notes_.clear();
  PixelFormatInfo info;
  if (!lookupPixelFormat(config_.fourcc, &info))
  {
    return config_.device + ": pixel format " + fourccToString(config_.fourcc) +
           " is not supported (supported: " + supportedPixelFormats() + ")";
  }
  if (config_.width == 0 || config_.height == 0 || !(config_.fps > 0.0) || config_.buffers < 2 || config_.buffers > 32)
  {
    return config_.device + ": invalid configuration (width, height and fps > 0, 2..32 buffers)";
  }
  fd_ = ::open(config_.device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0)
  {
    std::string e = config_.device + ": cannot open: " + std::strerror(errno);
    fd_ = -1;
    return e;
  }
  v4l2_capability cap{};
  if (xioctl(VIDIOC_QUERYCAP, &cap) != 0)
  {
    return fail(std::string("VIDIOC_QUERYCAP failed (not a V4L2 device?): ") + std::strerror(errno));
  }
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING))
  {
    std::ostringstream s;
    s << "not a video capture device with streaming I/O (driver " << cap.driver << ", card '" << cap.card
      << "', capabilities 0x" << std::hex << caps << ")";
    return fail(s.str());
  }

  std::string e = setFormat();
  if (!e.empty())
    return fail(e);
  setFrameRate();
  return requestBuffers();
}

std::string V4L2Capture::setFormat()
{
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = config_.width;
  fmt.fmt.pix.height = config_.height;
  fmt.fmt.pix.pixelformat = config_.fourcc;
  fmt.fmt.pix.field = V4L2_FIELD_ANY;
  if (xioctl(VIDIOC_S_FMT, &fmt) != 0)
  {
    return ("VIDIOC_S_FMT " + fourccToString(config_.fourcc) + " " + std::to_string(config_.width) + "x" +
            std::to_string(config_.height) + " failed: " + std::strerror(errno) + "; the device offers " +
            describeFormats());
  }
  if (fmt.fmt.pix.width != config_.width || fmt.fmt.pix.height != config_.height ||
      fmt.fmt.pix.pixelformat != config_.fourcc)
  {
    std::ostringstream s;
    s << "requested " << fourccToString(config_.fourcc) << ' ' << config_.width << 'x' << config_.height
      << ", the driver chose " << fourccToString(fmt.fmt.pix.pixelformat) << ' ' << fmt.fmt.pix.width << 'x'
      << fmt.fmt.pix.height << "; the device offers " << describeFormats();
    return s.str();
  }
  format_.width = fmt.fmt.pix.width;
  format_.height = fmt.fmt.pix.height;
  format_.fourcc = fmt.fmt.pix.pixelformat;
  format_.bytes_per_line =
      std::max<std::uint32_t>(fmt.fmt.pix.bytesperline, packedBytesPerLine(config_.fourcc, config_.width));
  format_.size_image = std::max<std::uint32_t>(fmt.fmt.pix.sizeimage, format_.bytes_per_line * format_.height);
  return std::string();
}

void V4L2Capture::setFrameRate()
{
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  parm.parm.capture.timeperframe.numerator = 1000;
  parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(config_.fps * 1000.0));
  format_.fps = 0.0;
  if (xioctl(VIDIOC_S_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator != 0)
  {
    format_.fps =
        static_cast<double>(parm.parm.capture.timeperframe.denominator) / parm.parm.capture.timeperframe.numerator;
    if (std::fabs(format_.fps - config_.fps) > 0.01 * config_.fps)
    {
      std::ostringstream s;
      s << "requested " << config_.fps << " fps, the driver runs at " << format_.fps << " fps";
      notes_ = s.str();
    }
  }
  else
  {
    notes_ = "the driver does not take a frame rate (VIDIOC_S_PARM); it delivers what its source gives";
  }
}

std::string V4L2Capture::requestBuffers()
{
  if (config_.io_method != IoMethod::kMmap)
  {
    bool refused = false;
    const std::string e = requestUserptr(&refused);
    if (e.empty())
      return std::string();
    if (!refused || config_.io_method == IoMethod::kUserptr)
      return fail(e);
    // kAuto: the device does not take user memory, so frames are copied.
    notes_ += std::string(notes_.empty() ? "" : "; ") + "the device refused zero-copy capture (" + e +
              "): mmap buffers and one copy per frame";
  }
  return requestMmap();
}

std::string V4L2Capture::requestUserptr(bool* refused)
{
  // Asked first without allocating (REQBUFS with no buffers): drivers built on
  // videobuf2 say which memory they take; one that says nothing (v4l2loopback) is
  // not asked for USERPTR at all, as asking disturbed v4l2loopback's next writer.
  v4l2_requestbuffers probe{};
  probe.count = 0;
  probe.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  probe.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_REQBUFS, &probe) == 0 && !(probe.capabilities & V4L2_BUF_CAP_SUPPORTS_USERPTR))
  {
    *refused = true;
    return "the driver does not offer USERPTR buffers";
  }
  v4l2_requestbuffers req{};
  req.count = config_.buffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_USERPTR;
  if (xioctl(VIDIOC_REQBUFS, &req) != 0)
  {
    *refused = errno == EINVAL || errno == ENOTTY;
    return std::string("VIDIOC_REQBUFS (userptr) failed: ") + std::strerror(errno);
  }
  if (req.count < 2)
  {
    // Given back first: the mmap fallback's REQBUFS would find them allocated (EBUSY).
    v4l2_requestbuffers none{};
    none.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    none.memory = V4L2_MEMORY_USERPTR;
    xioctl(VIDIOC_REQBUFS, &none);
    *refused = true;
    return "the driver granted " + std::to_string(req.count) + " user-pointer buffers, at least 2 are needed";
  }
  auto pool = std::make_shared<Pool>();
  pool->fd = fd_;
  // Whole pages, as some drivers map user memory page by page.
  const std::size_t page = 4096;
  pool->length = (format_.size_image + page - 1) / page * page;
  pool->slots.resize(req.count);
  pool->queued.assign(req.count, false);
  for (auto& slot : pool->slots)
  {
    slot = config_.memory_factory ? config_.memory_factory(pool->length)
                                  : std::unique_ptr<FrameMemory>(new HeapMemory(pool->length));
    if (!slot || slot->data() == nullptr || slot->size() < pool->length)
      return "the frame memory factory gave no buffer of " + std::to_string(pool->length) + " bytes";
  }
  pool_ = pool;
  return std::string();
}

std::string V4L2Capture::requestMmap()
{
  v4l2_requestbuffers req{};
  req.count = config_.buffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_REQBUFS, &req) != 0)
  {
    return fail(std::string("VIDIOC_REQBUFS (mmap) failed: ") + std::strerror(errno));
  }
  if (req.count < 2)
  {
    return fail("the driver granted " + std::to_string(req.count) + " buffers, at least 2 are needed");
  }
  buffers_.resize(req.count);
  for (unsigned i = 0; i < req.count; ++i)
  {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(VIDIOC_QUERYBUF, &b) != 0)
    {
      return fail(std::string("VIDIOC_QUERYBUF failed: ") + std::strerror(errno));
    }
    void* p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED)
    {
      return fail(std::string("mmap of buffer ") + std::to_string(i) + " failed: " + std::strerror(errno));
    }
    buffers_[i].start = p;
    buffers_[i].length = b.length;
  }
  return std::string();
}

void V4L2Capture::unmapBuffers()
{
  for (Buffer& b : buffers_)
  {
    if (b.start != nullptr)
    {
      ::munmap(b.start, b.length);
    }
  }
  buffers_.clear();
}

void V4L2Capture::close()
{
  if (fd_ >= 0)
  {
    if (pool_)
    {
      // Frames still held stay valid (they own their memory) and are freed when let
      // go; none of them is queued again, and the fd is closed only after this.
      std::lock_guard<std::mutex> l(pool_->mutex);
      pool_->fd = -1;
      pool_->streaming = false;
    }
    if (streaming_)
    {
      int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      xioctl(VIDIOC_STREAMOFF, &type);
    }
    if (pool_)
    {
      // The device lets go of the user memory before the pool frees it.
      v4l2_requestbuffers req{};
      req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      req.memory = V4L2_MEMORY_USERPTR;
      xioctl(VIDIOC_REQBUFS, &req);
      pool_.reset();
    }
    unmapBuffers();
    ::close(fd_);
  }
  fd_ = -1;
  streaming_ = false;
  have_sequence_ = false;
  last_dequeue_ = 0.0;
}

std::string V4L2Capture::start()
{
  if (fd_ < 0)
  {
    return config_.device + ": start: the device is not open";
  }
  if (streaming_)
  {
    return std::string();
  }
  if (pool_)
  {
    std::lock_guard<std::mutex> l(pool_->mutex);
    // What is in the pool now; the frames still held are queued as they come back.
    pool_->streaming = true;
    if (!pool_->queueAllLocked())
    {
      pool_->streaming = false;
      std::string e = config_.device + ": " + pool_->queue_error;
      releaseQueued();
      return e;
    }
  }
  // STREAMOFF (or a fresh REQBUFS) left every buffer dequeued: queue them all, so
  // nothing captured before this call is ever delivered.
  for (unsigned i = 0; i < buffers_.size(); ++i)
  {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(VIDIOC_QBUF, &b) != 0)
    {
      std::string e = config_.device + ": VIDIOC_QBUF failed: " + std::strerror(errno);
      releaseQueued();
      return e;
    }
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(VIDIOC_STREAMON, &type) != 0)
  {
    std::string e = config_.device + ": VIDIOC_STREAMON failed: " + std::strerror(errno);
    releaseQueued();
    return e;
  }
  streaming_ = true;
  have_sequence_ = false;
  last_dequeue_ = 0.0;
  return std::string();
}

void V4L2Capture::releaseQueued()
{
  // STREAMOFF returns every queued buffer, streaming or not, so a failed start()
  // can be retried.
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (pool_)
  {
    std::lock_guard<std::mutex> l(pool_->mutex);
    pool_->streaming = false;
    xioctl(VIDIOC_STREAMOFF, &type);
    pool_->queued.assign(pool_->queued.size(), false);
    pool_->queued_count = 0;
    return;
  }
  xioctl(VIDIOC_STREAMOFF, &type);
}

std::string V4L2Capture::stop()
{
  if (fd_ < 0 || !streaming_)
  {
    streaming_ = false;
    return std::string();
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  int r = 0;
  if (pool_)
  {
    // Under the pool's lock, so no returning frame is queued in between; STREAMOFF
    // hands every queued buffer back.
    std::lock_guard<std::mutex> l(pool_->mutex);
    pool_->streaming = false;
    r = xioctl(VIDIOC_STREAMOFF, &type);
    pool_->queued.assign(pool_->queued.size(), false);
    pool_->queued_count = 0;
  }
  else
  {
    r = xioctl(VIDIOC_STREAMOFF, &type);
  }
  if (r != 0)
  {
    // The queues are in an unknown state: close, so the next open starts clean.
    std::string e = config_.device + ": VIDIOC_STREAMOFF failed: " + std::strerror(errno);
    close();
    return e;
  }
  streaming_ = false;
  return std::string();
}

namespace
{
// Waits for POLLIN on fd; kFrame when a buffer is ready.
FrameSource::GrabResult waitReadable(int fd, int timeout_ms, const std::string& device, CaptureStats* stats,
                                     std::string* error)
{
  pollfd p{};
  p.fd = fd;
  p.events = POLLIN;
  int r = 0;
  do
  {
    r = ::poll(&p, 1, timeout_ms);
  } while (r < 0 && errno == EINTR);
  if (r < 0)
  {
    *error = device + ": poll failed: " + std::strerror(errno);
    return FrameSource::GrabResult::kError;
  }
  if (r == 0)
  {
    ++stats->timeouts;
    return FrameSource::GrabResult::kTimeout;
  }
  if ((p.revents & (POLLERR | POLLHUP | POLLNVAL)) && !(p.revents & POLLIN))
  {
    *error = device + ": the device reported an error or hang-up (unplugged?)";
    return FrameSource::GrabResult::kGone;
  }
  return FrameSource::GrabResult::kFrame;
}

FrameSource::GrabResult dequeueFailed(const std::string& device, std::string* error)
{
  if (errno == EAGAIN)
    return FrameSource::GrabResult::kTimeout;
  *error = device + ": VIDIOC_DQBUF failed: " + std::strerror(errno);
  return (errno == ENODEV || errno == EIO || errno == ENXIO) ? FrameSource::GrabResult::kGone
                                                             : FrameSource::GrabResult::kError;
}

}  // namespace

FrameSource::GrabResult V4L2Capture::dequeue(std::uint32_t memory, int timeout_ms, v4l2_buffer* b, std::string* error)
{
  const GrabResult ready = waitReadable(fd_, timeout_ms, config_.device, &stats_, error);
  if (ready != GrabResult::kFrame)
    return ready;
  *b = v4l2_buffer{};
  b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b->memory = memory;
  if (xioctl(VIDIOC_DQBUF, b) != 0)
    return dequeueFailed(config_.device, error);
  return GrabResult::kFrame;
}

FrameInfo V4L2Capture::frameInfo(const v4l2_buffer& b)
{
  // Everything about the frame is read from the dequeued buffer now, before it is
  // queued again (re-queueing first gives the next frame's time).
  const double dequeued = MonotonicToRealtime::monotonicNow();
  const double dequeue_interval = last_dequeue_ > 0.0 ? dequeued - last_dequeue_ : 0.0;
  last_dequeue_ = dequeued;
  stats_.max_dequeue_interval = std::max(stats_.max_dequeue_interval, dequeue_interval);
  const double offset = MonotonicToRealtime::offsetNow();
  FrameInfo info;
  info.sequence = b.sequence;
  info.bytes_used = b.bytesused;
  const double buffer_time = static_cast<double>(b.timestamp.tv_sec) + 1e-6 * static_cast<double>(b.timestamp.tv_usec);
  const bool monotonic = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  const bool kernel_stamp = monotonic && buffer_time > 0.0;
  info.monotonic = kernel_stamp ? buffer_time : dequeued;
  if (!kernel_stamp)
    ++stats_.dequeue_stamped;  // later than the capture by the dequeue's delay: counted, not hidden
  info.stamp = info.monotonic + offset + config_.time_offset;

  if (have_sequence_ && b.sequence > last_sequence_ + 1)
  {
    // Frames lost between two buffers also take their time: a jump the clock does
    // not account for is a stale buffer before it (v4l2loopback can hand out a slot
    // it has not written since REQBUFS, with sequence 0), not a loss.
    const double fps = format_.fps > 0.0 ? format_.fps : config_.fps;
    const double by_time = std::floor((info.monotonic - last_monotonic_) * fps + 0.5) - 1.0;
    const std::uint64_t by_sequence = b.sequence - last_sequence_ - 1;
    const std::uint64_t lost =
        by_time <= 0.0 ? 0 : std::min<std::uint64_t>(by_sequence, static_cast<std::uint64_t>(by_time) + 1);
    stats_.dropped += lost;
    ++stats_.gaps;
    stats_.last_gap_from = last_sequence_;
    stats_.last_gap_to = b.sequence;
    stats_.last_gap_interval = dequeue_interval;
  }
  have_sequence_ = true;
  last_sequence_ = b.sequence;
  last_monotonic_ = info.monotonic;
  return info;
}

FrameSource::GrabResult V4L2Capture::checkBuffer(const v4l2_buffer& b, std::size_t length)
{
  if (b.flags & V4L2_BUF_FLAG_ERROR)
  {
    ++stats_.error_buffers;
    return GrabResult::kSkipped;
  }
  if (b.bytesused > length || format_.size_image > length)
  {
    // A driver's bytesused (or the negotiated frame size) beyond the buffer:
    // handing it on would read past the memory.
    ++stats_.oversized_buffers;
    return GrabResult::kSkipped;
  }
  if (b.bytesused < format_.size_image)
  {
    ++stats_.short_buffers;
    return GrabResult::kSkipped;
  }
  ++stats_.frames;
  return GrabResult::kFrame;
}

FrameSource::GrabResult V4L2Capture::grabUserptr(int timeout_ms, const FrameCallback& callback, std::string* error)
{
  {
    std::unique_lock<std::mutex> l(pool_->mutex);
    // A frame that came back while its QBUF failed (or any not yet queued) first.
    if (!pool_->queueAllLocked())
    {
      const int e = pool_->queue_errno;
      *error = config_.device + ": " + pool_->queue_error;
      return (e == ENODEV || e == EIO || e == ENXIO) ? GrabResult::kGone : GrabResult::kError;
    }
    if (pool_->queued_count == 0)
    {
      // Every buffer is held by the frames' users: wait (at most 100 ms) for one to
      // come back. The device drops what it captures meanwhile; the sequence numbers
      // count it.
      ++stats_.held_waits;
      const auto wait = std::chrono::milliseconds(std::max(0, std::min(timeout_ms, 100)));
      if (!pool_->returned.wait_for(l, wait, [this] { return pool_->queued_count > 0 || !pool_->streaming; }))
        return GrabResult::kHeld;
    }
  }
  v4l2_buffer b{};
  const GrabResult ready = dequeue(V4L2_MEMORY_USERPTR, timeout_ms, &b, error);
  if (ready != GrabResult::kFrame)
    return ready;
  std::shared_ptr<FrameMemory> frame;
  {
    std::lock_guard<std::mutex> l(pool_->mutex);
    if (b.index >= pool_->slots.size() || !pool_->slots[b.index] || !pool_->queued[b.index] ||
        b.m.userptr != reinterpret_cast<unsigned long>(pool_->slots[b.index]->data()))
    {
      *error = config_.device + ": VIDIOC_DQBUF returned a buffer that was not queued (index " +
               std::to_string(b.index) + ")";
      return GrabResult::kError;
    }
    pool_->queued[b.index] = false;
    --pool_->queued_count;
    frame.reset(pool_->slots[b.index].release(), Pool::Return{pool_, b.index});
  }
  FrameInfo info = frameInfo(b);
  const GrabResult result = checkBuffer(b, pool_->length);
  if (result != GrabResult::kFrame)
    return result;  // `frame` goes back to the pool and is queued again
  info.memory = frame;
  frame.reset();
  callback(info.memory->data(), format_.size_image, info);
  return result;
}

FrameSource::GrabResult V4L2Capture::grab(int timeout_ms, const FrameCallback& callback, std::string* error)
{
  if (fd_ < 0 || !streaming_)
  {
    *error = config_.device + ": not streaming";
    return GrabResult::kError;
  }
  if (pool_)
    return grabUserptr(timeout_ms, callback, error);
  v4l2_buffer b{};
  const GrabResult ready = dequeue(V4L2_MEMORY_MMAP, timeout_ms, &b, error);
  if (ready != GrabResult::kFrame)
    return ready;
  const FrameInfo info = frameInfo(b);
  const GrabResult result = b.index < buffers_.size() ? checkBuffer(b, buffers_[b.index].length) : GrabResult::kSkipped;
  if (b.index >= buffers_.size())
    ++stats_.oversized_buffers;
  if (result == GrabResult::kFrame)
    callback(static_cast<const std::uint8_t*>(buffers_[b.index].start), format_.size_image, info);
  if (xioctl(VIDIOC_QBUF, &b) != 0)
  {
    *error = config_.device + ": VIDIOC_QBUF failed: " + std::strerror(errno);
    return (errno == ENODEV || errno == EIO) ? GrabResult::kGone : GrabResult::kError;
  }
  return result;
}

std::string V4L2Capture::setControl(const std::string& name, std::int64_t value)
{
  if (fd_ < 0)
  {
    return config_.device + ": set control " + name + ": the device is not open";
  }
  v4l2_query_ext_ctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
  std::string known;
  while (xioctl(VIDIOC_QUERY_EXT_CTRL, &q) == 0)
  {
    const std::string key = controlKey(q.name);
    if (!(q.flags & V4L2_CTRL_FLAG_DISABLED) && q.type != V4L2_CTRL_TYPE_CTRL_CLASS)
    {
      if (key == name)
      {
        if (value < q.minimum || value > q.maximum)
        {
          std::ostringstream s;
          s << config_.device << ": control " << name << " = " << value << " is outside " << q.minimum << ".."
            << q.maximum;
          return s.str();
        }
        v4l2_ext_control c{};
        c.id = q.id;
        if (q.type == V4L2_CTRL_TYPE_INTEGER64)
          c.value64 = value;
        else
          c.value = static_cast<std::int32_t>(value);
        v4l2_ext_controls cs{};
        cs.which = V4L2_CTRL_WHICH_CUR_VAL;
        cs.count = 1;
        cs.controls = &c;
        if (xioctl(VIDIOC_S_EXT_CTRLS, &cs) != 0)
        {
          return config_.device + ": VIDIOC_S_EXT_CTRLS " + name + " = " + std::to_string(value) +
                 " failed: " + std::strerror(errno);
        }
        return std::string();
      }
      known += (known.empty() ? "" : ", ") + key;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
  }
  return config_.device + ": no control named " + name + " (the device has: " + (known.empty() ? "none" : known) + ")";
}

std::vector<std::pair<std::string, std::int64_t>> V4L2Capture::listControls() const
{
  std::vector<std::pair<std::string, std::int64_t>> out;
  for (const auto& c : queryControls())
  {
    out.emplace_back(c.name, c.value);
  }
  return out;
}

std::string V4L2Capture::probe()
{
  if (fd_ < 0)
  {
    return config_.device + ": not open";
  }
  v4l2_capability cap{};
  if (xioctl(VIDIOC_QUERYCAP, &cap) != 0)
  {
    return config_.device + ": VIDIOC_QUERYCAP failed while idle: " + std::strerror(errno);
  }
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE))
  {
    return config_.device + ": no longer offers video capture (a loopback device whose producer left?)";
  }
  return std::string();
}

std::vector<ControlInfo> V4L2Capture::queryControls() const
{
  std::vector<ControlInfo> out;
  if (fd_ < 0)
  {
    return out;
  }
  v4l2_query_ext_ctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (xioctl(VIDIOC_QUERY_EXT_CTRL, &q) == 0)
  {
    const bool menu = q.type == V4L2_CTRL_TYPE_MENU || q.type == V4L2_CTRL_TYPE_INTEGER_MENU;
    if (!(q.flags & V4L2_CTRL_FLAG_DISABLED) && (q.type == V4L2_CTRL_TYPE_INTEGER || q.type == V4L2_CTRL_TYPE_BOOLEAN ||
                                                 menu || q.type == V4L2_CTRL_TYPE_INTEGER64))
    {
      ControlInfo info;
      info.name = controlKey(q.name);
      info.label = q.name;
      info.type = q.type == V4L2_CTRL_TYPE_BOOLEAN ? ControlInfo::Type::kBoolean
                  : menu                           ? ControlInfo::Type::kMenu
                                                   : ControlInfo::Type::kInteger;
      info.minimum = q.minimum;
      info.maximum = q.maximum;
      info.step = q.step == 0 ? 1 : static_cast<std::int64_t>(q.step);
      info.default_value = q.default_value;
      info.read_only = (q.flags & (V4L2_CTRL_FLAG_READ_ONLY | V4L2_CTRL_FLAG_GRABBED)) != 0;
      v4l2_ext_control c{};
      c.id = q.id;
      v4l2_ext_controls cs{};
      cs.which = V4L2_CTRL_WHICH_CUR_VAL;
      cs.count = 1;
      cs.controls = &c;
      if (xioctl(VIDIOC_G_EXT_CTRLS, &cs) == 0)
      {
        info.value = q.type == V4L2_CTRL_TYPE_INTEGER64 ? c.value64 : c.value;
      }
      else
      {
        info.value = q.default_value;  // write-only (e.g. a button-like control)
      }
      if (menu)
      {
        for (std::int64_t i = q.minimum; i <= q.maximum && i - q.minimum < 256; ++i)
        {
          v4l2_querymenu m{};
          m.id = q.id;
          m.index = static_cast<std::uint32_t>(i);
          if (xioctl(VIDIOC_QUERYMENU, &m) == 0)
          {
            info.menu.emplace_back(i, q.type == V4L2_CTRL_TYPE_MENU ? std::string(reinterpret_cast<char*>(m.name))
                                                                    : std::to_string(m.value));
          }
        }
      }
      out.push_back(info);
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  return out;
}

}  // namespace camera
}  // namespace servosila_engineer
