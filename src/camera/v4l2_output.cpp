#include "servosila_engineer/camera/v4l2_output.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "servosila_engineer/camera/pixel_format.h"

namespace servosila_engineer
{
namespace camera
{
V4L2Output::~V4L2Output()
{
  close();
}

std::string V4L2Output::open(const std::string& device, std::uint32_t width, std::uint32_t height, std::uint32_t fourcc,
                             double fps)
{
  close();
  device_ = device;
  frame_size_ = packedFrameSize(fourcc, width, height);
  if (frame_size_ == 0)
  {
    return device + ": pixel format " + fourccToString(fourcc) + " is not supported";
  }
  fd_ = ::open(device.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0)
  {
    return device + ": cannot open for writing: " + std::strerror(errno);
  }
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  fmt.fmt.pix.width = width;
  fmt.fmt.pix.height = height;
  fmt.fmt.pix.pixelformat = fourcc;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = static_cast<std::uint32_t>(packedBytesPerLine(fourcc, width));
  fmt.fmt.pix.sizeimage = static_cast<std::uint32_t>(frame_size_);
  if (::ioctl(fd_, VIDIOC_S_FMT, &fmt) != 0)
  {
    std::string e = device + ": VIDIOC_S_FMT (output) failed: " + std::strerror(errno);
    close();
    return e;
  }
  if (fmt.fmt.pix.width != width || fmt.fmt.pix.height != height || fmt.fmt.pix.pixelformat != fourcc)
  {
    close();
    return device + ": the output device did not take " + fourccToString(fourcc) + " " + std::to_string(width) + "x" +
           std::to_string(height);
  }
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  parm.parm.output.timeperframe.numerator = 1000;
  parm.parm.output.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(fps * 1000.0));
  ::ioctl(fd_, VIDIOC_S_PARM, &parm);  // v4l2loopback uses it for its capture side's rate
  return std::string();
}

void V4L2Output::close()
{
  if (fd_ >= 0)
  {
    ::close(fd_);
  }
  fd_ = -1;
}

std::string V4L2Output::write(const std::uint8_t* data, std::size_t size)
{
  if (fd_ < 0)
  {
    return device_ + ": write: not open";
  }
  std::size_t done = 0;
  while (done < size)
  {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n < 0)
    {
      if (errno == EINTR)
        continue;
      return device_ + ": write failed: " + std::strerror(errno);
    }
    done += static_cast<std::size_t>(n);
  }
  return std::string();
}

namespace
{
std::uint8_t patternByte(std::size_t i, std::uint32_t counter)
{
  return static_cast<std::uint8_t>((i * 7u + (i >> 8) * 13u + (counter % kTestFramePhases) * 31u) & 0xFFu);
}

void writeHeader(std::vector<std::uint8_t>* f, std::uint32_t counter)
{
  for (std::size_t k = 0; k < 8 && k < f->size(); ++k)
  {
    (*f)[k] = static_cast<std::uint8_t>((counter >> (8 * (k % 4))) & 0xFFu);
  }
}

}  // namespace

std::vector<std::uint8_t> makeTestFrame(std::size_t size, std::uint32_t counter)
{
  std::vector<std::uint8_t> f(size);
  for (std::size_t i = 0; i < size; ++i)
  {
    f[i] = patternByte(i, counter);
  }
  writeHeader(&f, counter);
  return f;
}

TestFrameGenerator::TestFrameGenerator(std::size_t size)
{
  for (std::uint32_t phase = 0; phase < kTestFramePhases; ++phase)
  {
    bodies_.push_back(makeTestFrame(size, phase));
  }
}

const std::vector<std::uint8_t>& TestFrameGenerator::frame(std::uint32_t counter)
{
  std::vector<std::uint8_t>& f = bodies_[counter % kTestFramePhases];
  writeHeader(&f, counter);
  return f;
}

std::int64_t checkTestFrame(const std::uint8_t* data, std::size_t size)
{
  if (size < 8)
  {
    return -1;
  }
  std::uint32_t a = 0, b = 0;
  for (std::size_t k = 0; k < 4; ++k)
  {
    a |= static_cast<std::uint32_t>(data[k]) << (8 * k);
    b |= static_cast<std::uint32_t>(data[k + 4]) << (8 * k);
  }
  if (a != b)
  {
    return -1;
  }
  for (std::size_t i = 8; i < size; ++i)
  {
    if (data[i] != patternByte(i, a))
    {
      return -1;
    }
  }
  return a;
}

}  // namespace camera
}  // namespace servosila_engineer
