// The streaming core without ROS: the capture stamp's SEI, and a real RTSP server
// and client on loopback (GStreamer, x264enc, avdec_h264).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "servosila_engineer/stream/frame_stamp.h"
#include "servosila_engineer/stream/rtsp_streamer.h"
#include "servosila_engineer/stream/stream_receiver.h"
#include "servosila_test/free_port.h"

using namespace servosila_engineer::stream;

namespace
{
using servosila_test::freePort;

// One RTSP request over a fresh TCP connection; the whole answer (headers and, for
// DESCRIBE, the SDP after them).
std::string rtspAnswer(int port, const std::string& method, const std::string& path)
{
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
  {
    close(fd);
    return "connect failed";
  }
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const std::string req = method + " rtsp://127.0.0.1:" + std::to_string(port) + path +
                          " RTSP/1.0\r\nCSeq: 1\r\nAccept: application/sdp\r\n\r\n";
  if (write(fd, req.data(), req.size()) != static_cast<ssize_t>(req.size()))
  {
    close(fd);
    return "write failed";
  }
  std::string s;
  char buf[2048];
  for (;;)
  {
    const std::size_t end = s.find("\r\n\r\n");
    if (end != std::string::npos)
    {
      const std::size_t cl = s.find("Content-Length: ");
      const std::size_t want = cl == std::string::npos || cl > end ? 0 : std::stoul(s.substr(cl + 16));
      if (s.size() >= end + 4 + want)
        break;
    }
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0)
      break;
    s.append(buf, static_cast<std::size_t>(n));
  }
  close(fd);
  return s.empty() ? "no answer" : s;
}

// The status line of the answer.
std::string rtspStatus(int port, const std::string& method, const std::string& path)
{
  const std::string s = rtspAnswer(port, method, path);
  return s.substr(0, s.find("\r\n"));
}

template <typename Pred>
bool waitFor(Pred p, double seconds)
{
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end)
  {
    if (p())
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return p();
}

// A camera: pushes frames into a mount while the mount wants them (ActiveFn), as
// the ROS adapter subscribes and unsubscribes.
class FakeCamera
{
public:
  FakeCamera(std::string encoding, std::uint32_t w, std::uint32_t h, double fps)
      : encoding_(std::move(encoding)), w_(w), h_(h), fps_(fps)
  {
  }
  ~FakeCamera() { stop(); }
  RtspMount::ActiveFn activeFn()
  {
    return [this](bool on)
    {
      active_ = on;
      (on ? activations_ : deactivations_)++;
    };
  }
  void start(RtspMount* mount)
  {
    mount_ = mount;
    running_ = true;
    thread_ = std::thread([this] { loop(); });
  }
  void stop()
  {
    running_ = false;
    if (thread_.joinable())
      thread_.join();
  }
  std::set<std::uint64_t> pushedStamps()
  {
    std::lock_guard<std::mutex> lock(m_);
    return stamps_;
  }
  std::atomic<bool> active_{false};
  std::atomic<int> activations_{0}, deactivations_{0};

private:
  void loop()
  {
    const int bpp = encoding_ == "yuv422_yuy2" || encoding_ == "yuv422" ? 2 : encoding_ == "rgb8" ? 3 : 1;
    std::uint64_t i = 0;
    auto next = std::chrono::steady_clock::now();
    while (running_)
    {
      next +=
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / fps_));
      std::this_thread::sleep_until(next);
      if (!active_)
        continue;
      auto data = std::make_shared<std::vector<std::uint8_t>>(static_cast<std::size_t>(w_) * h_ * bpp);
      fill(data.get(), bpp, i);
      RawFrame f;
      f.data = data->data();
      f.size = data->size();
      f.width = w_;
      f.height = h_;
      f.step = w_ * bpp;
      f.encoding = encoding_;
      // An arbitrary capture clock, not the wall clock: the stamp must be carried, not guessed.
      f.stamp_ns = 1500000000000000000ull + i * 33333333ull + 123457;
      f.owner = data;
      {
        std::lock_guard<std::mutex> lock(m_);
        stamps_.insert(f.stamp_ns);
      }
      mount_->push(f);
      ++i;
    }
  }
  // Left half bright, right half dark (luma), and a moving bar at the top; Bayer: a green scene.
  void fill(std::vector<std::uint8_t>* d, int bpp, std::uint64_t i) const
  {
    for (std::uint32_t y = 0; y < h_; ++y)
      for (std::uint32_t x = 0; x < w_; ++x)
      {
        std::uint8_t* p = d->data() + (static_cast<std::size_t>(y) * w_ + x) * bpp;
        // a bar moving along the top rows keeps the encoder busy
        const bool bright = x < w_ / 2 || (y < 16 && (x / 8) == (i % (w_ / 8)));
        if (encoding_ == "yuv422_yuy2")
        {
          p[0] = bright ? 220 : 30;
          p[1] = 128;
        }
        else if (encoding_.compare(0, 5, "bayer") == 0)
        {
          const bool green = ((x + y) & 1) == 0;  // GRBG: G at (0,0) and (1,1)
          p[0] = green ? 200 : 40;
        }
        else
        {
          for (int k = 0; k < bpp; ++k)
            p[k] = bright ? 220 : 30;
        }
      }
  }
  std::string encoding_;
  std::uint32_t w_, h_;
  double fps_;
  RtspMount* mount_ = nullptr;
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::mutex m_;
  std::set<std::uint64_t> stamps_;
};

