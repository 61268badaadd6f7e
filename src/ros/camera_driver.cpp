#include "servosila_engineer/ros/camera_driver.h"
#include "servosila_engineer/ros/diagnostics_timer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <pthread.h>
#include <sched.h>

#include <ros/names.h>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "servosila_engineer/camera/pixel_format.h"
#include "servosila_engineer/camera/replay_source.h"
#include "servosila_engineer/camera/v4l2_capture.h"
#include "servosila_engineer/image/convert.h"
#include "servosila_engineer/ros/params.h"
#include "servosila_engineer/ros/stamp_board.h"

namespace servosila_engineer
{
CameraDriver::CameraDriver(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), private_nh_(private_nh)
{
}

CameraDriver::~CameraDriver()
{
  stop();
}

namespace
{
// The numeric parameters' ranges; 0 for stall_timeout and max_stereo_skew becomes the
// default derived from fps.
void checkRanges(const ros::NodeHandle& p, int width, int height, int buffers, CameraParams* params)
{
  CameraParams& r = *params;
  if (width < 1 || width > 16384)
    badParam(p, "width", std::to_string(width) + " is out of range 1..16384");
  if (height < 1 || height > 16384)
    badParam(p, "height", std::to_string(height) + " is out of range 1..16384");
  if (!(r.capture.fps > 0.0 && r.capture.fps <= 1000.0))
    badParam(p, "fps", std::to_string(r.capture.fps) + " is out of range (0, 1000]");
  if (buffers < 2 || buffers > 32)
    badParam(p, "buffers", std::to_string(buffers) + " is out of range 2..32");
  if (!std::isfinite(r.capture.time_offset) || std::fabs(r.capture.time_offset) > 10.0)
    badParam(p, "time_offset", "must be within [-10, 10] s");
  if (!(r.reconnect_interval > 0.0 && r.reconnect_interval <= 3600.0))
    badParam(p, "reconnect_interval", "must be in (0, 3600] s");
  if (r.realtime_priority < 0 || r.realtime_priority > 99)
    badParam(p, "realtime_priority", std::to_string(r.realtime_priority) + " is out of range 0..99");
  if (!std::isfinite(r.stall_timeout) || r.stall_timeout < 0.0 || r.stall_timeout > 60.0)
    badParam(p, "stall_timeout", "must be within [0, 60] s (0: four frame periods, at least 0.1 s)");
  if (r.stall_timeout == 0.0)
    r.stall_timeout = std::max(0.1, 4.0 / r.capture.fps);
  if (!std::isfinite(r.max_stereo_skew) || r.max_stereo_skew < 0.0 || r.max_stereo_skew > 10.0)
    badParam(p, "max_stereo_skew", "must be within [0, 10] s (0: half a frame period)");
  if (r.max_stereo_skew == 0.0)
    r.max_stereo_skew = 0.5 / r.capture.fps;
}

// ~controls: a map of V4L2 control name to an integer or a boolean.
std::map<std::string, int> readControls(const ros::NodeHandle& p)
{
  std::map<std::string, int> r;
  XmlRpc::XmlRpcValue controls;
  if (p.getParam("controls", controls))
  {
    if (controls.getType() != XmlRpc::XmlRpcValue::TypeStruct)
      badParam(p, "controls", "must be a map of control name to integer value");
    for (auto& kv : controls)
    {
      if (kv.second.getType() == XmlRpc::XmlRpcValue::TypeInt)
        r[kv.first] = static_cast<int>(kv.second);
      else if (kv.second.getType() == XmlRpc::XmlRpcValue::TypeBoolean)
        r[kv.first] = static_cast<bool>(kv.second) ? 1 : 0;
      else
        badParam(p, "controls/" + kv.first, "must be an integer or a boolean");
    }
  }
  return r;
}
}  // namespace

CameraParams CameraDriver::readParams() const
{
  const ros::NodeHandle& p = private_nh_;
  CameraParams r;
  int width = static_cast<int>(r.capture.width), height = static_cast<int>(r.capture.height);
  int buffers = static_cast<int>(r.capture.buffers);
  readParam(p, "device", &r.capture.device, "a string (/dev/videoN or a /dev/v4l link)");
  readParam(p, "width", &width, "an integer (px)");
  readParam(p, "height", &height, "an integer (px)");
  readParam(p, "fps", &r.capture.fps, "a number (Hz)");
  readParam(p, "pixel_format", &r.pixel_format, "a FourCC string (YUYV, GRBG, ...)");
  readParam(p, "encoding", &r.encoding, "a string");
  readParam(p, "frame_id", &r.frame_id, "a string");
  readParam(p, "camera_name", &r.camera_name, "a string");
  readParam(p, "camera_info_url", &r.camera_info_url, "a string (file:// or package:// URL)");
  readParam(p, "distortion_model", &r.distortion_model, "a string (plumb_bob, rational_polynomial or equidistant)");
  if (!r.distortion_model.empty() && camera::distortionCoefficients(r.distortion_model) == 0)
    badParam(p, "distortion_model",
             "'" + r.distortion_model + "' is not plumb_bob, rational_polynomial or equidistant");
  readParam(p, "replay_file", &r.replay_file, "a string (path)");
  readParam(p, "buffers", &buffers, "an integer");
  readParam(p, "lazy", &r.lazy, "a boolean");
  readParam(p, "time_offset", &r.capture.time_offset, "a number (s)");
  readParam(p, "reconnect_interval", &r.reconnect_interval, "a number (s)");
  readParam(p, "realtime_priority", &r.realtime_priority, "an integer (0, or 1..99)");
  readParam(p, "stall_timeout", &r.stall_timeout, "a number (s)");
  readParam(p, "stereo_peer", &r.stereo_peer, "a string (camera namespace)");
  readParam(p, "max_stereo_skew", &r.max_stereo_skew, "a number (s)");
  readParam(p, "io_method", &r.io_method, "a string (auto, userptr or mmap)");
  if (!camera::parseIoMethod(r.io_method, &r.capture.io_method))
    badParam(p, "io_method", "'" + r.io_method + "' is not auto, userptr or mmap");
  checkRanges(p, width, height, buffers, &r);
  r.capture.width = static_cast<std::uint32_t>(width);
  r.capture.height = static_cast<std::uint32_t>(height);
  r.capture.buffers = static_cast<unsigned>(buffers);
  r.capture.fourcc = camera::pixelFormatFromName(r.pixel_format);
  camera::PixelFormatInfo info;
  if (!camera::lookupPixelFormat(r.capture.fourcc, &info))
  {
    badParam(p, "pixel_format",
             "'" + r.pixel_format + "' is not supported (supported: " + camera::supportedPixelFormats() + ")");
  }
  if (r.encoding.empty())
  {
    r.encoding = info.encoding;
  }
  // A YUYV camera as yuv422 (UYVY), which Debian 12's cv_bridge decodes and
  // yuv422_yuy2 it does not: the bytes are reordered in the pass that copies them.
  r.to_uyvy = r.capture.fourcc == camera::pixelFormatFromName("YUYV") && r.encoding == "yuv422";
  r.controls = readControls(p);
  return r;
}

namespace
{
// A pooled capture buffer that is a sensor_msgs::Image's data: the device writes the
// frame into the message, which is published as it is (no copy).
class ImageMemory : public camera::FrameMemory
{
public:
  explicit ImageMemory(std::size_t n) : image(new sensor_msgs::Image)
  {
    image->data.resize(n);
    data_ = image->data.data();
    size_ = n;
  }
  std::uint8_t* data() override { return data_; }
  std::size_t size() const override { return size_; }

