// The streaming core without ROS: the capture stamp's SEI, and a real RTSP server
// and client on loopback (GStreamer, x264enc, avdec_h264).
#include <arpa/inet.h>
#include <glib.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "servosila_engineer/stream/auth_file.h"
#include "servosila_engineer/stream/frame_stamp.h"
#include "servosila_engineer/stream/rtsp_streamer.h"
#include "servosila_engineer/stream/stream_receiver.h"
#include "servosila_test/free_port.h"
#include "servosila_test/loopback_connect.h"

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

// An RTSP connection kept open across requests (SETUP, TEARDOWN by hand).
class RtspConnection
{
public:
  explicit RtspConnection(int port) : port_(port)
  {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    timeval tv{10, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RtspConnection() { close(fd_); }
  RtspConnection(const RtspConnection&) = delete;
  RtspConnection& operator=(const RtspConnection&) = delete;
  bool connected() const { return connected_; }
  /// The whole answer to one request, or "" if the connection was closed (or timed out).
  std::string request(const std::string& method, const std::string& path, const std::string& headers = "")
  {
    const std::string req = method + " rtsp://127.0.0.1:" + std::to_string(port_) + path +
                            " RTSP/1.0\r\nCSeq: " + std::to_string(++cseq_) + "\r\n" + headers + "\r\n";
    if (write(fd_, req.data(), req.size()) != static_cast<ssize_t>(req.size()))
      return "";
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
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0)
        return "";
      s.append(buf, static_cast<std::size_t>(n));
    }
    return s;
  }
  /// True if the server closes the connection (read() returns 0) within the socket's 10 s timeout.
  bool closedByServer()
  {
    char c;
    return read(fd_, &c, 1) == 0;
  }

private:
  int port_, fd_ = -1, cseq_ = 0;
  bool connected_ = false;
};

std::string statusLine(const std::string& answer)
{
  return answer.substr(0, answer.find("\r\n"));
}

// The session id of a SETUP answer ("" if none).
std::string sessionOf(const std::string& answer)
{
  const std::size_t h = answer.find("Session: ");
  if (h == std::string::npos)
    return "";
  const std::size_t b = h + 9, e = answer.find_first_of(";\r", b);
  return answer.substr(b, e - b);
}

const char* kTcpTransport = "Transport: RTP/AVP/TCP;unicast;interleaved=0-1\r\n";

// A private file (chmod 600, as readAuthFile demands) with this text; removed on destruction.
struct AuthFixture
{
  explicit AuthFixture(const std::string& text, mode_t mode = 0600)
  {
    static int n = 0;
    path = "/tmp/servosila_stream_test_auth_" + std::to_string(getpid()) + "_" + std::to_string(++n);
    std::ofstream(path) << text;
    chmod(path.c_str(), mode);
  }
  ~AuthFixture() { std::remove(path.c_str()); }
  std::string path;
};

std::string md5Hex(const std::string& s)
{
  gchar* h = g_compute_checksum_for_string(G_CHECKSUM_MD5, s.c_str(), -1);
  std::string r = h;
  g_free(h);
  return r;
}

