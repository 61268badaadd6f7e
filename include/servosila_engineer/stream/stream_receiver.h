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
  /// Ask the server for a key frame when packets are lost (rtph264depay's
  /// request-keyframe: an RTCP PLI, early on RTP/AVPF), so a loss costs the frames up
  /// to a round trip, not up to the next periodic key frame. false: wait for that one.
  bool request_keyframe = true;
  /// Tests only: drop every Nth RTP packet after the jitter buffer (a loss nothing can
  /// repair: the next frames are damaged until a key frame); 0 = none.
  unsigned test_drop_every = 0;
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
  /// ReceiverStats::frames_damaged and frames_backwards when this frame was passed on
  std::uint64_t frames_damaged = 0, frames_backwards = 0;
  /// The capture stamps stepped back by more than kClockStepBackNs (the robot's clock
  /// was set back): the gate started again from the new stamp.
  std::uint64_t clock_steps = 0;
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
  /// frames: those passed to the callback (published); frames_without_stamp among them.
  std::uint64_t frames = 0, frames_without_stamp = 0, bytes = 0, reconnects = 0, sequence_gaps = 0;
  /// Frames dropped (never passed to the callback), each kind counted apart (FrameGate):
  /// damaged: from an access unit with missing packets, or whose reference chain lost one
  /// (every frame after a loss until the next intact key frame, and before a session's
  /// first key frame); backwards: a capture stamp not later than the last one passed on.
  std::uint64_t frames_damaged = 0, frames_backwards = 0;
  /// The capture stamps stepped back by more than kClockStepBackNs (the robot's clock
  /// was set back): the gate started again from the new stamp.
  std::uint64_t clock_steps = 0;
  /// RTP packets, from the jitter buffer (summed over reconnections): lost for good
  /// (neither arrived nor resent in time), retransmissions asked for, and those that
  /// came back in time.
  std::uint64_t packets_lost = 0, rtx_requests = 0, rtx_recovered = 0;
  /// Key frames asked of the server after a loss (ReceiverConfig::request_keyframe).
  std::uint64_t keyframe_requests = 0;
  bool retransmission = false;  ///< the session in use negotiated RTP/AVPF with retransmission
  std::string last_error;
};

/// The URL without its userinfo ("user:password@", up to the last @ after the scheme):
/// rtsp://u:p@h:8554/m -> rtsp://h:8554/m.
/// What may be stored, logged or shown.
std::string urlWithoutUserinfo(const std::string& url);
/// Whether the URL carries userinfo (credentials belong in an auth file).
bool urlHasUserinfo(const std::string& url);

/// A capture stamp more than this before the last one passed on is the robot's clock set
/// back (NTP, a reboot), not a frame out of order: FrameGate (and stream_client) start
/// again from it, as the stereo pairing does, instead of freezing the view until the
/// stamps pass the old ones. Issue 30.
constexpr std::uint64_t kClockStepBackNs = 1000000000ull;

/// What may reach a consumer, decided from what the receiver knows of each access unit
/// (AU) as it leaves the depayloader (decode order) and of each decoded frame. The rule:
/// a frame is passed on only if its AU arrived whole and every AU since the last key
/// frame (IDR) did too, and its capture stamp is later than the last one passed on.
/// An AU is incomplete if RTP packets were lost before it (a sequence-number gap, the
/// jitter buffer's packet-lost event, a DISCONT or CORRUPTED buffer), or if it lacks the
/// stamp SEI on a stream that has carried stamps (the SEI travels in the AU's first
/// packet). A new session (restart()) waits for its first key frame; the last stamp
/// stays, so a stream's stamps never go backwards across reconnections. ROS-free,
/// GStreamer-free; not thread-safe (the receiver holds its lock around it).
class FrameGate
{
public:
  /// An AU in decode order: true if frames decoded from it may be passed on. Counts
  /// a refused AU as one damaged frame.
  bool accessUnit(bool packets_missing, bool keyframe, bool has_stamp);

  enum class Verdict
  {
    kPass,
    kDamaged,   ///< its AU was refused, or no AU is known for it (counted if unknown)
    kBackwards  ///< stamp <= the last passed on, by at most kClockStepBackNs (counted)
  };
  /// A decoded frame. au_known: an AU with its PTS went through accessUnit; au_passed:
  /// what accessUnit said for it.
  Verdict frame(bool au_known, bool au_passed, bool has_stamp, std::uint64_t stamp_ns);

  /// A new session: wait for a key frame; whether it carries stamps is learnt again
  /// (the last stamp and the counts stay).
  void restart()
  {
    chain_intact_ = false;
    stamps_seen_ = false;
  }

  std::uint64_t damaged() const { return damaged_; }
  std::uint64_t backwards() const { return backwards_; }
  /// Steps back of the stamps by more than kClockStepBackNs: passed on, counted.
  std::uint64_t clockSteps() const { return clock_steps_; }

private:
  bool chain_intact_ = false;  // every AU since the last key frame arrived whole
  bool stamps_seen_ = false;   // the stream carries stamps
  bool have_last_ = false;
  std::uint64_t last_stamp_ns_ = 0;
  std::uint64_t damaged_ = 0, backwards_ = 0, clock_steps_ = 0;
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
