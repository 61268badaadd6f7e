#include "servosila_engineer/stream/stream_receiver.h"
#include "servosila_engineer/common/clock.h"

#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/sdp/gstsdpmessage.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "servosila_engineer/stream/frame_stamp.h"
#include "servosila_engineer/stream/rtsp_streamer.h"

namespace servosila_engineer
{
namespace stream
{
namespace
{
std::uint64_t systemNs()
{
  return static_cast<std::uint64_t>(realtimeNs());
}
// While a key frame is wanted after a loss, the requests' spacing, s: a round trip on
// the robot's link and the server's encoding of the next frame fit in it.
constexpr double kKeyframeRequestInterval = 0.2;

double steadyNow()
{
  return monotonicSeconds();
}

}  // namespace

std::string urlWithoutUserinfo(const std::string& url)
{
  // Everything up to the last '@' after the scheme: a password may hold '/', '?' or '#'
  // (not valid in a URL, but typed all the same), and a credential must never survive
  // into a log or QSettings. Our mounts and queries hold no '@'.
  const auto scheme = url.find("://");
  const std::size_t host = scheme == std::string::npos ? 0 : scheme + 3;
  const auto at = url.rfind('@');
  if (at == std::string::npos || at < host)
    return url;
  return url.substr(0, host) + url.substr(at + 1);
}

bool urlHasUserinfo(const std::string& url)
{
  return urlWithoutUserinfo(url) != url;
}

bool FrameGate::accessUnit(bool packets_missing, bool keyframe, bool has_stamp)
{
  if (has_stamp)
    stamps_seen_ = true;
  // A stream with stamps carries one in every AU, in the SEI of its first packet: an
  // AU without it lost that packet.
  const bool whole = !packets_missing && (has_stamp || !stamps_seen_);
  if (!whole)
    chain_intact_ = false;
  else if (keyframe)
    chain_intact_ = true;
  if (!chain_intact_)
    ++damaged_;
  return chain_intact_;
}

FrameGate::Verdict FrameGate::frame(bool au_known, bool au_passed, bool has_stamp, std::uint64_t stamp_ns)
{
  if (!au_known)
  {
    ++damaged_;
    return Verdict::kDamaged;
  }
  if (!au_passed)
    return Verdict::kDamaged;  // counted as its AU was refused
  if (has_stamp)
  {
    if (have_last_ && stamp_ns <= last_stamp_ns_)
    {
      if (last_stamp_ns_ - stamp_ns <= kClockStepBackNs)
      {
        ++backwards_;
        return Verdict::kBackwards;
      }
      ++clock_steps_;  // the robot's clock was set back: start again from here
    }
    have_last_ = true;
    last_stamp_ns_ = stamp_ns;
  }
  return Verdict::kPass;
}

const char* receiverStateName(ReceiverState s)
{
  switch (s)
  {
    case ReceiverState::kStopped:
      return "stopped";
    case ReceiverState::kConnecting:
      return "connecting";
    case ReceiverState::kPlaying:
      return "playing";
    case ReceiverState::kReconnecting:
      return "reconnecting";
  }
  return "?";
}

struct StreamReceiver::Impl
{
  ReceiverConfig config;
  FrameFn on_frame;
  StateFn on_state;

  std::thread thread;
  std::atomic<bool> running{false};
  std::mutex wake_mutex;
  std::condition_variable wake;

  mutable std::mutex mutex;  // state, stats, stamps
  ReceiverState state = ReceiverState::kStopped;
  ReceiverStats stats;
  double last_frame = 0.0;  // steady s
  bool have_sequence = false;
  std::uint32_t last_sequence = 0;

  // Damaged access units (FrameGate): RTP sequence numbers into the depayloader, and
  // whether packets went missing since the last AU it put out.
  FrameGate gate;
  bool have_rtp_seq = false;
  std::uint16_t last_rtp_seq = 0;
  bool loss_pending = false;
  // A key frame asked for (config.request_keyframe): from the first loss until a whole
  // key frame has passed, again every kKeyframeRequestInterval while none has.
  bool keyframe_wanted = false;
  double last_keyframe_request = -1e9;  // steady s
  bool first_au = true;                 // of this session (its DISCONT flag says nothing)
  std::uint64_t rtp_packets = 0;        // into the depayloader (test_drop_every counts them)