std::string errorOf(const std::function<void()>& f)
{
  try
  {
    f();
  }
  catch (const std::runtime_error& e)
  {
    return e.what();
  }
  return "no error";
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

// Issue 30: the server accepts before authentication, so a flood of connections could
// exhaust the file descriptors of the process that holds the cameras. Over
// max_connections in all, or max_connections_per_peer from one address, a connection is
// closed as soon as it is accepted (the peer sees the close), counted; the client that
// was watching goes on.
TEST(RtspStream, ConnectionsOverTheCapsAreClosedOnArrival)
{
  const int port = freePort();
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  sc.max_connections = 12;
  sc.max_connections_per_peer = 4;
  auto server = acquireServer(sc);
  FakeCamera cam("mono8", 160, 120, 30);
  RtspMount mount(server, "/rear", EncoderConfig{}, 2, cam.activeFn(), {});
  cam.start(&mount);
  Received rx;
  StreamReceiver viewer(receiverFor(port, "/rear"), rx.fn());
  viewer.start();
  ASSERT_TRUE(waitFor([&] { return rx.count() >= 5; }, 30.0));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<int> fds;
  auto open_from = [&](const std::string& source)
  {
    std::string e;
    const int fd = servosila_test::connectFromLoopback(source, port, &e);
    ASSERT_GE(fd, 0) << e;
    fds.push_back(fd);
  };
  // 6 from each of 5 addresses (4 each may stay), then 10 from the viewer's own.
  for (int peer = 2; peer <= 6; ++peer)
    for (int i = 0; i < 6; ++i)
      open_from("127.0.0." + std::to_string(peer));
  for (int i = 0; i < 10; ++i)
    open_from("127.0.0.1");
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Per peer: 5 x 2 over the cap; then the total: 12 less the viewer and the 20 kept
  // ... the total cap (12) is reached first: every connection after 11 more is closed.
  EXPECT_TRUE(waitFor([&] { return serverStats(*server).refused_connections >= 40u + 1u - 12u; }, 10.0))
      << serverStats(*server).refused_connections << " closed on arrival";
  EXPECT_LE(serverStats(*server).connections, 12);
  // The closed ones read EOF.
  int closed = 0;
  for (int fd : fds)
  {
    pollfd p{fd, POLLIN, 0};
    char c = 0;
    if (poll(&p, 1, 300) == 1 && recv(fd, &c, 1, MSG_DONTWAIT) == 0)
      ++closed;
  }
  EXPECT_EQ(static_cast<std::uint64_t>(closed), serverStats(*server).refused_connections);
  const std::size_t before = rx.count();
  EXPECT_TRUE(waitFor([&] { return rx.count() >= before + 10; }, 10.0)) << "the viewer goes on";
  std::printf("40 connections in %.3f s: %llu closed on arrival, %d open\n", took,
              static_cast<unsigned long long>(serverStats(*server).refused_connections),
              serverStats(*server).connections);
  for (int fd : fds)
    close(fd);
  EXPECT_TRUE(waitFor([&] { return serverStats(*server).connections <= 1; }, 10.0));
  viewer.stop();
  cam.stop();
}

TEST(RtspStream, DigestAuthenticationCountsWrongPasswords)
{
  const int port = freePort();
  const AuthFixture auth("# operators\noperator:s3cret\n");
  const std::string& file = auth.path;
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

// --- auth files (stream/auth_file.h) -----------------------------------------------------

TEST(AuthFile, ReadsHtdigestAndPasswordLines)
{
  const std::string ha1 = md5Hex("viewer:servosila_engineer:pa:ss");
  const AuthFixture f("# operators\n\n   operator:s3cret  \r\n\tviewer:servosila_engineer:" + ha1 +
                      "\nuser2:with:colon\nupper:realm:" + std::string(32, 'A') + "\n  # indented comment\n");
  const auto e = readAuthFile(f.path);
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].user, "operator");
  EXPECT_EQ(e[0].password, "s3cret") << "surrounding whitespace is trimmed";
  EXPECT_EQ(e[0].realm, "");
  EXPECT_EQ(e[0].ha1, "");
  EXPECT_EQ(e[0].line, 3);
  EXPECT_EQ(e[1].user, "viewer");
  EXPECT_EQ(e[1].realm, "servosila_engineer");
  EXPECT_EQ(e[1].ha1, ha1);
  EXPECT_EQ(e[1].password, "");
  EXPECT_EQ(e[1].line, 4);
  EXPECT_EQ(e[2].user, "user2");
  EXPECT_EQ(e[2].password, "with:colon") << "not 32 hex: a password with ':'";
  EXPECT_EQ(e[3].ha1, std::string(32, 'a')) << "HA1 in lowercase";
  const Credentials c = clientCredentials(f.path);
  EXPECT_EQ(c.user, "operator");
  EXPECT_EQ(c.password, "s3cret");
}

