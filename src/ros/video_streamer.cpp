#include "servosila_engineer/ros/video_streamer.h"
#include "servosila_engineer/ros/diagnostics_timer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>

#include "servosila_engineer/ros/params.h"

namespace servosila_engineer
{
namespace
{
double wallNow()
{
  return ros::WallTime::now().toSec();
}

// The ranges of the two settings, as parameters and through ~set_parameters.
constexpr int kMinBitrate = 16, kMaxBitrate = 100000;  // kbit/s
constexpr int kMaxFps = 240;

// Whether address serves only this machine.
bool loopbackOnly(const std::string& address)
{
  return address.compare(0, 4, "127.") == 0 || address == "::1" || address == "localhost";
}

// The no-authentication warning: once per server (address:port) in the process,
// not once per mount.
std::mutex g_warned_no_auth_mutex;
std::set<std::string> g_warned_no_auth;

bool firstNoAuthWarning(const std::string& address, int port)
{
  std::lock_guard<std::mutex> lock(g_warned_no_auth_mutex);
  return g_warned_no_auth.insert(address + ":" + std::to_string(port)).second;
}

// The server's log (idle connections closed, wrong credentials). The server outlives
// the streamer that created it (the cameras of a manager share a port), so this names
// the port and refers to no streamer.
void serverLog(int port, int level, const std::string& m)
{
  if (level >= 2)
    ROS_ERROR_NAMED("video_streamer", "RTSP server :%d: %s", port, m.c_str());
  else if (level == 1)
    ROS_WARN_NAMED("video_streamer", "RTSP server :%d: %s", port, m.c_str());
  else
    ROS_INFO_NAMED("video_streamer", "RTSP server :%d: %s", port, m.c_str());
}

}  // namespace

VideoStreamer::VideoStreamer(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh)
    : nh_(nh), private_nh_(private_nh)
{
}

VideoStreamer::~VideoStreamer()
{
  stop();
}

VideoStreamerParams VideoStreamer::readParams() const
{
  const ros::NodeHandle& p = private_nh_;
  VideoStreamerParams r;
  r.mount = nh_.getNamespace();
  readParam(p, "address", &r.server.address, "a string (an interface address; 0.0.0.0 = all)");
  readParam(p, "port", &r.server.port, "an integer (TCP port)");
  readParam(p, "auth_file", &r.server.auth_file,
            "a string (path of an htdigest or user:password file, chmod 600; empty: no authentication)");
  readParam(p, "auth_realm", &r.server.realm, "a string (the digest realm of the auth_file's htdigest lines)");
  readParam(p, "session_timeout", &r.server.session_timeout, "a number (s)");
  readParam(p, "mount", &r.mount, "a string (/front_zoom)");
  readParam(p, "encoder", &r.encoder.encoder, "a string (a GStreamer H.264 encoder element)");
  readParam(p, "bitrate", &r.encoder.bitrate, "an integer (kbit/s)");
  readParam(p, "max_fps", &r.encoder.max_fps, "an integer (frames/s; 0 = the source's rate)");
  readParam(p, "width", &r.encoder.width, "an integer (px; 0 = the source's)");
  readParam(p, "height", &r.encoder.height, "an integer (px; 0 = the source's)");
  readParam(p, "keyframe_interval", &r.encoder.keyframe_interval, "a number (s)");
  readParam(p, "speed_preset", &r.encoder.speed_preset, "a string (x264enc's speed-preset)");
  readParam(p, "retransmission_time", &r.encoder.retransmission_time, "a number (s; 0 = no retransmission)");
  readParam(p, "max_clients", &r.max_clients, "an integer");
  readParam(p, "max_connections", &r.server.max_connections, "an integer");
  readParam(p, "max_connections_per_peer", &r.server.max_connections_per_peer, "an integer");
  if (r.encoder.encoder == "x264")
    r.encoder.encoder = "x264enc";
  if (r.server.port < 1 || r.server.port > 65535)
    badParam(p, "port", std::to_string(r.server.port) + " is out of range 1..65535");
  if (r.encoder.bitrate < kMinBitrate || r.encoder.bitrate > kMaxBitrate)
    badParam(p, "bitrate",
             std::to_string(r.encoder.bitrate) + " is out of range " + std::to_string(kMinBitrate) + ".." +
                 std::to_string(kMaxBitrate) + " kbit/s");
  if (r.encoder.max_fps < 0 || r.encoder.max_fps > kMaxFps)
    badParam(p, "max_fps", std::to_string(r.encoder.max_fps) + " is out of range 0.." + std::to_string(kMaxFps));
  if (r.encoder.width < 0 || r.encoder.width > 8192 || r.encoder.height < 0 || r.encoder.height > 8192)
    badParam(p, r.encoder.width < 0 || r.encoder.width > 8192 ? "width" : "height", "must be within 0..8192 px");
  if (!(r.encoder.keyframe_interval >= 0.1 && r.encoder.keyframe_interval <= 60.0))
    badParam(p, "keyframe_interval", "must be within [0.1, 60] s");
  if (!(r.encoder.retransmission_time >= 0.0 && r.encoder.retransmission_time <= 10.0))
    badParam(p, "retransmission_time", "must be within [0, 10] s");
  if (r.max_clients < 1 || r.max_clients > 64)
    badParam(p, "max_clients", std::to_string(r.max_clients) + " is out of range 1..64");
  if (!(r.server.session_timeout >= 1.0 && r.server.session_timeout <= 3600.0))
    badParam(p, "session_timeout", "must be within [1, 3600] s");
  if (r.server.max_connections < 1 || r.server.max_connections > 512)
    badParam(p, "max_connections", std::to_string(r.server.max_connections) + " is out of range 1..512");
  if (r.server.max_connections_per_peer < 1 || r.server.max_connections_per_peer > r.server.max_connections)
    badParam(p, "max_connections_per_peer",
             std::to_string(r.server.max_connections_per_peer) + " is out of range 1..max_connections (" +
                 std::to_string(r.server.max_connections) + ")");
  if (!r.server.auth_file.empty() && r.server.realm.empty())
    badParam(p, "auth_realm", "is empty: an auth_file needs a realm (its htdigest lines' realm)");
  if (r.mount.empty() || r.mount == "/")
    badParam(p, "mount", "is empty: set ~mount or start the streamer in its camera's namespace");
  if (r.mount[0] != '/')
    r.mount = "/" + r.mount;
  return r;
}

void VideoStreamer::start()
{
  params_ = readParams();
  const auto& e = params_.encoder;
  auto log = [this](int level, const std::string& m)
  {
    if (level >= 2)
      ROS_ERROR_NAMED("video_streamer", "%s: %s", private_nh_.getNamespace().c_str(), m.c_str());
    else if (level == 1)
      ROS_WARN_NAMED("video_streamer", "%s: %s", private_nh_.getNamespace().c_str(), m.c_str());
    else
      ROS_INFO_NAMED("video_streamer", "%s: %s", private_nh_.getNamespace().c_str(), m.c_str());
  };
  try
  {
    const int port = params_.server.port;
    server_ =
        stream::acquireServer(params_.server, [port](int level, const std::string& m) { serverLog(port, level, m); });
    mount_.reset(new stream::RtspMount(
        server_, params_.mount, e, params_.max_clients, [this](bool on) { onActive(on); }, log));
  }
  catch (const std::exception& ex)
  {
    mount_.reset();
    server_.reset();
    throw std::runtime_error(private_nh_.getNamespace() + ": " + ex.what());
  }
  char host[256] = "ROBOT";
  gethostname(host, sizeof host - 1);
  url_ = "rtsp://" + std::string(params_.server.address == "0.0.0.0" ? host : params_.server.address) + ":" +
         std::to_string(params_.server.port) + params_.mount;
  const std::string rtx = e.retransmission_time > 0.0
                              ? "retransmission for " + std::to_string(std::lround(e.retransmission_time * 1000)) +
                                    " ms (RTP/AVPF, and RTP/AVP for players without feedback)"
                              : "no retransmission (RTP/AVP only)";
  ROS_INFO(
      "%s: serving %s from %s: %s, %d kbit/s, max_fps %d%s, %dx%d (0: the source's), key frame every %.1f s, "
      "%s, max_clients %d, %s",
      private_nh_.getNamespace().c_str(), url_.c_str(), nh_.resolveName("image_raw").c_str(), e.encoder.c_str(),
      e.bitrate, e.max_fps, e.max_fps == 0 ? " (the source's rate)" : "", e.width, e.height, e.keyframe_interval,
      rtx.c_str(), params_.max_clients,
      params_.server.auth_file.empty() ? "no authentication" : "digest authentication (~auth_file)");
  if (params_.server.auth_file.empty() && !loopbackOnly(params_.server.address) &&
      firstNoAuthWarning(params_.server.address, params_.server.port))
    ROS_WARN(
        "serving RTSP on %s:%d without authentication: anyone on the network can watch; set auth_file (an "
        "htdigest file, chmod 600: htdigest -c FILE %s USER) to require digest authentication",
        params_.server.address.c_str(), params_.server.port, params_.server.realm.c_str());

  updater_.reset(new diagnostic_updater::Updater(nh_, private_nh_, private_nh_.getNamespace()));
  updater_->setHardwareID(url_);
  updater_->add("stream", this, &VideoStreamer::diagnose);
  last_time_ = wallNow();
  // One forced update per ~diagnostic_period (ros/diagnostics_timer.h), not a 10 Hz poll.
  diagnostics_timer_.start(nh_, updater_.get());
  controls_.reset(new CameraControlServer(
      private_nh_, [this](const std::string& n, std::int64_t v) { return setControl(n, v); },
      [this] { return controls(); }));
  controls_->refresh();
  stopping_ = false;
  subscriber_thread_ = std::thread([this] { followWishes(); });
}

void VideoStreamer::stop()
{
  diagnostics_timer_.stop();
  {
    std::lock_guard<std::mutex> lock(wish_mutex_);
    stopping_ = true;
  }
  wish_cv_.notify_all();
  if (subscriber_thread_.joinable())
    subscriber_thread_.join();
  sub_.shutdown();  // waits for a callback in progress: no push() into a mount that goes
  mount_.reset();   // its last ActiveFn(false) only records a wish
  server_.reset();
  controls_.reset();
  updater_.reset();
}

// On the RTSP server's GLib thread, which every mount of the port shares: only the
// wish is recorded here. (Un)subscribing waits on the ROS master and on a running
// callback, and must not stall the other mounts' clients.
void VideoStreamer::onActive(bool active)
{
  {
    std::lock_guard<std::mutex> lock(wish_mutex_);
    want_subscribed_ = active;
  }
  wish_cv_.notify_all();
}

// The subscriber thread: makes the subscription follow the latest wish. A rapid
// on/off/on is coalesced into the state wished last.
void VideoStreamer::followWishes()
{
  std::unique_lock<std::mutex> lock(wish_mutex_);
  while (true)
  {
    wish_cv_.wait(lock, [this] { return stopping_ || want_subscribed_ != static_cast<bool>(sub_); });
    if (stopping_)
      return;
    const bool want = want_subscribed_;
    lock.unlock();
    if (want)
    {
      // Queue of one: a frame that waits is an old frame. In the cameras' manager the
      // message arrives as the camera's own shared pointer (no copy, no serialisation).
      ros::Subscriber s;
      try
      {
        s = nh_.subscribe("image_raw", 1, &VideoStreamer::onImage, this, ros::TransportHints().tcpNoDelay());
      }
      catch (const std::exception& ex)
      {
        ROS_ERROR_THROTTLE(10.0, "%s: cannot subscribe to %s: %s (retrying every second)",
                           private_nh_.getNamespace().c_str(), nh_.resolveName("image_raw").c_str(), ex.what());
      }
      if (!s)
      {
        lock.lock();
        // ROS shuts down (subscribe returns an empty Subscriber then): nothing to follow.
        if (!ros::ok())
          return;
        // A failed subscribe is retried after a second, never in a busy loop.
        wish_cv_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; });
        continue;
      }
      sub_ = s;
    }
    else
    {
      sub_.shutdown();
    }
    lock.lock();
  }
}