  struct Entry
  {
    GstClockTime pts = GST_CLOCK_TIME_NONE;
    FrameStamp stamp;
    std::size_t bytes = 0;
    bool has_stamp = false;
    bool passed = false;  // FrameGate::accessUnit's verdict
  };
  std::array<Entry, 64> stamps{};
  std::size_t stamps_next = 0;

  // Retransmission: which SDP medias are RTP/AVPF offers (rtspsrc's stream numbers
  // are the medias' indices), and the jitter buffers whose counters feed the stats.
  std::vector<bool> media_avpf;
  std::vector<GstElement*> jitterbuffers;                         // one ref each, while the pipeline lives
  std::uint64_t base_lost = 0, base_rtx = 0, base_recovered = 0;  // earlier pipelines

  void setState(ReceiverState s, const std::string& why)
  {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (state == s && why.empty())
        return;
      state = s;
      if (!why.empty())
        stats.last_error = why;
    }
    if (on_state)
      on_state(s, why);
  }

  void run();
  std::string playOnce();  // until an error; returns why it ended
  // playOnce's steps: the pipeline (nullptr: *why says why not), its taps, its watch.
  GstElement* buildPipeline(std::string* why);
  void configureSource(GstElement* pipeline);
  void attachTaps(GstElement* pipeline);
  std::string watch(GstElement* pipeline);  // until an error, the end or a silence; why it ended

  // rtspsrc: the server's SDP, before any SETUP.
  static void sdpCb(GstElement*, GstSDPMessage* sdp, gpointer p)
  {
    auto* self = static_cast<Impl*>(p);
    std::vector<bool> avpf;
    for (guint i = 0; i < gst_sdp_message_medias_len(sdp); ++i)
    {
      const char* proto = gst_sdp_media_get_proto(gst_sdp_message_get_media(sdp, i));
      avpf.push_back(proto && std::strstr(proto, "AVPF") != nullptr);
      if (self->config.request_keyframe)
        offerPli(const_cast<GstSDPMedia*>(gst_sdp_message_get_media(sdp, i)));
    }
    std::lock_guard<std::mutex> lock(self->mutex);
    self->media_avpf = avpf;
  }

  // gst-rtsp-server's SDP has no "a=rtcp-fb:PT nack pli", and without it rtpbin's
  // session never turns a GstForceKeyUnit into a PLI (it looks for rtcp-fb-nack-pli in
  // the caps it makes of the SDP). The server's session acts on a PLI all the same:
  // it asks its encoder for a key frame. So the receiver adds the line to each format
  // of the offer, before rtspsrc reads it (on-sdp lets the SDP be changed).
  static void offerPli(GstSDPMedia* media)
  {
    for (guint f = 0; f < gst_sdp_media_formats_len(media); ++f)
    {
      const std::string line = std::string(gst_sdp_media_get_format(media, f)) + " nack pli";
      bool present = false;
      for (guint a = 0; a < gst_sdp_media_attributes_len(media); ++a)
      {
        const GstSDPAttribute* attr = gst_sdp_media_get_attribute(media, a);
        present =
            present || (attr->key && attr->value && std::strcmp(attr->key, "rtcp-fb") == 0 && line == attr->value);
      }
      if (!present)
        gst_sdp_media_add_attribute(media, "rtcp-fb", line.c_str());
    }
  }

  // rtspsrc: set up media num? The server offers each stream as RTP/AVP and, with
  // retransmission, again as RTP/AVPF: take one of the two, never both.
  static gboolean selectCb(GstElement*, guint num, GstCaps*, gpointer p)
  {
    auto* self = static_cast<Impl*>(p);
    std::lock_guard<std::mutex> lock(self->mutex);
    const auto& m = self->media_avpf;
    const bool offered = std::find(m.begin(), m.end(), true) != m.end();
    const bool avpf = num < m.size() && m[num];
    const bool take = offered && self->config.retransmission ? avpf : !avpf;
    if (take && avpf)
      self->stats.retransmission = true;
    return take ? TRUE : FALSE;
  }