TEST(AuthFile, MalformedLinesNameFileAndLine)
{
  const auto err = [](const std::string& text) { return errorOf([&] { readAuthFile(AuthFixture(text).path); }); };
  const std::string dir = "/tmp/servosila_stream_test_auth_";
  std::string e = err("# c\nalice:\n");
  EXPECT_NE(e.find(":2: empty password"), std::string::npos) << e;
  EXPECT_EQ(e.find(dir), 0u) << e;
  e = err(":secret\n");
  EXPECT_NE(e.find(":1: empty user"), std::string::npos) << e;
  e = err("alice\n");
  EXPECT_NE(e.find(":1: "), std::string::npos) << e;
  e = err("bob:realm:" + std::string(31, 'f') + "\n");
  EXPECT_NE(e.find(":1: bad HA1"), std::string::npos) << e;
  EXPECT_EQ(e.find(std::string(31, 'f')), std::string::npos) << "a hash in a message: " << e;
  e = err("bob::" + std::string(32, 'f') + "\n");
  EXPECT_NE(e.find(":1: empty realm"), std::string::npos) << e;
  e = err("# only a comment\n\n");
  EXPECT_NE(e.find(": no user in the file"), std::string::npos) << e;
  e = errorOf([] { readAuthFile("/nonexistent/credentials"); });
  EXPECT_EQ(e, "/nonexistent/credentials: cannot read: No such file or directory");
  // No password in a message.
  e = err("alice:s3cret\nbob\n");
  EXPECT_EQ(e.find("s3cret"), std::string::npos) << e;
}

TEST(AuthFile, RefusesAFileOthersCanReadOrWrite)
{
  const AuthFixture f("operator:s3cret\n", 0644);
  EXPECT_EQ(errorOf([&] { readAuthFile(f.path); }),
            f.path + ": permissions 0644 are too open (others can read it); chmod 600 " + f.path);
  const AuthFixture g("operator:s3cret\n", 0620);
  EXPECT_NE(errorOf([&] { readAuthFile(g.path); }).find("(group can write it)"), std::string::npos);
  const AuthFixture ok("operator:s3cret\n", 0400);
  EXPECT_EQ(readAuthFile(ok.path).size(), 1u);
  // The server refuses it too, naming the file.
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = freePort();
  sc.auth_file = f.path;
  EXPECT_NE(errorOf([&] { acquireServer(sc); }).find("chmod 600 " + f.path), std::string::npos);
}

TEST(AuthFile, AClientNeedsAPassword)
{
  const AuthFixture f("# hashes only\nviewer:servosila_engineer:" + md5Hex("viewer:servosila_engineer:x") + "\n");
  EXPECT_EQ(errorOf([&] { clientCredentials(f.path); }),
            f.path + ": a client needs user:password lines, not htdigest hashes");
  const AuthFixture mixed("viewer:servosila_engineer:" + md5Hex("a") + "\noperator:s3cret\n");
  EXPECT_EQ(clientCredentials(mixed.path).user, "operator");
}

TEST(RtspStream, HtdigestUsersAreAdmittedThroughTheRealm)
{
  const int port = freePort();
  const AuthFixture auth("viewer:servosila_engineer:" + md5Hex("viewer:servosila_engineer:s3cr:et") + "\n");
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  sc.auth_file = auth.path;
  // Another realm: the HA1 could never match, so the server refuses the file.
  ServerConfig other = sc;
  other.port = freePort();
  other.realm = "elsewhere";
  const std::string e = errorOf([&] { acquireServer(other); });
  EXPECT_NE(e.find(auth.path + ":1: user 'viewer' is of realm 'servosila_engineer'"), std::string::npos) << e;
  auto server = acquireServer(sc);
  FakeCamera cam("mono8", 160, 120, 30);
  RtspMount mount(server, "/front_zoom", EncoderConfig{}, 4, cam.activeFn(), {});
  cam.start(&mount);
  EXPECT_NE(rtspStatus(port, "DESCRIBE", "/front_zoom").find("401"), std::string::npos);
  Received bad_rx;
  ReceiverConfig bad = receiverFor(port, "/front_zoom");
  bad.user = "viewer";
  bad.password = "wrong";
  {
    StreamReceiver r(bad, bad_rx.fn());
    r.start();
    EXPECT_TRUE(waitFor([&] { return serverStats(*server).auth_failures >= 1; }, 10.0));
  }
  EXPECT_EQ(bad_rx.count(), 0u);
  Received rx;
  ReceiverConfig good = bad;
  good.password = "s3cr:et";
  StreamReceiver r(good, rx.fn());
  r.start();
  EXPECT_TRUE(waitFor([&] { return rx.count() >= 5; }, 30.0)) << rx.count() << " frames";
  r.stop();
  cam.stop();
}