struct Received
{
  std::mutex m;
  std::vector<DecodedFrame> frames;  // rgb pointer not kept
  std::vector<std::uint8_t> last_rgb;
  std::size_t count()
  {
    std::lock_guard<std::mutex> lock(m);
    return frames.size();
  }
  StreamReceiver::FrameFn fn()
  {
    return [this](const DecodedFrame& f)
    {
      std::lock_guard<std::mutex> lock(m);
      DecodedFrame c = f;
      last_rgb.assign(f.rgb, f.rgb + static_cast<std::size_t>(f.step) * f.height);
      c.rgb = nullptr;
      frames.push_back(c);
    };
  }
};

std::shared_ptr<RtspServer> loopbackServer(int port)
{
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  return acquireServer(sc);
}

ReceiverConfig receiverFor(int port, const std::string& mount)
{
  ReceiverConfig c;
  c.url = "rtsp://127.0.0.1:" + std::to_string(port) + mount;
  c.latency_ms = 0;
  return c;
}

}  // namespace

TEST(FrameStampSei, RoundTripsThroughAnAccessUnit)
{
  // AUD, SPS, PPS, an IDR slice (fake payloads), with bytes that need emulation prevention.
  const std::vector<std::uint8_t> au = {0, 0, 0, 1,    9, 0xF0, 0, 0, 0, 1,    0x67, 1, 2, 3, 0,
                                        0, 0, 1, 0x68, 4, 5,    0, 0, 1, 0x65, 0x88, 9, 9, 9};
  FrameStamp s;
  s.stamp_ns = 0x0000000300000102ull;  // zeros and small bytes: emulation prevention
  s.sequence = 0x00000001;
  EXPECT_EQ(firstVclOffset(au.data(), au.size()), 21u);
  const auto out = insertStampSei(au.data(), au.size(), s);
  ASSERT_GT(out.size(), au.size());
  // The slice is intact, at the end, after the SEI.
  EXPECT_TRUE(std::equal(au.begin() + 21, au.end(), out.end() - (au.size() - 21)));
  // No start code inside the SEI's payload.
  const auto sei = makeStampSei(s);
  for (std::size_t i = 4; i + 2 < sei.size(); ++i)
    EXPECT_FALSE(sei[i] == 0 && sei[i + 1] == 0 && sei[i + 2] <= 3 && sei[i + 2] != 3) << i;
  FrameStamp back;
  ASSERT_TRUE(findStampSei(out.data(), out.size(), &back));
  EXPECT_EQ(back.stamp_ns, s.stamp_ns);
  EXPECT_EQ(back.sequence, s.sequence);
  EXPECT_FALSE(findStampSei(au.data(), au.size(), &back));
}

TEST(FrameStampSei, RejectsForeignAndDamagedMessages)
{
  FrameStamp s{1700000000123456789ull, 42};
  auto sei = makeStampSei(s);
  FrameStamp back;
  ASSERT_TRUE(findStampSei(sei.data(), sei.size(), &back));
  EXPECT_EQ(back.stamp_ns, s.stamp_ns);
  auto other = sei;
  other[8] ^= 0x01;  // a byte of the UUID
  EXPECT_FALSE(findStampSei(other.data(), other.size(), &back));
  auto cut = sei;
  cut.resize(sei.size() - 10);
  EXPECT_FALSE(findStampSei(cut.data(), cut.size(), &back));
  EXPECT_FALSE(findStampSei(nullptr, 0, &back));
  // An access unit with no VCL NAL: the SEI goes at the end.
  const std::vector<std::uint8_t> sps = {0, 0, 0, 1, 0x67, 1};
  EXPECT_EQ(firstVclOffset(sps.data(), sps.size()), sps.size());
  const auto out = insertStampSei(sps.data(), sps.size(), s);
  ASSERT_TRUE(findStampSei(out.data(), out.size(), &back));
  EXPECT_EQ(back.sequence, 42u);
}