  static void managerCb(GstElement*, GstElement* manager, gpointer p)
  {
    if (g_signal_lookup("new-jitterbuffer", G_OBJECT_TYPE(manager)))
      g_signal_connect(manager, "new-jitterbuffer", G_CALLBACK(&Impl::jitterbufferCb), p);
  }

  static void jitterbufferCb(GstElement*, GstElement* jitterbuffer, guint, guint, gpointer p)
  {
    auto* self = static_cast<Impl*>(p);
    // Retransmission only for a real gap (a later packet came), not for a packet that
    // is merely later than the jitter buffer's guess from the last frames' spacing: with
    // that guess, a frame arriving after a longer interval (a lower rate, a stalled
    // camera) lost its first packet, the one with the stamp SEI, by the deadline of a
    // short jitter buffer, though it was never lost on the wire.
    if (g_object_class_find_property(G_OBJECT_GET_CLASS(jitterbuffer), "rtx-next-seqnum"))
      g_object_set(jitterbuffer, "rtx-next-seqnum", FALSE, nullptr);
    std::lock_guard<std::mutex> lock(self->mutex);
    self->jitterbuffers.push_back(GST_ELEMENT(gst_object_ref(jitterbuffer)));
  }

  // The jitter buffers' counters into stats (added to those of earlier pipelines).
  void readJitterbuffers()
  {
    std::vector<GstElement*> jbs;
    {
      std::lock_guard<std::mutex> lock(mutex);
      for (GstElement* jb : jitterbuffers)
        jbs.push_back(GST_ELEMENT(gst_object_ref(jb)));
    }
    std::uint64_t lost = 0, rtx = 0, recovered = 0;
    for (GstElement* jb : jbs)
    {
      GstStructure* st = nullptr;
      g_object_get(jb, "stats", &st, nullptr);
      if (st)
      {
        guint64 v = 0;
        if (gst_structure_get_uint64(st, "num-lost", &v))
          lost += v;
        if (gst_structure_get_uint64(st, "rtx-count", &v))
          rtx += v;
        if (gst_structure_get_uint64(st, "rtx-success-count", &v))
          recovered += v;
        gst_structure_free(st);
      }
      gst_object_unref(jb);
    }
    std::lock_guard<std::mutex> lock(mutex);
    stats.packets_lost = base_lost + lost;
    stats.rtx_requests = base_rtx + rtx;
    stats.rtx_recovered = base_recovered + recovered;
  }

  // The pipeline has ended: its counts become the base of the next one's.
  void releaseJitterbuffers()
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (GstElement* jb : jitterbuffers)
      gst_object_unref(jb);
    jitterbuffers.clear();
    base_lost = stats.packets_lost;
    base_rtx = stats.rtx_requests;
    base_recovered = stats.rtx_recovered;
  }

  // RTP packets into the depayloader (after the jitter buffer): a gap in their sequence
  // numbers, or the jitter buffer's packet-lost event, means the next AU out is
  // damaged or follows a damaged one.
  static GstPadProbeReturn rtpCb(GstPad* pad, GstPadProbeInfo* info, gpointer p)
  {
    auto* self = static_cast<Impl*>(p);
    if (info->type & GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM)
    {
      GstEvent* ev = GST_PAD_PROBE_INFO_EVENT(info);
      const GstStructure* st = ev ? gst_event_get_structure(ev) : nullptr;
      if (ev && GST_EVENT_TYPE(ev) == GST_EVENT_CUSTOM_DOWNSTREAM && st &&
          gst_structure_has_name(st, "GstRTPPacketLost"))
      {
        {
          std::lock_guard<std::mutex> lock(self->mutex);
          self->lossSeenLocked();
        }
        self->requestKeyframeIfWanted(pad);
      }
      return GST_PAD_PROBE_OK;
    }
    if (info->type & GST_PAD_PROBE_TYPE_BUFFER_LIST)
    {
      GstBufferList* list = GST_PAD_PROBE_INFO_BUFFER_LIST(info);
      const guint n = list ? gst_buffer_list_length(list) : 0;
      {
        std::lock_guard<std::mutex> lock(self->mutex);
        for (guint i = 0; i < n; ++i)
          self->seePacket(gst_buffer_list_get(list, i), false);  // (test drops: single buffers only)
      }
      self->requestKeyframeIfWanted(pad);
      return GST_PAD_PROBE_OK;
    }
    GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
    if (!buf)
      return GST_PAD_PROBE_OK;
    bool keep;
    {
      std::lock_guard<std::mutex> lock(self->mutex);
      keep = self->seePacket(buf, true);
    }
    self->requestKeyframeIfWanted(pad);
    return keep ? GST_PAD_PROBE_OK : GST_PAD_PROBE_DROP;
  }