TEST(RtspStream, WrongCredentialWarningsAreThrottledCountsExact)
{
  const int port = freePort();
  const AuthFixture auth("operator:s3cret\n");
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  sc.auth_file = auth.path;
  std::mutex log_mutex;
  std::vector<std::string> warnings;
  auto server = acquireServer(sc,
                              [&](int level, const std::string& m)
                              {
                                std::lock_guard<std::mutex> lock(log_mutex);
                                if (level == 1 && m.find("wrong credentials") != std::string::npos)
                                  warnings.push_back(m);
                              });
  RtspMount mount(server, "/front_zoom", EncoderConfig{}, 4, {}, {});
  const std::string bogus =
      "Authorization: Digest username=\"operator\", realm=\"servosila_engineer\", "
      "nonce=\"0\", uri=\"rtsp://127.0.0.1/front_zoom\", response=\"" +
      std::string(32, '0') + "\"\r\n";
  constexpr int kTries = 6;
  for (int i = 0; i < kTries; ++i)
  {
    RtspConnection c(port);
    EXPECT_NE(statusLine(c.request("DESCRIBE", "/front_zoom", bogus)).find("401"), std::string::npos);
  }
  EXPECT_EQ(serverStats(*server).auth_failures, static_cast<std::uint64_t>(kTries));
  std::lock_guard<std::mutex> lock(log_mutex);
  EXPECT_EQ(warnings.size(), 1u) << "at most one warning per 10 s";
}

// --- hostile frames and the session limit -------------------------------------------------

TEST(RtspStream, HostileFramesAreRefusedAndCountedTheStreamGoesOn)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("mono8", 160, 120, 30);
  RtspMount mount(server, "/hostile", EncoderConfig{}, 4, cam.activeFn(), {});
  cam.start(&mount);
  Received rx;
  StreamReceiver r(receiverFor(port, "/hostile"), rx.fn());
  r.start();
  ASSERT_TRUE(waitFor([&] { return rx.count() >= 3; }, 30.0));
  ASSERT_TRUE(mount.active());
  auto small = std::make_shared<std::vector<std::uint8_t>>(160 * 120, 0);
  struct Case
  {
    std::uint32_t w, h, step;
    std::size_t size;
    std::string encoding;
    bool null_data;
    std::string reason;  // in last_error
  };
  const std::uint32_t big = 1U << 31, max = 0xFFFFFFFFU;
  const std::vector<Case> cases = {
      {0, 120, 160, small->size(), "mono8", false, "outside 2..16384"},
      {160, 0, 160, small->size(), "mono8", false, "outside 2..16384"},
      {1, 1, 1, 1, "mono8", false, "outside 2..16384"},
      {0, 0, 0, 0, "mono8", false, "outside 2..16384"},
      {big, 2, 0, small->size(), "yuv422_yuy2", false, "2147483648"},
      {big, big, big, small->size(), "mono8", false, "2147483648"},
      {max, max, max, small->size(), "rgb8", false, "4294967295"},
      {160, 120, 0, small->size(), "mono8", false, "step 0 < width 160 x 1 bytes"},
      {160, 120, 1, small->size(), "mono8", false, "step 1 < width 160 x 1 bytes"},
      {160, 2, 159, small->size(), "yuv422_yuy2", false, "step 159 < width 160 x 2 bytes"},
      {160, 120, max, small->size(), "mono8", false, "needs 515396075400 bytes"},
      {160, 120, big, small->size(), "mono8", false, "needs"},
      {160, 120, 160, 160 * 119, "mono8", false, "needs 19200 bytes, has 19040"},
      {160, 120, 160, 160 * 120, "mono8", true, "has 0"},
      {160, 120, 160, small->size(), "mono16", false, "unsupported encoding 'mono16'"},
      {160, 120, 160, small->size(), "", false, "unsupported encoding ''"},
  };
  const std::uint64_t before = mount.stats().frames_rejected;
  std::uint64_t n = 0;
  for (const auto& c : cases)
  {
    RawFrame f;
    f.data = c.null_data ? nullptr : small->data();
    f.size = c.size;
    f.width = c.w;
    f.height = c.h;
    f.step = c.step;
    f.encoding = c.encoding;
    f.stamp_ns = 1;
    f.owner = small;
    mount.push(f);
    ++n;
    const MountStats st = mount.stats();
    EXPECT_EQ(st.frames_rejected - before, n) << c.w << "x" << c.h << " step " << c.step << ": " << st.last_error;
    EXPECT_NE(st.last_error.find(c.reason), std::string::npos) << st.last_error;
  }
  const std::size_t good_before = rx.count();
  EXPECT_TRUE(waitFor([&] { return rx.count() >= good_before + 5; }, 10.0)) << "good frames still arrive";
  const MountStats st = mount.stats();
  EXPECT_EQ(st.width, 160u);
  EXPECT_EQ(st.height, 120u);
  r.stop();
  cam.stop();
}