void VideoStreamer::onImage(const sensor_msgs::ImageConstPtr& image)
{
  stream::RawFrame f;
  f.data = image->data.data();
  f.size = image->data.size();
  f.width = image->width;
  f.height = image->height;
  f.step = image->step;
  f.encoding = image->encoding;
  f.stamp_ns = image->header.stamp.toNSec();
  f.owner = std::shared_ptr<const void>(image.get(), [image](const void*) {});  // holds the message
  if (mount_)
    mount_->push(f);
}

std::vector<camera::ControlInfo> VideoStreamer::controls()
{
  std::vector<camera::ControlInfo> r;
  if (!mount_)
    return r;
  const stream::MountStats s = mount_->stats();
  camera::ControlInfo bitrate;
  bitrate.name = "bitrate";
  bitrate.label = "H.264 bitrate (kbit/s)";
  bitrate.minimum = kMinBitrate;
  bitrate.maximum = kMaxBitrate;
  bitrate.default_value = params_.encoder.bitrate;
  bitrate.value = s.bitrate;
  camera::ControlInfo fps;
  fps.name = "max_fps";
  fps.label = "frames per second sent at most (0: the source's rate)";
  fps.minimum = 0;
  fps.maximum = kMaxFps;
  fps.default_value = params_.encoder.max_fps;
  fps.value = s.max_fps;
  r.push_back(bitrate);
  r.push_back(fps);
  return r;
}