  // Its data keeps its capacity (never grown), so data_ stays valid.
  std::unique_ptr<sensor_msgs::Image> image;

private:
  std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace

// The copy path's messages, recycled: a message whose last holder let go comes back
// here with its data's memory, so the next frame is one memcpy into memory already
// touched, instead of an allocation, a zero fill and page faults. Shared with the
// messages' deleters, so it outlives the driver if they do.
class CameraDriver::MessagePool : public std::enable_shared_from_this<MessagePool>
{
public:
  explicit MessagePool(std::size_t max_free) : max_free_(max_free) {}
  sensor_msgs::ImagePtr get(std::size_t n)
  {
    std::unique_ptr<sensor_msgs::Image> m;
    {
      std::lock_guard<std::mutex> l(mutex_);
      if (!free_.empty())
      {
        m = std::move(free_.back());
        free_.pop_back();
      }
    }
    if (!m)
      m.reset(new sensor_msgs::Image);
    if (m->data.size() != n)
      m->data.resize(n);
    std::shared_ptr<MessagePool> self = shared_from_this();
    return sensor_msgs::ImagePtr(m.release(), [self](sensor_msgs::Image* p) { self->put(p); });
  }

private:
  void put(sensor_msgs::Image* p)
  {
    std::unique_ptr<sensor_msgs::Image> m(p);
    std::lock_guard<std::mutex> l(mutex_);
    if (free_.size() < max_free_)
      free_.push_back(std::move(m));
  }
  const std::size_t max_free_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<sensor_msgs::Image>> free_;
};

void CameraDriver::setUpDiagnostics()
{
  const auto& c = params_.capture;
  updater_.reset(new diagnostic_updater::Updater(nh_, private_nh_, private_nh_.getNamespace()));
  updater_->setHardwareID(c.device);
  min_freq_ = max_freq_ = c.fps;
  frequency_.reset(new diagnostic_updater::FrequencyStatus(
      diagnostic_updater::FrequencyStatusParam(&min_freq_, &max_freq_, 0.1, 5)));
  updater_->add("frequency",
                [this](diagnostic_updater::DiagnosticStatusWrapper& status)
                {
                  bool streaming = false;
                  {
                    std::lock_guard<std::mutex> l(mutex_);
                    streaming = state_ == State::kStreaming;
                  }
                  if (streaming)
                  {
                    frequency_->run(status);
                  }
                  else
                  {
                    // Lazy and idle (or disconnected, reported by "capture"): no rate to judge.
                    frequency_->clear();
                    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "not streaming");
                  }
                });
  updater_->add("capture", this, &CameraDriver::diagnose);
  updater_->add("calibration", calibration_.get(), &CameraCalibrationServer::diagnose);
  board_key_ = nh_.getNamespace();
  if (!params_.stereo_peer.empty())
  {
    peer_key_ = params_.stereo_peer[0] == '/'
                    ? params_.stereo_peer
                    : ros::names::clean(ros::names::parentNamespace(board_key_) + "/" + params_.stereo_peer);
    updater_->add("stereo skew", this, &CameraDriver::diagnoseSkew);
  }
  // One forced update per ~diagnostic_period (ros/diagnostics_timer.h), not a 10 Hz poll.
  diagnostics_timer_.start(nh_, updater_.get());
}

void CameraDriver::start()
{
  params_ = readParams();
  messages_ = std::make_shared<MessagePool>(params_.capture.buffers);
  params_.capture.memory_factory = [](std::size_t n)
  { return std::unique_ptr<camera::FrameMemory>(new ImageMemory(n)); };
  const auto& c = params_.capture;
  if (params_.replay_file.empty())
  {
    source_.reset(new camera::V4L2Capture(c));
  }
  else
  {
    camera::CaptureConfig rc = c;
    rc.device = params_.replay_file;
    source_.reset(new camera::ReplaySource(rc));
  }
  ROS_INFO_STREAM("camera " << params_.camera_name << ": "
                            << (params_.replay_file.empty() ? c.device : "replay " + params_.replay_file) << ", "
                            << camera::fourccToString(c.fourcc) << " " << c.width << "x" << c.height << "@" << c.fps
                            << " -> " << params_.encoding << ", frame " << params_.frame_id << ", " << c.buffers
                            << " buffers, lazy " << (params_.lazy ? "yes" : "no") << ", time_offset " << c.time_offset
                            << " s, reconnect every " << params_.reconnect_interval << " s, " << params_.controls.size()
                            << " controls, io_method " << params_.io_method);

  // In the camera's namespace, beside image_raw: cameracalibrator calls <ns>/set_camera_info.
  try
  {
    calibration_.reset(new CameraCalibrationServer(nh_, params_.camera_name, params_.camera_info_url,
                                                   params_.distortion_model, static_cast<int>(c.width),
                                                   static_cast<int>(c.height)));
  }
  catch (const std::invalid_argument& e)
  {
    badParam(private_nh_, "camera_info_url", e.what());
  }

  setUpDiagnostics();
  controls_.reset(new CameraControlServer(
      private_nh_, [this](const std::string& n, std::int64_t v) { return setControl(n, v); },
      [this] { return queryControls(); }));
  it_.reset(new image_transport::ImageTransport(nh_));
  auto cb = [this](const image_transport::SingleSubscriberPublisher&) { connectionChanged(); };
  auto info_cb = [this](const ros::SingleSubscriberPublisher&) { connectionChanged(); };
  running_ = true;
  // A short queue: a slow subscriber loses frames rather than getting old ones.
  pub_ = it_->advertiseCamera("image_raw", 5, cb, cb, info_cb, info_cb);
  has_color_ = image::isSupportedEncoding(params_.encoding) && params_.encoding != "rgb8";
  if (has_color_)
  {
    color_messages_ = std::make_shared<MessagePool>(4);
    color_pub_ = it_->advertise("image_color", 2, cb, cb);
  }
  has_mono_ = image::isSupportedEncoding(params_.encoding) || params_.encoding == "mono8";
  if (has_mono_)
  {
    mono_messages_ = std::make_shared<MessagePool>(4);
    mono_pub_ = it_->advertise("image_mono", 2, cb, cb);
  }
  thread_ = std::thread(&CameraDriver::captureLoop, this);
}

void CameraDriver::stop()
{
  if (!running_.exchange(false))
  {
    return;
  }
  {
    std::lock_guard<std::mutex> l(mutex_);
  }
  wake_.notify_all();
  if (thread_.joinable())
  {
    thread_.join();
  }
  diagnostics_timer_.stop();
  // After the capture thread (which refreshes it) and before the device closes.
  controls_.reset();
  {
    std::lock_guard<std::mutex> l(device_mutex_);
    if (source_)
    {
      source_->close();
    }
  }
  StampBoard::instance().forget(board_key_);
  pub_.shutdown();
  color_pub_.shutdown();
  mono_pub_.shutdown();
}

bool CameraDriver::wanted() const
{
  return !params_.lazy || pub_.getNumSubscribers() > 0 || (has_color_ && color_pub_.getNumSubscribers() > 0) ||
         (has_mono_ && mono_pub_.getNumSubscribers() > 0);
}

void CameraDriver::connectionChanged()
{
  {
    std::lock_guard<std::mutex> l(mutex_);
  }
  wake_.notify_all();
}

const char* CameraDriver::stateName(State s)
{
  switch (s)
  {
    case State::kDisconnected:
      return "disconnected";
    case State::kIdle:
      return "idle";
    case State::kStreaming:
      return "streaming";
  }
  return "?";
}

void CameraDriver::setState(State s, const std::string& why)
{
  std::lock_guard<std::mutex> l(mutex_);
  // Only a change of state, or a new reason for being disconnected, is logged.
  if (s == state_ && (s != State::kDisconnected || why == last_error_))
  {
    return;
  }
  // Logged once per change, not per retry.
  if (s == State::kDisconnected)
    ROS_WARN("camera %s: %s%s%s", params_.camera_name.c_str(), stateName(s), why.empty() ? "" : ": ", why.c_str());
  else
    ROS_INFO("camera %s: %s", params_.camera_name.c_str(), stateName(s));
  state_ = s;
  if (!why.empty())
    last_error_ = why;
}

void CameraDriver::applyControls()
{
  auto* v4l2 = dynamic_cast<camera::V4L2Capture*>(source_.get());
  if (v4l2 == nullptr)
  {
    return;
  }
  for (const auto& kv : params_.controls)
  {
    const std::string e = v4l2->setControl(kv.first, kv.second);
    if (!e.empty())
    {
      ROS_WARN("camera %s: %s", params_.camera_name.c_str(), e.c_str());
    }
  }
}

void CameraDriver::captureLoop()
{
  // Named for top -H and the benchmark's per-thread figures (at most 15 characters).
  pthread_setname_np(pthread_self(), ("cap " + params_.camera_name).substr(0, 15).c_str());
  if (params_.realtime_priority > 0)
  {
    // The thread only waits in poll() and copies a frame: real-time priority keeps
    // it from queueing behind processing when the CPU is busy.
    sched_param sp{};
    sp.sched_priority = params_.realtime_priority;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (e != 0)
      ROS_WARN("camera %s: cannot use SCHED_FIFO priority %d (%s); normal scheduling", params_.camera_name.c_str(),
               params_.realtime_priority, std::strerror(e));
  }
  // A stall is stall_timeout (default 4 frame periods, at least 100 ms) without a frame; the first frame
  // after STREAMON gets 2 s, as many cameras take a few hundred ms to start.
  const int stall_ms = static_cast<int>(std::ceil(1000.0 * params_.stall_timeout));
  const int first_frame_ms = std::max(stall_ms, 2000);
  bool first_frame = true;
  bool ever_opened = false;
  while (running_)
  {
    if (!source_->isOpen() && !openSource(&ever_opened))
      continue;
    if (!wanted())
    {
      idle();
      continue;
    }
    if (!source_->streaming())
    {
      if (!startStreaming())
        continue;
      first_frame = true;
    }
    grabFrame(first_frame ? first_frame_ms : stall_ms, &first_frame);
  }
}

bool CameraDriver::openSource(bool* ever_opened)
{
  std::string e;
  {
    std::lock_guard<std::mutex> l(device_mutex_);
    e = source_->open();
    if (e.empty())
      applyControls();
  }
  if (!e.empty())
  {
    setState(State::kDisconnected, e);
    std::unique_lock<std::mutex> l(mutex_);
    wake_.wait_for(l, std::chrono::duration<double>(params_.reconnect_interval), [this] { return !running_; });
    return false;
  }
  if (*ever_opened)
  {
    ++reconnects_;
  }
  *ever_opened = true;
  const std::string io = source_->ioMethod();
  io_method_ = io == "userptr" ? 2 : io == "mmap" ? 1 : 3;
  ROS_INFO("camera %s: capture I/O %s", params_.camera_name.c_str(),
           io == "userptr" ? "userptr: zero-copy, frames published in the memory the device wrote"
                           : (io + ": one copy per frame").c_str());
  if (!source_->notes().empty())
  {
    ROS_WARN("camera %s: %s", params_.camera_name.c_str(), source_->notes().c_str());
  }
  controls_->refresh();
  setState(State::kIdle, "");
  return true;
}

void CameraDriver::idle()
{
  if (source_->streaming())
  {
    std::string e;
    {
      // Under the device lock, as setControl's ioctls: stop() may close the fd.
      std::lock_guard<std::mutex> l(device_mutex_);
      e = source_->stop();
    }
    if (!e.empty())
      ROS_WARN("camera %s: %s", params_.camera_name.c_str(), e.c_str());
  }
  setState(State::kIdle, "");
  // Nobody listens: sleep until a subscriber comes (no polling, no CPU).
  {
    std::unique_lock<std::mutex> l(mutex_);
    wake_.wait_for(l, std::chrono::seconds(1), [this] { return !running_ || wanted(); });
  }
  // Idle is not blind: a device unplugged while nobody watches is noticed here.
  std::string gone;
  {
    std::lock_guard<std::mutex> l(device_mutex_);
    gone = source_->probe();
  }
  if (!gone.empty())
  {
    closeSource();
    setState(State::kDisconnected, gone);
  }
}

bool CameraDriver::startStreaming()
{
  std::string e;
  {
    std::lock_guard<std::mutex> l(device_mutex_);
    e = source_->start();
  }
  if (!e.empty())
  {
    closeSource();
    setState(State::kDisconnected, e);
    std::unique_lock<std::mutex> l(mutex_);
    wake_.wait_for(l, std::chrono::duration<double>(params_.reconnect_interval), [this] { return !running_; });
    return false;
  }
  setState(State::kStreaming, "");
  return true;
}

void CameraDriver::grabFrame(int timeout_ms, bool* first_frame)
{
  std::string err;
  const auto r = source_->grab(
      timeout_ms, [this](const std::uint8_t* d, std::size_t n, const camera::FrameInfo& info) { publish(d, n, info); },
      &err);
  const camera::CaptureStats st = source_->stats();
  dropped_ = st.dropped;
  error_buffers_ = st.error_buffers;
  short_buffers_ = st.short_buffers;
  oversized_buffers_ = st.oversized_buffers;
  dequeue_stamped_ = st.dequeue_stamped;
  gaps_ = st.gaps;
  last_gap_ = (static_cast<std::uint64_t>(st.last_gap_from) << 32) | st.last_gap_to;
  last_gap_interval_ = st.last_gap_interval;
  max_dequeue_interval_ = st.max_dequeue_interval;
  held_waits_ = st.held_waits;
  if (r == camera::FrameSource::GrabResult::kFrame || r == camera::FrameSource::GrabResult::kSkipped)
  {
    *first_frame = false;
  }
  // kHeld (subscribers hold every buffer) is no fault of the device: grab again.
  if (r == camera::FrameSource::GrabResult::kTimeout)
  {
    err = "no frame for " + std::to_string(timeout_ms) + " ms";
  }
  if (r == camera::FrameSource::GrabResult::kGone || r == camera::FrameSource::GrabResult::kTimeout ||
      r == camera::FrameSource::GrabResult::kError)
  {
    // Close and reopen: the device may have been unplugged and come back.
    closeSource();
    setState(State::kDisconnected, err);
    std::unique_lock<std::mutex> l(mutex_);
    wake_.wait_for(l, std::chrono::duration<double>(params_.reconnect_interval), [this] { return !running_; });
  }
}

void CameraDriver::publish(const std::uint8_t* data, std::size_t size, const camera::FrameInfo& info)
{
  const double began = camera::MonotonicToRealtime::monotonicNow();
  const camera::FrameFormat f = source_->format();
  const std::size_t n = std::min<std::size_t>(size, static_cast<std::size_t>(f.bytes_per_line) * f.height);
  sensor_msgs::ImagePtr img;
  auto* memory = dynamic_cast<ImageMemory*>(info.memory.get());
  if (memory != nullptr && n <= memory->size())
  {
    // Zero-copy: the device wrote the frame into this message's data. Subscribers
    // share the message; the buffer goes back to the device when the last of them
    // lets go (the deleter owns the lease), so nobody sees it rewritten.
    std::shared_ptr<camera::FrameMemory> lease = info.memory;
    img = sensor_msgs::ImagePtr(memory->image.get(), [lease](sensor_msgs::Image*) mutable { lease.reset(); });
    if (img->data.size() != n)
      img->data.resize(n);  // only ever shrinks: the capacity (and the pointer) stay
    if (params_.to_uyvy)
      image::yuyvToUyvy(img->data.data(), img->data.data(), n);  // in place: the frame is ours until published
    last_copied_ = 0;
  }
  else
  {
    img = messages_->get(n);
    if (params_.to_uyvy)
      image::yuyvToUyvy(data, img->data.data(), n);  // the one copy, reordering as it goes
    else
      std::memcpy(img->data.data(), data, n);  // the one copy: mmap buffer -> message
    last_copied_ = n;
    bytes_copied_ += n;
  }
  img->header.stamp = ros::Time(info.stamp);
  img->header.frame_id = params_.frame_id;
  img->width = f.width;
  img->height = f.height;
  img->encoding = params_.encoding;
  img->is_bigendian = 0;
  img->step = f.bytes_per_line;

  // The calibration in use now (a set_camera_info shows from this frame on), with
  // the image's own stamp and frame.
  pub_.publish(img, calibration_->info(img->header, static_cast<int>(f.width), static_cast<int>(f.height)));
  ++published_;
  if (has_color_ && color_pub_.getNumSubscribers() > 0)
    publishColor(*img);
  if (has_mono_ && mono_pub_.getNumSubscribers() > 0)
    publishMono(*img);
  last_stamp_ = info.stamp;
  frequency_->tick();
  StampBoard::instance().post(board_key_, info.stamp);
  if (!peer_key_.empty())
  {
    measureSkew(info.stamp);
  }
  const double took = camera::MonotonicToRealtime::monotonicNow() - began;
  if (took > max_publish_time_.load())
    max_publish_time_ = took;  // the capture thread is the only writer
}

bool CameraDriver::publishConverted(const sensor_msgs::Image& raw, MessagePool* pool, image_transport::Publisher* pub,
                                    bool color)
{
  const unsigned channels = color ? 3 : 1;
  sensor_msgs::ImagePtr out = pool->get(static_cast<std::size_t>(raw.width) * raw.height * channels);
  const auto convert = color ? &image::toRgb : &image::toMono;
  const std::string e = convert(raw.data.data(), raw.data.size(), static_cast<int>(raw.width),
                                static_cast<int>(raw.height), raw.step, raw.encoding, &out->data);
  if (!e.empty())
  {
    ROS_ERROR_THROTTLE(5.0, "camera %s: %s: %s", params_.camera_name.c_str(), color ? "image_color" : "image_mono",
                       e.c_str());
    return false;
  }
  out->header = raw.header;
  out->width = raw.width;
  out->height = raw.height;
  out->encoding = color ? "rgb8" : "mono8";
  out->is_bigendian = 0;
  out->step = raw.width * channels;
  pub->publish(out);
  return true;
}

void CameraDriver::publishColor(const sensor_msgs::Image& raw)
{
  const double began = camera::MonotonicToRealtime::monotonicNow();
  if (!publishConverted(raw, color_messages_.get(), &color_pub_, true))
    return;
  ++color_published_;
  color_time_ = camera::MonotonicToRealtime::monotonicNow() - began;
}

void CameraDriver::publishMono(const sensor_msgs::Image& raw)
{
  if (publishConverted(raw, mono_messages_.get(), &mono_pub_, false))
    ++mono_published_;
}

void CameraDriver::measureSkew(double stamp)
{
  // The previous frame is paired, not this one: the peer's frame nearest to it has
  // been posted by now even if the peer's thread runs a little behind ours.
  const double t = previous_stamp_;
  previous_stamp_ = stamp;
  double peer = 0.0;
  if (t <= 0.0 || !StampBoard::instance().nearest(peer_key_, t, 1.0 / params_.capture.fps, &peer))
  {
    return;
  }
  const double skew = t - peer;
  std::lock_guard<std::mutex> l(skew_mutex_);
  ++skew_.pairs;
  skew_.sum_abs += std::fabs(skew);
  skew_.max_abs = std::max(skew_.max_abs, std::fabs(skew));
  skew_.last = skew;
}

void CameraDriver::diagnoseSkew(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  SkewWindow w;
  {
    std::lock_guard<std::mutex> l(skew_mutex_);
    w = skew_;
    skew_ = SkewWindow();  // each report covers the frames since the last one
  }
  bool streaming = false;
  {
    std::lock_guard<std::mutex> l(mutex_);
    streaming = state_ == State::kStreaming;
  }
  status.add("peer", peer_key_);
  status.add("pairs", w.pairs);
  status.addf("mean |skew| (ms)", "%.3f", w.pairs ? 1e3 * w.sum_abs / static_cast<double>(w.pairs) : 0.0);
  status.addf("max |skew| (ms)", "%.3f", 1e3 * w.max_abs);
  status.addf("last skew (ms)", "%.3f", 1e3 * w.last);
  status.addf("limit (ms)", "%.3f", 1e3 * params_.max_stereo_skew);
  if (!streaming)
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "not streaming");
  else if (w.pairs == 0)
    status.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "no pairs: %s is not streaming (in this process)",
                    peer_key_.c_str());
  else if (w.max_abs > params_.max_stereo_skew)
    status.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "skew up to %.1f ms against %s", 1e3 * w.max_abs,
                    peer_key_.c_str());
  else
    status.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "skew %.1f ms mean against %s",
                    1e3 * w.sum_abs / static_cast<double>(w.pairs), peer_key_.c_str());
}

