#include "servosila_engineer/ros/stream_client.h"
#include "servosila_engineer/ros/diagnostics_timer.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <stdexcept>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include "servosila_engineer/ros/camera_info_scaling.h"
#include "servosila_engineer/ros/params.h"
#include "servosila_engineer/stream/auth_file.h"
#include "servosila_engineer/stream/rtsp_streamer.h"

namespace servosila_engineer
{
std::string frameIdForUrl(const std::string& url)
{
  std::string path;
  const auto scheme = url.find("://");
  const auto slash = url.find('/', scheme == std::string::npos ? 0 : scheme + 3);
  if (slash != std::string::npos)
    path = url.substr(slash + 1);
  const auto q = path.find_first_of("?#");
  if (q != std::string::npos)
    path.resize(q);
  while (!path.empty() && path.back() == '/')
    path.pop_back();
  for (char& c : path)
  {
    if (!std::isalnum(static_cast<unsigned char>(c)))
      c = '_';
  }
  return (path.empty() ? std::string("camera") : path) + "_optical_frame";
}

StreamClient::StreamClient(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), private_nh_(private_nh)
{
}

StreamClient::~StreamClient()
{
  stop();
}

StreamClientParams StreamClient::readParams() const
{
  const ros::NodeHandle& p = private_nh_;
  StreamClientParams r;
  if (!p.hasParam("url"))
    badParam(p, "url", "is required (rtsp://ROBOT:8554/front_zoom)");
  readParam(p, "url", &r.receiver.url, "a string (rtsp://host:port/mount)");
  readParam(p, "latency", &r.receiver.latency_ms, "an integer (ms)");
  readParam(p, "timeout", &r.receiver.timeout, "a number (s)");
  readParam(p, "reconnect_interval", &r.receiver.reconnect_interval, "a number (s)");
  readParam(p, "tcp", &r.receiver.tcp, "a boolean");
  readParam(p, "retransmission", &r.receiver.retransmission, "a boolean");
  readParam(p, "frame_id", &r.frame_id, "a string");
  readParam(p, "camera_name", &r.camera_name, "a string");
  readParam(p, "camera_info_url", &r.camera_info_url, "a string (file:// or package:// URL)");
  readParam(p, "auth_file", &r.auth_file, "a string (path of a user:password file)");
  readParam(p, "lazy", &r.lazy, "a boolean");
  if (r.receiver.url.compare(0, 7, "rtsp://") != 0)
    badParam(p, "url", "'" + stream::urlWithoutUserinfo(r.receiver.url) + "' is not an rtsp:// URL");
  if (stream::urlHasUserinfo(r.receiver.url) || r.receiver.url.find('@') != std::string::npos)
    badParam(p, "url", "must not carry credentials (they would be on the parameter server): use ~auth_file");
  if (r.receiver.latency_ms < 0 || r.receiver.latency_ms > 5000)
    badParam(p, "latency", std::to_string(r.receiver.latency_ms) + " is out of range 0..5000 ms");
  if (!(r.receiver.timeout >= 0.5 && r.receiver.timeout <= 600.0))
    badParam(p, "timeout", "must be within [0.5, 600] s");
  if (!(r.receiver.reconnect_interval >= 0.1 && r.receiver.reconnect_interval <= 600.0))
    badParam(p, "reconnect_interval", "must be within [0.1, 600] s");
  if (r.frame_id.empty())
    r.frame_id = frameIdForUrl(r.receiver.url);
  if (r.camera_name.empty())
  {
    r.camera_name = r.frame_id;
    const std::string suffix = "_optical_frame";
    if (r.camera_name.size() > suffix.size() &&
        r.camera_name.compare(r.camera_name.size() - suffix.size(), suffix.size(), suffix) == 0)
      r.camera_name.resize(r.camera_name.size() - suffix.size());
  }
  if (!r.auth_file.empty())
  {
    // The one parser of auth files (the server's too): it refuses a file others can
    // read, and one with only htdigest hashes; its messages never hold a password.
    try
    {
      const stream::Credentials c = stream::clientCredentials(r.auth_file);
      r.receiver.user = c.user;
      r.receiver.password = c.password;
    }
    catch (const std::runtime_error& e)
    {
      badParam(p, "auth_file", e.what());
    }
  }
  return r;
}

void StreamClient::start()
{
  params_ = readParams();
  const std::string gst = stream::initGStreamer();
  if (!gst.empty())
    throw std::runtime_error(gst);
  it_.reset(new image_transport::ImageTransport(nh_));
  info_manager_.reset(new camera_info_manager::CameraInfoManager(nh_, params_.camera_name, params_.camera_info_url));
  auto changed = [this](const auto&) { connectionChanged(); };
  pub_ = it_->advertiseCamera("image_raw", 1, changed, changed, changed, changed);
  updater_.reset(new diagnostic_updater::Updater(nh_, private_nh_, private_nh_.getNamespace()));
  updater_->setHardwareID(stream::urlWithoutUserinfo(params_.receiver.url));
  updater_->add("stream", this, &StreamClient::diagnose);
  window_start_ = ros::WallTime::now().toSec();
  // One forced update per ~diagnostic_period (ros/diagnostics_timer.h), not a 10 Hz poll.
  diagnostics_timer_.start(nh_, updater_.get());
  ROS_INFO("%s: %s -> %s (rgb8, frame_id %s), jitter buffer %d ms, %s%s%s", private_nh_.getNamespace().c_str(),
           params_.receiver.url.c_str(), nh_.resolveName("image_raw").c_str(), params_.frame_id.c_str(),
           params_.receiver.latency_ms, params_.receiver.tcp ? "RTP over TCP" : "RTP over UDP",
           params_.receiver.retransmission ? ", retransmission when the server offers it" : ", no retransmission",
           params_.lazy ? ", connects while image_raw or camera_info has a subscriber" : "");
  stream::checkReceiverElements();  // fails here, not later, if GStreamer lacks an element
  connectionChanged();
}

void StreamClient::stop()
{
  diagnostics_timer_.stop();
  std::unique_ptr<stream::StreamReceiver> r;
  {
    std::lock_guard<std::mutex> lock(receiver_mutex_);
    r = std::move(receiver_);
  }
  if (r)
  {
    r->stop();
    logSummary(r->stats());
  }
  r.reset();
  pub_.shutdown();
  updater_.reset();
}

void StreamClient::connectionChanged()
{
  const bool wanted = !params_.lazy || pub_.getNumSubscribers() > 0;
  std::unique_ptr<stream::StreamReceiver> old;
  {
    std::lock_guard<std::mutex> lock(receiver_mutex_);
    if (wanted && !receiver_)
    {
      receiver_.reset(new stream::StreamReceiver(
          params_.receiver, [this](const stream::DecodedFrame& f) { onFrame(f); },
          [this](stream::ReceiverState s, const std::string& why) { onState(s, why); }));
      receiver_->start();
      ROS_INFO("%s: connecting to %s", private_nh_.getNamespace().c_str(), params_.receiver.url.c_str());
    }
    else if (!wanted && receiver_)
    {
      old = std::move(receiver_);
    }
  }
  if (old)
  {
    old->stop();
    ROS_INFO("%s: no subscriber: disconnected from %s", private_nh_.getNamespace().c_str(),
             params_.receiver.url.c_str());
    const stream::ReceiverStats s = old->stats();
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      damaged_earlier_ += s.frames_damaged;
      backwards_earlier_ += s.frames_backwards;
    }
    logSummary(s);
  }
}