TEST(RtspStream, MaxClientsLimitsSessionsNotConnections)
{
  const int port = freePort();
  auto server = loopbackServer(port);
  FakeCamera cam("mono8", 160, 120, 30);
  EncoderConfig ec;
  ec.retransmission_time = 0.0;  // one m= line, control stream=0
  std::mutex log_mutex;
  std::vector<std::string> refusals;  // the 503 WARNs
  RtspMount mount(server, "/rear", ec, 2, cam.activeFn(),
                  [&](int level, const std::string& m)
                  {
                    std::lock_guard<std::mutex> lock(log_mutex);
                    if (level == 1 && m.find("refused a client") != std::string::npos)
                      refusals.push_back(m);
                  });
  cam.start(&mount);
  RtspConnection c(port);
  ASSERT_TRUE(c.connected());
  const std::string sdp = c.request("DESCRIBE", "/rear", "Accept: application/sdp\r\n");
  ASSERT_NE(statusLine(sdp).find("200"), std::string::npos) << sdp;
  ASSERT_NE(sdp.find("a=control:stream=0"), std::string::npos) << sdp;
  // Two sessions from one connection: both count; a third is refused.
  const std::string a = c.request("SETUP", "/rear/stream=0", kTcpTransport);
  ASSERT_NE(statusLine(a).find("200"), std::string::npos) << a;
  const std::string b = c.request("SETUP", "/rear/stream=0", kTcpTransport);
  ASSERT_NE(statusLine(b).find("200"), std::string::npos) << b;
  ASSERT_NE(sessionOf(a), "");
  ASSERT_NE(sessionOf(a), sessionOf(b));
  // (The server counts the session on its thread, around its answer.)
  EXPECT_TRUE(waitFor([&] { return mount.stats().clients == 2; }, 10.0)) << mount.stats().clients;
  const std::string third = c.request("SETUP", "/rear/stream=0", kTcpTransport);
  EXPECT_NE(statusLine(third).find("503"), std::string::npos) << third;
  EXPECT_EQ(mount.stats().refused, 1u);
  // Another connection is refused too: the mount's limit, whoever asks.
  {
    RtspConnection d(port);
    EXPECT_NE(statusLine(d.request("SETUP", "/rear/stream=0", kTcpTransport)).find("503"), std::string::npos);
  }
  EXPECT_EQ(mount.stats().refused, 2u);
  // Teardown of one session: the other still counts, so only one more fits.
  const std::string t = c.request("TEARDOWN", "/rear", "Session: " + sessionOf(a) + "\r\n");
  EXPECT_NE(statusLine(t).find("200"), std::string::npos) << t;
  EXPECT_TRUE(waitFor([&] { return mount.stats().clients == 1; }, 10.0)) << mount.stats().clients;
  EXPECT_NE(statusLine(c.request("SETUP", "/rear/stream=0", kTcpTransport)).find("200"), std::string::npos);
  EXPECT_TRUE(waitFor([&] { return mount.stats().clients == 2; }, 10.0)) << mount.stats().clients;
  EXPECT_NE(statusLine(c.request("SETUP", "/rear/stream=0", kTcpTransport)).find("503"), std::string::npos);
  EXPECT_EQ(mount.stats().refused, 3u);
  cam.stop();
  // Three refusals within seconds: each counted, one WARN (a peer must not flood the log).
  std::lock_guard<std::mutex> lock(log_mutex);
  EXPECT_EQ(refusals.size(), 1u) << "at most one 503 warning per 10 s";
}