  // Packets went missing (mutex held): the AU being assembled is damaged, and, when
  // configured, a key frame is wanted from the server.
  void lossSeenLocked()
  {
    loss_pending = true;
    if (config.request_keyframe)
      keyframe_wanted = true;
  }

  // With the mutex released, on the depayloader's sink pad: while a key frame is wanted,
  // an upstream GstForceKeyUnit (what gst_video_event_new_upstream_force_key_unit
  // makes), at most one per kKeyframeRequestInterval. rtpbin's session turns it into an
  // RTCP PLI to the server, whose session passes it up to the encoder.
  void requestKeyframeIfWanted(GstPad* depay_sink)
  {
    {
      std::lock_guard<std::mutex> lock(mutex);
      const double now = steadyNow();
      if (!keyframe_wanted || now - last_keyframe_request < kKeyframeRequestInterval)
        return;
      last_keyframe_request = now;
      ++stats.keyframe_requests;
    }
    GstStructure* s =
        gst_structure_new("GstForceKeyUnit", "running-time", G_TYPE_UINT64, static_cast<guint64>(GST_CLOCK_TIME_NONE),
                          "all-headers", G_TYPE_BOOLEAN, TRUE, "count", G_TYPE_UINT, 0u, nullptr);
    gst_pad_push_event(depay_sink, gst_event_new_custom(GST_EVENT_CUSTOM_UPSTREAM, s));
  }