void CameraDriver::closeSource()
{
  std::lock_guard<std::mutex> l(device_mutex_);
  source_->close();
}

std::string CameraDriver::setControl(const std::string& name, std::int64_t value)
{
  std::string e;
  {
    std::lock_guard<std::mutex> l(device_mutex_);
    auto* v4l2 = dynamic_cast<camera::V4L2Capture*>(source_.get());
    if (v4l2 == nullptr)
    {
      return "control " + name + ": a replayed camera has no controls";
    }
    if (!v4l2->isOpen())
    {
      // Kept, and set (with a check of its name and range) when the device opens.
      params_.controls[name] = static_cast<int>(value);
      ROS_INFO("camera %s: control %s = %lld will be set when %s opens", params_.camera_name.c_str(), name.c_str(),
               static_cast<long long>(value), params_.capture.device.c_str());
      return std::string();
    }
    e = v4l2->setControl(name, value);
    if (e.empty())
    {
      params_.controls[name] = static_cast<int>(value);  // re-applied after a reconnect
    }
  }
  if (e.empty())
  {
    // Outside the device lock: a call to the master.
    private_nh_.setParam("controls/" + name, static_cast<int>(value));
  }
  return e;
}

std::vector<camera::ControlInfo> CameraDriver::queryControls()
{
  std::lock_guard<std::mutex> l(device_mutex_);
  auto* v4l2 = dynamic_cast<camera::V4L2Capture*>(source_.get());
  if (v4l2 == nullptr || !v4l2->isOpen())
  {
    return {};
  }
  return v4l2->queryControls();
}