TEST(RtspStream, CarriesEveryCaptureStampExactlyAndIsLazy)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("yuv422_yuy2", 320, 240, 30);
  EncoderConfig ec;
  ec.bitrate = 800;
  RtspMount mount(server, "/front_zoom", ec, 4, cam.activeFn(), {});
  cam.start(&mount);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(mount.active());
  EXPECT_EQ(cam.activations_, 0) << "no client: the camera must not be asked for frames";
  Received rx;
  {
    StreamReceiver receiver(receiverFor(port, "/front_zoom"), rx.fn());
    receiver.start();
    ASSERT_TRUE(waitFor([&] { return rx.count() >= 40; }, 30.0)) << rx.count() << " frames";
    EXPECT_EQ(cam.activations_, 1);
    receiver.stop();
  }
  // The last client went away: the mount lets the camera go.
  EXPECT_TRUE(waitFor([&] { return cam.deactivations_ == 1; }, 10.0));
  EXPECT_FALSE(mount.active());
  // A new client later gets a new pipeline.
  Received again;
  {
    StreamReceiver receiver(receiverFor(port, "/front_zoom"), again.fn());
    receiver.start();
    EXPECT_TRUE(waitFor([&] { return again.count() >= 5; }, 30.0)) << again.count() << " frames the second time";
    EXPECT_EQ(cam.activations_, 2);
  }
  EXPECT_TRUE(waitFor([&] { return cam.deactivations_ == 2; }, 10.0));
  cam.stop();
  const auto pushed = cam.pushedStamps();
  std::lock_guard<std::mutex> lock(rx.m);
  std::size_t exact = 0;
  std::uint32_t prev_seq = 0;
  for (std::size_t i = 0; i < rx.frames.size(); ++i)
  {
    const auto& f = rx.frames[i];
    EXPECT_TRUE(f.has_stamp) << "frame " << i << " of " << rx.frames.size();
    exact += pushed.count(f.stamp_ns);
    if (i > 0)
    {
      EXPECT_GT(f.sequence, prev_seq);
    }
    prev_seq = f.sequence;
    EXPECT_EQ(f.width, 320u);
    EXPECT_EQ(f.height, 240u);
  }
  EXPECT_EQ(exact, rx.frames.size()) << "every decoded frame carries a stamp that was pushed";
  // The picture: left bright, right dark.
  const auto& f = rx.frames.back();
  const std::uint8_t* row = rx.last_rgb.data() + static_cast<std::size_t>(f.step) * 120;
  EXPECT_GT(row[3 * 40], 180);
  EXPECT_LT(row[3 * 300 + 1], 80);
  const MountStats st = mount.stats();
  EXPECT_GT(st.frames_encoded, 40u);
  EXPECT_GT(st.bytes_encoded, 0u);
  EXPECT_EQ(st.frames_rejected, 0u);
}

TEST(RtspStream, BayerIsDemosaicedAndDownscaled)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("bayer_grbg8", 320, 240, 30);
  EncoderConfig ec;
  ec.width = 160;  // height follows the aspect
  RtspMount mount(server, "/stereo/left", ec, 4, cam.activeFn(), {});
  cam.start(&mount);
  Received rx;
  StreamReceiver receiver(receiverFor(port, "/stereo/left"), rx.fn());
  receiver.start();
  ASSERT_TRUE(waitFor([&] { return rx.count() >= 10; }, 30.0));
  receiver.stop();
  cam.stop();
  std::lock_guard<std::mutex> lock(rx.m);
  const auto& f = rx.frames.back();
  EXPECT_EQ(f.width, 160u);
  EXPECT_EQ(f.height, 120u);
  const std::uint8_t* p = rx.last_rgb.data() + static_cast<std::size_t>(f.step) * 60 + 3 * 80;
  EXPECT_GT(p[1], p[0] + 60) << "green must dominate red: " << int(p[0]) << " " << int(p[1]) << " " << int(p[2]);
  EXPECT_GT(p[1], p[2] + 60);
}

