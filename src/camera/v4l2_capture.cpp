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
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <sstream>

#include "servosila_engineer/camera/pixel_format.h"

namespace servosila_engineer
{
namespace camera
{
namespace
{
}  // namespace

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

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = config_.width;
  fmt.fmt.pix.height = config_.height;
  fmt.fmt.pix.pixelformat = config_.fourcc;
  fmt.fmt.pix.field = V4L2_FIELD_ANY;
  if (xioctl(VIDIOC_S_FMT, &fmt) != 0)
  {
    return fail("VIDIOC_S_FMT " + fourccToString(config_.fourcc) + " " + std::to_string(config_.width) + "x" +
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
    return fail(s.str());
  }
  format_.width = fmt.fmt.pix.width;
  format_.height = fmt.fmt.pix.height;
  format_.fourcc = fmt.fmt.pix.pixelformat;
  format_.bytes_per_line =
      std::max<std::uint32_t>(fmt.fmt.pix.bytesperline, packedBytesPerLine(config_.fourcc, config_.width));
  format_.size_image = std::max<std::uint32_t>(fmt.fmt.pix.sizeimage, format_.bytes_per_line * format_.height);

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
    if (streaming_)
    {
      int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      xioctl(VIDIOC_STREAMOFF, &type);
    }
    unmapBuffers();
    ::close(fd_);
  }
  fd_ = -1;
  streaming_ = false;
  have_sequence_ = false;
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
  return std::string();
}

void V4L2Capture::releaseQueued()
{
  // STREAMOFF returns every queued buffer, streaming or not, so a failed start()
  // can be retried.
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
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
  if (xioctl(VIDIOC_STREAMOFF, &type) != 0)
  {
    // The queues are in an unknown state: close, so the next open starts clean.
    std::string e = config_.device + ": VIDIOC_STREAMOFF failed: " + std::strerror(errno);
    close();
    return e;
  }
  streaming_ = false;
  return std::string();
}

FrameSource::GrabResult V4L2Capture::grab(int timeout_ms, const FrameCallback& callback, std::string* error)
{
  if (fd_ < 0 || !streaming_)
  {
    *error = config_.device + ": not streaming";
    return GrabResult::kError;
  }
  pollfd p{};
  p.fd = fd_;
  p.events = POLLIN;
  int r = 0;
  do
  {
    r = ::poll(&p, 1, timeout_ms);
  } while (r < 0 && errno == EINTR);
  if (r < 0)
  {
    *error = config_.device + ": poll failed: " + std::strerror(errno);
    return GrabResult::kError;
  }
  if (r == 0)
  {
    ++stats_.timeouts;
    return GrabResult::kTimeout;
  }
  if (p.revents & (POLLERR | POLLHUP | POLLNVAL))
  {
    if (!(p.revents & POLLIN))
    {
      *error = config_.device + ": the device reported an error or hang-up (unplugged?)";
      return GrabResult::kGone;
    }
  }
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_DQBUF, &b) != 0)
  {
    if (errno == EAGAIN)
    {
      return GrabResult::kTimeout;
    }
    *error = config_.device + ": VIDIOC_DQBUF failed: " + std::strerror(errno);
    return (errno == ENODEV || errno == EIO || errno == ENXIO) ? GrabResult::kGone : GrabResult::kError;
  }
  // Everything about the frame is read from the dequeued buffer now, before it is
  // queued again (re-queueing first gives the next frame's time).
  const double offset = MonotonicToRealtime::offsetNow();
  FrameInfo info;
  info.sequence = b.sequence;
  info.bytes_used = b.bytesused;
  const double buffer_time = static_cast<double>(b.timestamp.tv_sec) + 1e-6 * static_cast<double>(b.timestamp.tv_usec);
  const bool monotonic = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  const bool kernel_stamp = monotonic && buffer_time > 0.0;
  info.monotonic = kernel_stamp ? buffer_time : MonotonicToRealtime::monotonicNow();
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
  }
  have_sequence_ = true;
  last_sequence_ = b.sequence;
  last_monotonic_ = info.monotonic;

  GrabResult result = GrabResult::kFrame;
  if (b.flags & V4L2_BUF_FLAG_ERROR)
  {
    ++stats_.error_buffers;
    result = GrabResult::kSkipped;
  }
  else if (b.index >= buffers_.size() || b.bytesused > buffers_[b.index].length ||
           format_.size_image > buffers_[b.index].length)
  {
    // A driver's bytesused (or the negotiated frame size) beyond the buffer it mapped:
    // handing it on would read past the mapping.
    ++stats_.oversized_buffers;
    result = GrabResult::kSkipped;
  }
  else if (b.bytesused < format_.size_image)
  {
    ++stats_.short_buffers;
    result = GrabResult::kSkipped;
  }
  else
  {
    ++stats_.frames;
    callback(static_cast<const std::uint8_t*>(buffers_[b.index].start), format_.size_image, info);
  }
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
