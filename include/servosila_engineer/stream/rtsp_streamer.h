// H.264 over RTSP for raw camera frames: GStreamer (appsrc -> convert/scale -> an
// H.264 encoder -> rtph264pay) served by gst-rtsp-server. ROS-free: frames come in
// as bytes with their capture stamp, and the stamp leaves inside each access unit
// (stream/frame_stamp.h), so a receiver recovers it exactly.
//
// One RtspServer per (address, port) in a process: the four cameras' streamers in
// one nodelet manager share port 8554, each with its own mount (/front_zoom, ...).
// A mount is lazy: its pipeline exists only while a client watches it, and it calls
// its ActiveFn(true) when the first client arrives and ActiveFn(false) when the last
// one has gone (teardown, closed connection or session timeout), so the camera can
// stop streaming when nobody watches.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace stream
{
struct ServerConfig
{
  std::string address = "0.0.0.0";  ///< interface address to bind; 0.0.0.0 = all
  int port = 8554;
  /// Users for RTSP digest authentication (stream/auth_file.h): htdigest lines
  /// "user:realm:HA1" (`htdigest -c FILE servosila_engineer USER`) or legacy
  /// "user:password" lines; the file must be chmod 600. Empty = no authentication.
  /// With a file, every mount needs digest authentication by one of its users.
  std::string auth_file;
  /// The digest realm; the realm of every htdigest line must be this one (a HA1 hashes it).
  std::string realm = "servosila_engineer";
  /// s. A session without RTCP or RTSP keep-alive for this long is dropped; a connection
  /// without a session (it never did SETUP, or tore all down) for this long is closed
  /// (checked every session_timeout s, so within 1..2 x session_timeout).
  double session_timeout = 10.0;
  /// Connections held at once, in all and from one peer address (issue 30): the
  /// server accepts before authentication, so without a cap a flood of connections
  /// exhausts the file descriptors of the process that holds the cameras. One over
  /// either cap is closed as soon as it is accepted, counted and logged (throttled).
  int max_connections = 64;
  int max_connections_per_peer = 16;
};

struct EncoderConfig
{
  std::string encoder = "x264enc";         ///< any GStreamer H.264 encoder element
  int bitrate = 1500;                      ///< kbit/s
  int max_fps = 0;                         ///< frames per second sent at most; 0 = the source's rate
  int width = 0, height = 0;               ///< output size; 0 = the source's (one 0 keeps the aspect)
  double keyframe_interval = 1.0;          ///< s between key frames
  std::string speed_preset = "ultrafast";  ///< x264enc only
  /// s of sent packets kept for RFC 4588 retransmission. > 0: the SDP offers the
  /// stream twice, RTP/AVP (players that know no feedback: VLC, ffplay) and
  /// RTP/AVPF with an rtx payload (StreamReceiver picks it: a lost packet is asked
  /// for again by a NACK and resent while the receiver's jitter buffer still waits
  /// for it). 0: RTP/AVP only, a lost packet stays lost.
  double retransmission_time = 0.5;
};

/// A raw frame to encode. data stays valid while owner lives: the buffer handed to
/// GStreamer keeps owner, so nothing is copied.
struct RawFrame
{
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::uint32_t width = 0, height = 0, step = 0;
  std::string encoding;  ///< sensor_msgs encoding: yuv422_yuy2, yuv422, bayer_*8, mono8, rgb8, bgr8
  std::uint64_t stamp_ns = 0;
  std::shared_ptr<const void> owner;
};

/// Counters since the mount was created (monotonic; rates are the caller's diffs).
struct MountStats
{
  int clients = 0;                      ///< sessions playing this mount now (max_clients limits them)
  std::uint64_t frames_in = 0;          ///< frames offered by push()
  std::uint64_t frames_skipped = 0;     ///< not sent because of max_fps
  std::uint64_t frames_pushed = 0;      ///< handed to the encoder
  std::uint64_t frames_dropped = 0;     ///< dropped while the encoder was busy (never queued)
  std::uint64_t frames_rejected = 0;    ///< unsupported encoding or bad size (last_error says which)
  std::uint64_t frames_encoded = 0;     ///< access units out of the encoder
  std::uint64_t bytes_encoded = 0;      ///< their bytes (SEI included)
  double encode_seconds = 0.0;          ///< sum of encoder latencies (frame pushed -> access unit out)
  std::uint64_t frames_timed = 0;       ///< frames in encode_seconds
  double encode_max = 0.0;              ///< the largest, s
  std::uint64_t refused = 0;            ///< DESCRIBE/SETUPs refused (503): max_clients sessions already play
  std::uint64_t sessions = 0;           ///< pipelines started
  std::string last_error;               ///< e.g. "unsupported encoding 'mono16'"
  std::string encoding;                 ///< of the last frame pushed
  std::uint32_t width = 0, height = 0;  ///< of the last frame pushed
  int bitrate = 0, max_fps = 0;         ///< the settings in force
};

struct ServerStats
{
  std::uint64_t auth_failures = 0;  ///< 401 answers to requests with wrong credentials
  std::uint64_t not_found = 0;      ///< 404 answers (unknown mount)
  int connections = 0;              ///< RTSP connections open
  int sessions = 0;                 ///< sessions the open connections hold (SETUP adds, TEARDOWN/timeout/close remove)
  std::uint64_t idle_closed = 0;    ///< connections closed for having no session for session_timeout
  /// Connections closed on arrival: over max_connections, or over
  /// max_connections_per_peer from their address.
  std::uint64_t refused_connections = 0;
};

class RtspServer;
class RtspMount;

/// The encodings RawFrame takes, comma-separated (for messages).
std::string supportedEncodings();
/// True if this encoding can be streamed.
bool encodingSupported(const std::string& encoding);

/// Initialises GStreamer once per process; "" on success, else why.
std::string initGStreamer();

/// The server of this process for config.address:port, started on first use.
/// Throws std::runtime_error naming the port if it cannot bind it, or the auth file
/// if readAuthFile refuses it (stream/auth_file.h) or one of its htdigest lines is of
/// another realm; a second acquire of the same port with another address, auth file
/// or realm is an error too.
std::shared_ptr<RtspServer> acquireServer(const ServerConfig& config,
                                          std::function<void(int level, const std::string& message)> log = {});

ServerStats serverStats(const RtspServer& server);

class RtspMount
{
public:
  using ActiveFn = std::function<void(bool active)>;
  using LogFn = std::function<void(int level, const std::string& message)>;  ///< 0 info, 1 warn, 2 error

  /// Mounts path ("/front_zoom") on server. max_clients: sessions that may play it at
  /// once; a DESCRIBE or SETUP that would start one more gets 503 (stats().refused).
  /// Throws std::runtime_error on a bad path,
  /// a path already mounted, an unknown encoder element or bad settings.
  RtspMount(std::shared_ptr<RtspServer> server, const std::string& path, const EncoderConfig& config, int max_clients,
            ActiveFn on_active, LogFn log);
  ~RtspMount();
  RtspMount(const RtspMount&) = delete;
  RtspMount& operator=(const RtspMount&) = delete;

  /// Hands a frame to the encoder if a client watches; never blocks, never throws. If
  /// the encoder still has a frame waiting, that older frame is dropped (and counted).
  /// A frame of an unknown encoding, a side outside 2..16384, a step below width x
  /// bytes per pixel or fewer bytes than step x height is refused: frames_rejected
  /// counts it and last_error says why (sizes are checked in 64 bits).
  void push(const RawFrame& frame);
  /// Changes apply to the running stream without reconnecting clients.
  void setBitrate(int kbps);
  void setMaxFps(int fps);
  bool active() const;
  MountStats stats() const;
  const std::string& path() const;

  struct Impl;

private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace stream
}  // namespace servosila_engineer