void StreamClient::logSummary(const stream::ReceiverStats& s) const
{
  // One line a person (or test/link/analyze.py) reads after a session.
  ROS_INFO(
      "%s: summary: %llu frames, %llu reconnects, %s, RTP packets lost %llu, retransmissions asked for %llu, "
      "in time %llu, frames dropped: %llu damaged, %llu backwards",
      private_nh_.getNamespace().c_str(), static_cast<unsigned long long>(s.frames),
      static_cast<unsigned long long>(s.reconnects), s.retransmission ? "RTP/AVPF" : "RTP/AVP",
      static_cast<unsigned long long>(s.packets_lost), static_cast<unsigned long long>(s.rtx_requests),
      static_cast<unsigned long long>(s.rtx_recovered), static_cast<unsigned long long>(s.frames_damaged),
      static_cast<unsigned long long>(s.frames_backwards + backwardsHere()));
}

std::uint64_t StreamClient::backwardsHere() const
{
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return backwards_;
}

void StreamClient::onFrame(const stream::DecodedFrame& f)
{
  // The receiver passes on only whole frames whose capture stamps increase
  // (stream::FrameGate). A stream without stamps (another encoder) gets the time it
  // arrived, and that too never goes backwards on this topic.
  ros::Time stamp;
  if (f.has_stamp)
    stamp.fromNSec(f.stamp_ns);
  else
    stamp = ros::Time::now();
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (!last_stamp_.isZero() && stamp <= last_stamp_ &&
        (last_stamp_ - stamp).toNSec() <= static_cast<std::int64_t>(stream::kClockStepBackNs))
    {
      ++backwards_;
      return;
    }
    last_stamp_ = stamp;
  }
  sensor_msgs::ImagePtr img(new sensor_msgs::Image);
  img->header.stamp = stamp;
  img->header.frame_id = params_.frame_id;
  img->width = f.width;
  img->height = f.height;
  img->encoding = sensor_msgs::image_encodings::RGB8;
  img->is_bigendian = 0;
  img->step = f.width * 3;
  img->data.resize(static_cast<std::size_t>(img->step) * f.height);
  for (std::uint32_t y = 0; y < f.height; ++y)
    std::memcpy(&img->data[static_cast<std::size_t>(y) * img->step], f.rgb + static_cast<std::size_t>(y) * f.step,
                img->step);
  // The calibration is the camera's at its own size; the stream may be downscaled
  // (front_zoom goes out at 960x540 from 1280x720): K, P and the ROI follow the size.
  sensor_msgs::CameraInfoPtr info(
      new sensor_msgs::CameraInfo(scaledCameraInfo(info_manager_->getCameraInfo(), f.width, f.height)));
  info->header = img->header;
  pub_.publish(img, info);
  std::lock_guard<std::mutex> lock(stats_mutex_);
  ++published_;
  ++window_published_;
  bytes_ += f.access_unit_bytes;
  window_bytes_ += f.access_unit_bytes;
  if (f.has_stamp)
  {
    const double latency = 1e-9 * (static_cast<double>(f.decoded_ns) - static_cast<double>(f.stamp_ns));
    latency_sum_ += latency;
    latency_max_ = std::max(latency_max_, latency);
    ++latency_n_;
  }
  else
  {
    ++unstamped_;
  }
}