TEST(RtspStream, UnknownMountIs404AndMaxClientsIs503)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("mono8", 160, 120, 30);
  RtspMount mount(server, "/rear", EncoderConfig{}, 1, cam.activeFn(), {});
  cam.start(&mount);
  EXPECT_NE(rtspStatus(port, "DESCRIBE", "/nope").find("404"), std::string::npos);
  EXPECT_NE(rtspStatus(port, "DESCRIBE", "/rear/../x").find("40"), std::string::npos);
  Received rx;
  StreamReceiver first(receiverFor(port, "/rear"), rx.fn());
  first.start();
  ASSERT_TRUE(waitFor([&] { return rx.count() >= 5; }, 30.0));
  EXPECT_NE(rtspStatus(port, "DESCRIBE", "/rear").find("503"), std::string::npos);
  EXPECT_EQ(mount.stats().refused, 1u);
  const std::size_t before = rx.count();
  EXPECT_TRUE(waitFor([&] { return rx.count() >= before + 10; }, 10.0)) << "the first client goes on";
  first.stop();
  cam.stop();
}

TEST(RtspStream, DigestAuthenticationCountsWrongPasswords)
{
  const int port = freePort();
  const std::string file = "/tmp/servosila_stream_test_auth_" + std::to_string(port);
  std::ofstream(file) << "# operators\noperator:s3cret\n";
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  sc.auth_file = file;
  std::vector<std::string> logs;
  std::mutex log_mutex;
  auto server = acquireServer(sc,
                              [&](int, const std::string& m)
                              {
                                std::lock_guard<std::mutex> lock(log_mutex);
                                logs.push_back(m);
                              });
  FakeCamera cam("rgb8", 160, 120, 30);
  RtspMount mount(server, "/front_zoom", EncoderConfig{}, 4, cam.activeFn(), {});
  cam.start(&mount);
  EXPECT_NE(rtspStatus(port, "DESCRIBE", "/front_zoom").find("401"), std::string::npos);
  Received bad_rx;
  ReceiverConfig bad = receiverFor(port, "/front_zoom");
  bad.user = "operator";
  bad.password = "badpass9";
  {
    StreamReceiver r(bad, bad_rx.fn());
    r.start();
    EXPECT_TRUE(waitFor([&] { return serverStats(*server).auth_failures >= 1; }, 10.0));
  }
  EXPECT_EQ(bad_rx.count(), 0u);
  Received rx;
  ReceiverConfig good = bad;
  good.password = "s3cret";
  StreamReceiver r(good, rx.fn());
  r.start();
  EXPECT_TRUE(waitFor([&] { return rx.count() >= 5; }, 30.0));
  r.stop();
  cam.stop();
  std::lock_guard<std::mutex> lock(log_mutex);
  bool logged = false;
  for (const auto& l : logs)
  {
    EXPECT_EQ(l.find("badpass9"), std::string::npos) << "a password in the log: " << l;
    EXPECT_EQ(l.find("s3cret"), std::string::npos) << "a password in the log: " << l;
    logged |= l.find("401") != std::string::npos;
  }
  EXPECT_TRUE(logged);
  std::remove(file.c_str());
}

TEST(RtspStream, StartUpErrorsNameTheirCause)
{
  // A port already in use.
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(listen(fd, 1), 0);
  socklen_t n = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = ntohs(a.sin_port);
  try
  {
    acquireServer(sc);
    ADD_FAILURE() << "bound a port in use";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find(std::to_string(sc.port)), std::string::npos) << e.what();
  }
  close(fd);
  // An unknown encoder, a bad mount, a missing credentials file.
  sc.port = freePort();
  auto server = acquireServer(sc);
  EncoderConfig ec;
  ec.encoder = "nosuchh264enc";
  try
  {
    RtspMount m(server, "/a", ec, 4, {}, {});
    ADD_FAILURE() << "accepted an unknown encoder";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("nosuchh264enc"), std::string::npos) << e.what();
  }
  EXPECT_THROW(RtspMount(server, "front_zoom", EncoderConfig{}, 4, {}, {}), std::runtime_error);
  RtspMount a1(server, "/a", EncoderConfig{}, 4, {}, {});
  EXPECT_THROW(RtspMount(server, "/a", EncoderConfig{}, 4, {}, {}), std::runtime_error) << "the same mount twice";
  ServerConfig bad = sc;
  bad.port = freePort();
  bad.auth_file = "/nonexistent/credentials";
  EXPECT_THROW(acquireServer(bad), std::runtime_error);
}

TEST(RtspStream, UnsupportedEncodingIsCountedNotFatal)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("rgb8", 160, 120, 30);
  RtspMount mount(server, "/x", EncoderConfig{}, 4, cam.activeFn(), {});
  cam.start(&mount);
  Received rx;
  StreamReceiver r(receiverFor(port, "/x"), rx.fn());
  r.start();
  ASSERT_TRUE(waitFor([&] { return rx.count() >= 3; }, 30.0));
  std::vector<std::uint8_t> d(160 * 120 * 2);
  RawFrame f;
  f.data = d.data();
  f.size = d.size();
  f.width = 160;
  f.height = 120;
  f.step = 320;
  f.encoding = "mono16";
  mount.push(f);
  const MountStats st = mount.stats();
  EXPECT_EQ(st.frames_rejected, 1u);
  EXPECT_NE(st.last_error.find("mono16"), std::string::npos) << st.last_error;
  const std::size_t before = rx.count();
  EXPECT_TRUE(waitFor([&] { return rx.count() >= before + 5; }, 10.0));
  r.stop();
  cam.stop();
}