  // One RTP packet into the depayloader (mutex held): false to drop it (tests only).
  bool seePacket(GstBuffer* buf, bool may_drop)
  {
    std::uint8_t head[4];
    if (!buf || gst_buffer_extract(buf, 0, head, sizeof head) != sizeof head || (head[0] >> 6) != 2)
      return true;
    const auto seq = static_cast<std::uint16_t>((head[2] << 8) | head[3]);
    ++rtp_packets;
    if (may_drop && config.test_drop_every > 0 && rtp_packets % config.test_drop_every == 0)
      return false;  // the next packet shows the gap
    if (have_rtp_seq && seq != last_rtp_seq && seq != static_cast<std::uint16_t>(last_rtp_seq + 1))
      lossSeenLocked();
    if (GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_CORRUPTED))
      lossSeenLocked();
    have_rtp_seq = true;
    last_rtp_seq = seq;
    return true;
  }

  static GstPadProbeReturn tapCb(GstPad*, GstPadProbeInfo* info, gpointer p)
  {
    auto* self = static_cast<Impl*>(p);
    GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
    if (!buf)
      return GST_PAD_PROBE_OK;
    GstMapInfo map;
    if (!gst_buffer_map(buf, &map, GST_MAP_READ))
      return GST_PAD_PROBE_OK;
    Entry e;
    e.pts = GST_BUFFER_PTS(buf);
    e.bytes = map.size;
    e.has_stamp = findStampSei(map.data, map.size, &e.stamp);
    const bool keyframe = hasIdrSlice(map.data, map.size);
    gst_buffer_unmap(buf, &map);
    const bool flagged =
        GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_CORRUPTED) || GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_DISCONT);
    std::lock_guard<std::mutex> lock(self->mutex);
    const bool missing = self->loss_pending || (flagged && !self->first_au);
    self->loss_pending = false;
    self->first_au = false;
    // A further buffer of the AU just seen (the same PTS): part of it, not an AU of its
    // own (the stamp SEI is only in the first); a loss before it damages the AU.
    Entry& prev = self->stamps[(self->stamps_next + self->stamps.size() - 1) % self->stamps.size()];
    if (e.pts != GST_CLOCK_TIME_NONE && prev.pts == e.pts)
    {
      prev.bytes += e.bytes;
      // (Refused already: the chain is broken since, as no AU came after it.)
      if (missing && prev.passed)
        prev.passed = self->gate.accessUnit(true, false, prev.has_stamp);
      return GST_PAD_PROBE_OK;
    }
    e.passed = self->gate.accessUnit(missing, keyframe, e.has_stamp);
    if (e.passed && keyframe)
      self->keyframe_wanted = false;  // a whole key frame: the chain is mended
    self->stamps[self->stamps_next] = e;
    self->stamps_next = (self->stamps_next + 1) % self->stamps.size();
    return GST_PAD_PROBE_OK;
  }

  static GstFlowReturn sampleCb(GstAppSink* sink, gpointer p)
  {
    auto* self = static_cast<Impl*>(p);
    GstSample* sample = gst_app_sink_pull_sample(sink);
    if (!sample)
      return GST_FLOW_OK;
    GstBuffer* buf = gst_sample_get_buffer(sample);
    GstCaps* caps = gst_sample_get_caps(sample);
    int w = 0, h = 0;
    if (caps)
    {
      const GstStructure* s = gst_caps_get_structure(caps, 0);
      gst_structure_get_int(s, "width", &w);
      gst_structure_get_int(s, "height", &h);
    }
    GstMapInfo map;
    if (buf && w > 0 && h > 0 && gst_buffer_map(buf, &map, GST_MAP_READ))
    {
      DecodedFrame f;
      f.rgb = map.data;
      f.width = static_cast<std::uint32_t>(w);
      f.height = static_cast<std::uint32_t>(h);
      f.step = (static_cast<std::uint32_t>(w) * 3 + 3) & ~3u;  // GStreamer's RGB stride
      // A picture whose buffer does not hold it is refused as damaged, before the gate
      // records its stamp or the stats count it (sides bounded first: no 32-bit wrap).
      const bool whole = w <= 16384 && h <= 16384 &&
                         static_cast<std::uint64_t>(map.size) >= static_cast<std::uint64_t>(f.step) * f.height;
      f.decoded_ns = systemNs();
      const GstClockTime pts = GST_BUFFER_PTS(buf);
      bool pass = false;
      {
        std::lock_guard<std::mutex> lock(self->mutex);
        bool known = false, passed = true;
        for (const auto& e : self->stamps)
        {
          if (e.pts != pts || pts == GST_CLOCK_TIME_NONE)
            continue;
          known = true;
          passed = passed && e.passed;
          f.access_unit_bytes += e.bytes;  // an access unit can arrive in more than one buffer
          if (e.has_stamp)
          {
            f.has_stamp = true;
            f.stamp_ns = e.stamp.stamp_ns;
            f.sequence = e.stamp.sequence;
          }
        }
        self->last_frame = steadyNow();  // the stream is alive, whether or not this frame is passed on
        pass = self->gate.frame(known && whole, passed, f.has_stamp, f.stamp_ns) == FrameGate::Verdict::kPass;
        f.frames_damaged = self->gate.damaged();
        f.frames_backwards = self->gate.backwards();
      }
      if (pass)
      {
        std::lock_guard<std::mutex> lock(self->mutex);
        ++self->stats.frames;
        self->stats.bytes += f.access_unit_bytes;
        if (!f.has_stamp)
          ++self->stats.frames_without_stamp;
        else
        {
          if (self->have_sequence && f.sequence != self->last_sequence + 1)
            ++self->stats.sequence_gaps;
          self->have_sequence = true;
          self->last_sequence = f.sequence;
        }
      }
      if (pass)
      {
        self->setState(ReceiverState::kPlaying, "");
        if (self->on_frame)
          self->on_frame(f);
      }
      gst_buffer_unmap(buf, &map);
    }
    gst_sample_unref(sample);
    return GST_FLOW_OK;
  }
};