void CameraDriver::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  State s;
  std::string err;
  {
    std::lock_guard<std::mutex> l(mutex_);
    s = state_;
    err = last_error_;
  }
  const double last = last_stamp_;
  const double age = last > 0.0 ? ros::Time::now().toSec() - last : -1.0;
  if (s == State::kDisconnected)
    status.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "disconnected: %s", err.c_str());
  else if (s == State::kIdle)
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle (no subscribers)");
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "streaming");
  status.add("state", stateName(s));
  status.add("device", params_.capture.device);
  status.add("format", camera::fourccToString(params_.capture.fourcc) + " " + std::to_string(params_.capture.width) +
                           "x" + std::to_string(params_.capture.height) + " -> " + params_.encoding);
  status.add("frames published", published_.load());
  const int io = io_method_.load();
  status.add("capture I/O", io == 2   ? "userptr (zero-copy)"
                            : io == 1 ? "mmap + one copy"
                            : io == 3 ? "replay + one copy"
                                      : "-");
  status.add("bytes copied per frame", last_copied_.load());
  if (has_color_)
  {
    status.add("image_color frames (rgb8, while subscribed)", color_published_.load());
    status.addf("image_color conversion, last (ms)", "%.2f", 1e3 * color_time_.load());
  }
  if (has_mono_)
    status.add("image_mono frames (mono8, while subscribed)", mono_published_.load());
  status.add("bytes copied in all", bytes_copied_.load());
  status.add("waits with every buffer held by subscribers", held_waits_.load());
  status.add("dropped frames", dropped_.load());
  const std::uint64_t gap = last_gap_.load();
  status.add("sequence gaps", gaps_.load());
  status.add("last sequence gap", gaps_.load() ? std::to_string(gap >> 32) + " -> " + std::to_string(gap & 0xffffffffu)
                                               : std::string("none"));
  status.addf("last sequence gap: time between its frames (ms)", "%.1f", 1e3 * last_gap_interval_.load());
  status.addf("longest time between two frames (ms)", "%.1f", 1e3 * max_dequeue_interval_.load());
  status.addf("longest publish of a frame since the last report (ms)", "%.1f", 1e3 * max_publish_time_.exchange(0.0));
  status.add("error buffers", error_buffers_.load());
  status.add("short buffers", short_buffers_.load());
  status.add("oversized buffers", oversized_buffers_.load());
  status.add("frames stamped at dequeue (no kernel stamp)", dequeue_stamped_.load());
  status.add("reconnects", reconnects_.load());
  status.addf("frame age (s)", "%.3f", age);
  status.add("last error", err.empty() ? std::string("none") : err);
}

}  // namespace servosila_engineer