TEST(RtspStream, AMountRemovedWhileWatchedClosesItsClients)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("mono8", 160, 120, 30);
  auto mount =
      std::make_unique<RtspMount>(server, "/rear", EncoderConfig{}, 4, cam.activeFn(), [](int, const std::string&) {});
  cam.start(mount.get());
  Received rx;
  std::atomic<int> reconnecting{0};
  StreamReceiver r(receiverFor(port, "/rear"), rx.fn(),
                   [&](ReceiverState s, const std::string&)
                   {
                     if (s == ReceiverState::kReconnecting)
                       ++reconnecting;
                   });
  r.start();
  ASSERT_TRUE(waitFor([&] { return rx.count() >= 3; }, 30.0));
  cam.stop();
  mount.reset();  // a streamer unloaded while an operator watches
  EXPECT_TRUE(waitFor([&] { return reconnecting > 0; }, 10.0)) << "the client must notice, not hang";
  EXPECT_NE(rtspStatus(port, "DESCRIBE", "/rear").find("404"), std::string::npos);
  r.stop();
}

TEST(RtspStream, RetransmissionIsOfferedBesidePlainRtpAvp)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("mono8", 160, 120, 30), plain_cam("mono8", 160, 120, 30);
  RtspMount mount(server, "/rtx", EncoderConfig{}, 4, cam.activeFn(), {});
  EncoderConfig no_rtx;
  no_rtx.retransmission_time = 0.0;
  RtspMount plain(server, "/plain", no_rtx, 4, plain_cam.activeFn(), {});
  cam.start(&mount);
  plain_cam.start(&plain);

  // The offer: plain RTP/AVP first (what a player without RTCP feedback takes), then
  // the same stream as RTP/AVPF with its rtx payload and the history's length.
  const std::string sdp = rtspAnswer(port, "DESCRIBE", "/rtx");
  const std::size_t avp = sdp.find("m=video 0 RTP/AVP 96"), avpf = sdp.find("m=video 0 RTP/AVPF 96 97");
  ASSERT_NE(avp, std::string::npos) << sdp;
  ASSERT_NE(avpf, std::string::npos) << sdp;
  EXPECT_LT(avp, avpf) << sdp;
  EXPECT_NE(sdp.find("a=rtpmap:97 rtx/90000"), std::string::npos) << sdp;
  EXPECT_NE(sdp.find("rtx-time=500"), std::string::npos) << sdp;
  const std::string plain_sdp = rtspAnswer(port, "DESCRIBE", "/plain");
  EXPECT_NE(plain_sdp.find("m=video 0 RTP/AVP 96"), std::string::npos) << plain_sdp;
  EXPECT_EQ(plain_sdp.find("AVPF"), std::string::npos) << plain_sdp;
  EXPECT_EQ(plain_sdp.find("rtx"), std::string::npos) << plain_sdp;

  // Our receiver takes the AVPF offer; one that asks for no retransmission takes the
  // AVP one, at the same time, from the same shared pipeline; with no offer, AVP.
  Received with_rtx, without_rtx, from_plain;
  ReceiverConfig off = receiverFor(port, "/rtx");
  off.retransmission = false;
  StreamReceiver a(receiverFor(port, "/rtx"), with_rtx.fn()), b(off, without_rtx.fn()),
      c(receiverFor(port, "/plain"), from_plain.fn());
  a.start();
  b.start();
  c.start();
  EXPECT_TRUE(
      waitFor([&] { return with_rtx.count() >= 10 && without_rtx.count() >= 10 && from_plain.count() >= 10; }, 30.0))
      << with_rtx.count() << " / " << without_rtx.count() << " / " << from_plain.count() << " frames";
  EXPECT_TRUE(a.stats().retransmission);
  EXPECT_FALSE(b.stats().retransmission);
  EXPECT_FALSE(c.stats().retransmission);
  EXPECT_EQ(mount.stats().clients, 2);
  // On loopback nothing is lost, so nothing is asked for again.
  EXPECT_EQ(a.stats().packets_lost, 0u);
  a.stop();
  b.stop();
  c.stop();
  cam.stop();
  plain_cam.stop();
}