void StreamClient::onState(stream::ReceiverState s, const std::string& why)
{
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    state_ = s;
    if (!why.empty())
      state_why_ = why;
  }
  if (s == stream::ReceiverState::kPlaying)
    ROS_INFO("%s: playing %s", private_nh_.getNamespace().c_str(), params_.receiver.url.c_str());
  else if (s == stream::ReceiverState::kReconnecting && !why.empty())
    ROS_WARN("%s: %s: %s; reconnecting every %.1f s", private_nh_.getNamespace().c_str(), params_.receiver.url.c_str(),
             why.c_str(), params_.receiver.reconnect_interval);
}

void StreamClient::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::lock_guard<std::mutex> lock(stats_mutex_);
  const double now = ros::WallTime::now().toSec();
  const double dt = std::max(1e-3, now - window_start_);
  const double fps = window_published_ / dt;
  const double kbps = 8e-3 * window_bytes_ / dt;
  const double latency_ms = latency_n_ ? 1e3 * latency_sum_ / latency_n_ : 0.0;
  stream::ReceiverStats rs;
  {
    std::lock_guard<std::mutex> rlock(receiver_mutex_);
    if (receiver_)
      rs = receiver_->stats();
  }
  const char* state = stream::receiverStateName(state_);
  if (state_ == stream::ReceiverState::kStopped)
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "no subscriber (not connected)");
  else if (state_ == stream::ReceiverState::kPlaying && window_published_ > 0)
    status.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "playing: %.1f fps, %.0f kbit/s, latency %.0f ms", fps, kbps,
                    latency_ms);
  else
    status.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "%s%s%s", state, state_why_.empty() ? "" : ": ",
                    state_why_.c_str());
  // Frames whose stamps are not after the last published, since the last report: the
  // robot's clock stepped back (they are published again once its stamps pass the last
  // one), or the frames came out of order.
  const std::uint64_t backwards = backwards_earlier_ + rs.frames_backwards + backwards_;
  if (backwards > reported_backwards_)
  {
    status.mergeSummaryf(diagnostic_msgs::DiagnosticStatus::WARN,
                         "%llu frames dropped: capture stamp not after the last published (robot clock stepped back?)",
                         static_cast<unsigned long long>(backwards - reported_backwards_));
    ROS_WARN_THROTTLE(10.0,
                      "%s: dropped frames whose capture stamp is not after the last one published (%llu so far): "
                      "did the robot's clock step back? Publishing resumes when its stamps pass the last one",
                      private_nh_.getNamespace().c_str(), static_cast<unsigned long long>(backwards));
  }
  reported_backwards_ = backwards;
  status.add("url", stream::urlWithoutUserinfo(params_.receiver.url));
  status.add("state", state);
  status.addf("fps", "%.2f", fps);
  status.addf("bitrate (kbit/s)", "%.1f", kbps);
  status.addf("latency mean (ms, capture to decoded)", "%.1f", latency_ms);
  status.addf("latency max (ms)", "%.1f", 1e3 * latency_max_);
  status.add("frames published", published_);
  status.add("frames without a capture stamp", unstamped_);
  status.add("frames dropped: damaged", damaged_earlier_ + rs.frames_damaged);
  status.add("frames dropped: stamp backwards", backwards);
  status.add("clock steps back (> 1 s, followed)", rs.clock_steps);
  status.add("key frames requested", rs.keyframe_requests);
  status.add("reconnects", rs.reconnects);
  status.add("sequence gaps", rs.sequence_gaps);
  status.add("retransmission", rs.retransmission ? "yes (RTP/AVPF)" : "no (RTP/AVP)");
  status.add("packets lost", rs.packets_lost);
  status.add("retransmissions asked for", rs.rtx_requests);
  status.add("retransmitted in time", rs.rtx_recovered);
  status.add("last error", state_why_.empty() ? std::string("-") : state_why_);
  window_published_ = window_bytes_ = 0;
  latency_sum_ = latency_max_ = 0.0;
  latency_n_ = 0;
  window_start_ = now;
}

}  // namespace servosila_engineer