TEST(RtspStream, AConnectionWithoutSetupIsClosedAfterSessionTimeout)
{
  const int port = freePort();
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  sc.session_timeout = 1.0;
  std::mutex log_mutex;
  std::vector<std::string> closed;  // the "closed an RTSP connection" lines
  auto server = acquireServer(sc,
                              [&](int, const std::string& m)
                              {
                                std::lock_guard<std::mutex> lock(log_mutex);
                                if (m.find("closed an RTSP connection") != std::string::npos)
                                  closed.push_back(m);
                              });
  RtspMount mount(server, "/rear", EncoderConfig{}, 4, {}, {});
  RtspConnection idle(port), idle2(port);
  ASSERT_TRUE(idle.connected());
  ASSERT_TRUE(idle2.connected());
  EXPECT_NE(statusLine(idle.request("OPTIONS", "/rear")).find("200"), std::string::npos);
  EXPECT_TRUE(idle.closedByServer()) << "an idle connection must not be kept";
  EXPECT_TRUE(idle2.closedByServer()) << "an idle connection must not be kept";
  EXPECT_EQ(serverStats(*server).idle_closed, 2u);
  EXPECT_TRUE(waitFor([&] { return serverStats(*server).connections == 0; }, 10.0))
      << serverStats(*server).connections << " connections";
  std::lock_guard<std::mutex> lock(log_mutex);
  EXPECT_EQ(closed.size(), 1u) << "at most one line per 10 s for idle connections closed";
}

// SETUP/TEARDOWN in a loop on one connection: every torn-down session leaves the
// server's books (the map of sessions per connection does not grow), and once the
// connection holds none it is closed as idle like any other.
TEST(RtspStream, SetupTeardownCyclesLeaveNoSessionBehindAndTheConnectionIdlesOut)
{
  const int port = freePort();
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  sc.session_timeout = 1.0;
  auto server = acquireServer(sc);
  FakeCamera cam("mono8", 160, 120, 30);
  EncoderConfig ec;
  ec.retransmission_time = 0.0;  // one m= line, control stream=0
  RtspMount mount(server, "/rear", ec, 4, cam.activeFn(), {});
  cam.start(&mount);
  RtspConnection c(port);
  ASSERT_TRUE(c.connected());
  ASSERT_NE(statusLine(c.request("DESCRIBE", "/rear", "Accept: application/sdp\r\n")).find("200"), std::string::npos);
  constexpr int kCycles = 20;
  int max_sessions = 0;
  for (int i = 0; i < kCycles; ++i)
  {
    const std::string a = c.request("SETUP", "/rear/stream=0", kTcpTransport);
    ASSERT_NE(statusLine(a).find("200"), std::string::npos) << "cycle " << i << ": " << a;
    max_sessions = std::max(max_sessions, serverStats(*server).sessions);
    const std::string t = c.request("TEARDOWN", "/rear", "Session: " + sessionOf(a) + "\r\n");
    ASSERT_NE(statusLine(t).find("200"), std::string::npos) << "cycle " << i << ": " << t;
  }
  EXPECT_LE(max_sessions, 1) << "sessions of torn-down SETUPs are kept";
  EXPECT_TRUE(waitFor([&] { return serverStats(*server).sessions == 0; }, 10.0))
      << serverStats(*server).sessions << " sessions after " << kCycles << " SETUP/TEARDOWN cycles";
  EXPECT_EQ(mount.stats().clients, 0);
  EXPECT_TRUE(c.closedByServer()) << "a connection that tore all its sessions down must idle out";
  EXPECT_EQ(serverStats(*server).idle_closed, 1u);
  EXPECT_TRUE(waitFor([&] { return serverStats(*server).connections == 0; }, 10.0))
      << serverStats(*server).connections << " connections";
  cam.stop();
}

