// The operator's end of a camera stream: RTSP -> H.264 -> RGB frames, each with the
// capture stamp its access unit carried (stream/frame_stamp.h). GStreamer's rtspsrc,
// rtph264depay and avdec_h264 in their own threads; frames come out through a
// callback on GStreamer's streaming thread, never on the caller's. It reconnects by
// itself after an error, an end of stream or a silence longer than timeout. ROS-free.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace servosila_engineer
{
namespace stream
{
struct ReceiverConfig
{
  std::string url;                  ///< rtsp://host:8554/front_zoom
  int latency_ms = 50;              ///< jitter buffer: packets later than this are lost
  double timeout = 3.0;             ///< s without a frame (while playing) before reconnecting
  double reconnect_interval = 1.0;  ///< s between attempts
  bool tcp = false;                 ///< RTP interleaved over the RTSP connection instead of UDP
  /// Take the server's RTP/AVPF offer with RFC 4588 retransmission when it makes one
  /// (a lost packet is asked for again, and resent while the jitter buffer waits for
  /// it); false, or a server without the offer: RTP/AVP, a lost packet stays lost.
  bool retransmission = true;
  std::string user, password;  ///< for RTSP authentication; never logged
};

struct DecodedFrame
{
  const std::uint8_t* rgb = nullptr;  ///< RGB, 3 bytes per pixel
  std::uint32_t width = 0, height = 0, step = 0;
  bool has_stamp = false;             ///< false: the stream carried no capture stamp
  std::uint64_t stamp_ns = 0;         ///< capture stamp (ns since the epoch), if has_stamp
  std::uint32_t sequence = 0;         ///< the streamer's frame counter, if has_stamp
  std::uint64_t decoded_ns = 0;       ///< system_clock time the frame left the decoder
  std::size_t access_unit_bytes = 0;  ///< compressed size of this frame
};

enum class ReceiverState
{
  kStopped,
  kConnecting,
  kPlaying,
  kReconnecting
};
const char* receiverStateName(ReceiverState s);

struct ReceiverStats
{
  std::uint64_t frames = 0, frames_without_stamp = 0, bytes = 0, reconnects = 0, sequence_gaps = 0;
  /// RTP packets, from the jitter buffer (summed over reconnections): lost for good
  /// (neither arrived nor resent in time), retransmissions asked for, and those that
  /// came back in time.
  std::uint64_t packets_lost = 0, rtx_requests = 0, rtx_recovered = 0;
  bool retransmission = false;  ///< the session in use negotiated RTP/AVPF with retransmission
  std::string last_error;
};

/// Throws std::runtime_error naming the first GStreamer element a receiver needs
/// that this machine lacks (rtspsrc, rtph264depay, avdec_h264, ...).
void checkReceiverElements();

class StreamReceiver
{
public:
  using FrameFn = std::function<void(const DecodedFrame&)>;
  using StateFn = std::function<void(ReceiverState, const std::string& why)>;

  StreamReceiver(const ReceiverConfig& config, FrameFn on_frame, StateFn on_state = {});
  ~StreamReceiver();  ///< stops
  StreamReceiver(const StreamReceiver&) = delete;
  StreamReceiver& operator=(const StreamReceiver&) = delete;

  /// Starts connecting (in the background; never blocks on the network).
  /// Throws std::runtime_error if GStreamer or its H.264 decoder is missing.
  void start();
  void stop();
  ReceiverState state() const;
  ReceiverStats stats() const;

  struct Impl;

private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace stream
}  // namespace servosila_engineer