std::string VideoStreamer::setControl(const std::string& name, std::int64_t value)
{
  if (!mount_)
    return "not streaming";
  if (name == "bitrate")
  {
    if (value < kMinBitrate || value > kMaxBitrate)
      return "bitrate " + std::to_string(value) + " is out of range " + std::to_string(kMinBitrate) + ".." +
             std::to_string(kMaxBitrate) + " kbit/s";
    mount_->setBitrate(static_cast<int>(value));
  }
  else if (name == "max_fps")
  {
    if (value < 0 || value > kMaxFps)
      return "max_fps " + std::to_string(value) + " is out of range 0.." + std::to_string(kMaxFps);
    mount_->setMaxFps(static_cast<int>(value));
  }
  else
  {
    return "no such setting: " + name + " (bitrate, max_fps)";
  }
  ROS_INFO("%s: %s set to %lld", private_nh_.getNamespace().c_str(), name.c_str(), static_cast<long long>(value));
  return "";
}

void VideoStreamer::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  if (!mount_)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "not started");
    return;
  }
  const stream::MountStats s = mount_->stats();
  const stream::ServerStats server = stream::serverStats(*server_);
  std::lock_guard<std::mutex> lock(diag_mutex_);
  const double now = wallNow();
  const double dt = std::max(1e-3, now - last_time_);
  const stream::MountStats& p = last_stats_;
  const double fps_in = (s.frames_in - p.frames_in) / dt;
  const double fps_out = (s.frames_encoded - p.frames_encoded) / dt;
  const double kbps = 8e-3 * (s.bytes_encoded - p.bytes_encoded) / dt;
  const std::uint64_t timed = s.frames_timed - p.frames_timed;
  const double encode_ms = timed ? 1e3 * (s.encode_seconds - p.encode_seconds) / timed : 0.0;
  const std::uint64_t dropped = s.frames_dropped - p.frames_dropped;
  const std::uint64_t rejected = s.frames_rejected - p.frames_rejected;
  if (rejected > 0)
    status.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "cannot stream: %s", s.last_error.c_str());
  else if (s.clients == 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "no client (not subscribed)");
  else if (dropped > 0)
    status.summaryf(diagnostic_msgs::DiagnosticStatus::WARN,
                    "%d client(s), %.1f fps, %.0f kbit/s, %llu frames dropped "
                    "at the encoder in %.1f s",
                    s.clients, fps_out, kbps, static_cast<unsigned long long>(dropped), dt);
  else
    status.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "%d client(s), %.1f fps, %.0f kbit/s", s.clients, fps_out,
                    kbps);
  status.add("url", url_);
  status.add("clients", s.clients);
  status.addf("fps in", "%.2f", fps_in);
  status.addf("fps out", "%.2f", fps_out);
  status.addf("bitrate measured (kbit/s)", "%.1f", kbps);
  status.add("bitrate set (kbit/s)", s.bitrate);
  status.add("max_fps", s.max_fps);
  status.addf("encode time mean (ms)", "%.2f", encode_ms);
  status.addf("encode time max (ms)", "%.2f", 1e3 * s.encode_max);
  status.add("frames dropped at the encoder", s.frames_dropped);
  status.add("frames skipped (max_fps)", s.frames_skipped);
  status.add("frames rejected", s.frames_rejected);
  status.add("frames encoded", s.frames_encoded);
  status.add("source", s.encoding.empty()
                           ? std::string("-")
                           : s.encoding + " " + std::to_string(s.width) + "x" + std::to_string(s.height));
  status.add("clients refused (max_clients)", s.refused);
  status.add("wrong credentials (401, this port)", server.auth_failures);
  status.add("unknown mounts (404, this port)", server.not_found);
  status.add("idle connections closed (no SETUP for session_timeout, this port)", server.idle_closed);
  status.add("connections open (this port)", server.connections);
  status.add("connections closed on arrival (max_connections, max_connections_per_peer; this port)",
             server.refused_connections);
  status.add("last error", s.last_error.empty() ? std::string("-") : s.last_error);
  last_stats_ = s;
  last_time_ = now;
}

}  // namespace servosila_engineer