// A connection that plays, with keep-alives as a real client sends them
// (GET_PARAMETER in its session), is never closed by the idle check: it plays on
// well past 2 x session_timeout.
TEST(RtspStream, AConnectionWithALiveSessionSurvivesTheIdleCheck)
{
  const int port = freePort();
  ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = port;
  sc.session_timeout = 1.0;
  auto server = acquireServer(sc);
  FakeCamera cam("mono8", 160, 120, 30);
  EncoderConfig ec;
  ec.retransmission_time = 0.0;
  RtspMount mount(server, "/rear", ec, 4, cam.activeFn(), {});
  cam.start(&mount);
  // RTP and RTCP over UDP to two local sockets (the TCP connection stays RTSP only).
  int rtp = socket(AF_INET, SOCK_DGRAM, 0), rtcp = socket(AF_INET, SOCK_DGRAM, 0);
  int rtp_port = 0;
  for (int p = 40000 + 2 * (getpid() % 10000); p < 65000 && rtp_port == 0; p += 2)
  {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(p));
    if (bind(rtp, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      continue;
    a.sin_port = htons(static_cast<std::uint16_t>(p + 1));
    if (bind(rtcp, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    {
      close(rtp);
      rtp = socket(AF_INET, SOCK_DGRAM, 0);
      continue;
    }
    rtp_port = p;
  }
  ASSERT_NE(rtp_port, 0) << "no free UDP port pair";
  timeval tv{0, 100000};
  setsockopt(rtp, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  RtspConnection c(port);
  ASSERT_TRUE(c.connected());
  ASSERT_NE(statusLine(c.request("DESCRIBE", "/rear", "Accept: application/sdp\r\n")).find("200"), std::string::npos);
  const std::string a = c.request("SETUP", "/rear/stream=0",
                                  "Transport: RTP/AVP;unicast;client_port=" + std::to_string(rtp_port) + "-" +
                                      std::to_string(rtp_port + 1) + "\r\n");
  ASSERT_NE(statusLine(a).find("200"), std::string::npos) << a;
  const std::string session = "Session: " + sessionOf(a) + "\r\n";
  ASSERT_NE(statusLine(c.request("PLAY", "/rear", session)).find("200"), std::string::npos);
  // 3.5 x session_timeout: the idle check runs three times at least.
  std::uint64_t bytes_late = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(3500);
  const auto late = end - std::chrono::milliseconds(1000);
  while (std::chrono::steady_clock::now() < end)
  {
    const std::string k = c.request("GET_PARAMETER", "/rear", session);
    ASSERT_NE(statusLine(k).find("200"), std::string::npos) << "keep-alive: " << (k.empty() ? "connection closed" : k);
    // Drain the RTP socket for ~0.3 s; count what arrives in the last second.
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
    char buf[2048];
    while (std::chrono::steady_clock::now() < until)
    {
      const ssize_t n = recv(rtp, buf, sizeof buf, 0);
      if (n > 0 && std::chrono::steady_clock::now() >= late)
        bytes_late += static_cast<std::uint64_t>(n);
    }
  }
  EXPECT_GT(bytes_late, 0u) << "no RTP in the last second: the stream stopped";
  EXPECT_EQ(serverStats(*server).idle_closed, 0u);
  EXPECT_EQ(serverStats(*server).connections, 1);
  EXPECT_EQ(mount.stats().clients, 1);
  EXPECT_NE(statusLine(c.request("TEARDOWN", "/rear", session)).find("200"), std::string::npos);
  close(rtp);
  close(rtcp);
  cam.stop();
}