StreamReceiver::StreamReceiver(const ReceiverConfig& config, FrameFn on_frame, StateFn on_state)
    : impl_(std::make_shared<Impl>())
{
  impl_->config = config;
  impl_->on_frame = std::move(on_frame);
  impl_->on_state = std::move(on_state);
}

StreamReceiver::~StreamReceiver()
{
  stop();
}

void checkReceiverElements()
{
  const std::string e = initGStreamer();
  if (!e.empty())
    throw std::runtime_error(e);
  for (const char* element : {"rtspsrc", "rtph264depay", "avdec_h264", "videoconvert", "appsink"})
  {
    GstElementFactory* f = gst_element_factory_find(element);
    if (!f)
      throw std::runtime_error(std::string("GStreamer element ") + element +
                               " is missing (Debian: gstreamer1.0-plugins-good, gstreamer1.0-libav)");
    gst_object_unref(f);
  }
}

void StreamReceiver::start()
{
  checkReceiverElements();
  if (impl_->config.url.compare(0, 7, "rtsp://") != 0 && impl_->config.url.compare(0, 8, "rtsps://") != 0)
    throw std::runtime_error("not an RTSP URL: '" + urlWithoutUserinfo(impl_->config.url) +
                             "' (expected rtsp://host:port/mount)");
  if (impl_->running.exchange(true))
    return;
  auto impl = impl_;
  impl_->thread = std::thread([impl] { impl->run(); });
}

void StreamReceiver::stop()
{
  if (!impl_->running.exchange(false))
    return;
  impl_->wake.notify_all();
  if (impl_->thread.joinable())
    impl_->thread.join();
  impl_->setState(ReceiverState::kStopped, "");
}

ReceiverState StreamReceiver::state() const
{
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->state;
}

ReceiverStats StreamReceiver::stats() const
{
  std::lock_guard<std::mutex> lock(impl_->mutex);
  ReceiverStats s = impl_->stats;
  s.frames_damaged = impl_->gate.damaged();
  s.frames_backwards = impl_->gate.backwards();
  s.clock_steps = impl_->gate.clockSteps();
  return s;
}

void StreamReceiver::Impl::run()
{
  bool first = true;
  while (running)
  {
    setState(first ? ReceiverState::kConnecting : ReceiverState::kReconnecting, "");
    const std::string why = playOnce();
    if (!running)
      break;
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++stats.reconnects;
    }
    first = false;
    setState(ReceiverState::kReconnecting, why);
    std::unique_lock<std::mutex> lock(wake_mutex);
    wake.wait_for(lock, std::chrono::duration<double>(config.reconnect_interval), [this] { return !running; });
  }
}

std::string StreamReceiver::Impl::playOnce()
{
  std::string why;
  GstElement* pipeline = buildPipeline(&why);
  if (!pipeline)
    return why;
  configureSource(pipeline);
  attachTaps(pipeline);
  {
    std::lock_guard<std::mutex> lock(mutex);
    have_sequence = false;
    // A new session: its PTS start again (no stamp of the last one may pair with its
    // frames), and its first frames wait for a key frame.
    stamps.fill(Entry{});
    stamps_next = 0;
    gate.restart();
    have_rtp_seq = false;
    loss_pending = false;
    keyframe_wanted = false;
    first_au = true;
    last_frame = steadyNow();
    media_avpf.clear();
    stats.retransmission = false;
  }
  if (gst_element_set_state(pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE)
    why = "cannot start playing " + urlWithoutUserinfo(config.url);
  else
    why = watch(pipeline);
  readJitterbuffers();  // the last counts, while the session still holds them
  gst_element_set_state(pipeline, GST_STATE_NULL);
  releaseJitterbuffers();
  gst_object_unref(pipeline);
  return why;
}

GstElement* StreamReceiver::Impl::buildPipeline(std::string* why)
{
  const std::string desc =
      "rtspsrc name=src drop-on-latency=true ! rtph264depay name=depay"
      " ! video/x-h264,stream-format=byte-stream,alignment=au ! avdec_h264 name=dec max-threads=1 output-corrupt=true"
      " ! videoconvert ! video/x-raw,format=RGB ! appsink name=sink max-buffers=1 drop=true sync=false";
  GError* err = nullptr;
  GstElement* pipeline = gst_parse_launch(desc.c_str(), &err);
  if (!pipeline)
  {
    std::string m = err ? err->message : "?";
    if (err)
      g_error_free(err);
    *why = "cannot build the pipeline: " + m;
    return nullptr;
  }
  if (err)
    g_error_free(err);
  return pipeline;
}

void StreamReceiver::Impl::configureSource(GstElement* pipeline)
{
  GstElement* depay = gst_bin_get_by_name(GST_BIN(pipeline), "depay");
  g_object_set(depay, "request-keyframe", config.request_keyframe ? TRUE : FALSE, nullptr);
  gst_object_unref(depay);
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipeline), "src");
  g_object_set(src, "location", config.url.c_str(), "latency", static_cast<guint>(std::max(0, config.latency_ms)),
               "tcp-timeout", static_cast<guint64>(std::max(1.0, config.timeout) * 1e6), "protocols",
               config.tcp ? 4 /* GST_RTSP_LOWER_TRANS_TCP */ : 1 | 4 /* UDP, then TCP */, nullptr);
  if (!config.user.empty())
    g_object_set(src, "user-id", config.user.c_str(), "user-pw", config.password.c_str(), nullptr);
  g_object_set(src, "do-retransmission", config.retransmission ? TRUE : FALSE, nullptr);
  g_signal_connect(src, "on-sdp", G_CALLBACK(&Impl::sdpCb), this);
  g_signal_connect(src, "select-stream", G_CALLBACK(&Impl::selectCb), this);
  g_signal_connect(src, "new-manager", G_CALLBACK(&Impl::managerCb), this);
  gst_object_unref(src);
}

void StreamReceiver::Impl::attachTaps(GstElement* pipeline)
{
  GstElement* depay = gst_bin_get_by_name(GST_BIN(pipeline), "depay");
  GstPad* rtp = gst_element_get_static_pad(depay, "sink");
  gst_pad_add_probe(rtp,
                    static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_BUFFER_LIST |
                                                 GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM),
                    &Impl::rtpCb, this, nullptr);
  gst_object_unref(rtp);
  GstPad* pad = gst_element_get_static_pad(depay, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, &Impl::tapCb, this, nullptr);
  gst_object_unref(pad);
  gst_object_unref(depay);
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "sink");
  GstAppSinkCallbacks callbacks{};
  callbacks.new_sample = &Impl::sampleCb;
  gst_app_sink_set_callbacks(GST_APP_SINK(sink), &callbacks, this, nullptr);
  gst_object_unref(sink);
}

std::string StreamReceiver::Impl::watch(GstElement* pipeline)
{
  std::string why;
  GstBus* bus = gst_element_get_bus(pipeline);
  double jb_read = steadyNow();
  while (running && why.empty())
  {
    if (steadyNow() - jb_read >= 0.5)
    {
      readJitterbuffers();
      jb_read = steadyNow();
    }
    GstMessage* msg = gst_bus_timed_pop_filtered(bus, 100 * GST_MSECOND,
                                                 static_cast<GstMessageType>(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
    if (msg)
    {
      if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR)
      {
        GError* e = nullptr;
        gst_message_parse_error(msg, &e, nullptr);
        why = std::string(e ? e->message : "error");
        if (e)
          g_error_free(e);
      }
      else
        why = "end of stream";
      gst_message_unref(msg);
      break;
    }
    double silent;
    ReceiverState s;
    {
      std::lock_guard<std::mutex> lock(mutex);
      silent = steadyNow() - last_frame;
      s = state;
    }
    // Connecting gets longer (the RTSP handshake and the first key frame).
    const double limit = s == ReceiverState::kPlaying ? config.timeout : std::max(config.timeout, 5.0) * 2.0;
    if (silent > limit)
    {
      char b[96];
      std::snprintf(b, sizeof b, "no video for %.1f s", silent);
      why = b;
    }
  }
  gst_object_unref(bus);
  return why;
}

}  // namespace stream
}  // namespace servosila_engineer
