// The streaming benchmark's native parts (bench/stream drives them): a camera
// process serving RTSP through our streamer, a receiver process measuring the
// capture-to-decoded latency, a UDP counter for the gst-launch-1.0 baseline, and
// the synthetic frames both sides encode. ROS-free.
//
//   stream_bench frames  --cam SPEC --out FILE      the frames, concatenated (baseline input)
//   stream_bench serve   --cam SPEC [--cam SPEC..]  serve them on a free loopback port
//   stream_bench receive --url URL [--url URL..] [--plot PNG] [--csv CSV]
//   stream_bench udp-count [--ports N]              count the baseline's RTP bytes
//
// SPEC: comma-separated key=value: path=/front_zoom, enc=yuv422_yuy2, size=1280x720,
// fps=50, bitrate=2000, max_fps=25, out=960x0, keyint=1.0, seed=1.
//
// serve, receive and udp-count print "port ..." / "playing ..." / "flowing" when
// ready, and take SIGUSR1 as a measurement mark: serve and udp-count print their
// counters ("mark ..."), the receiver starts recording at the first mark and prints
// its results ("result ...") at the second, then exits. SIGTERM/SIGINT end them;
// --max-seconds (default 300) bounds each one in any case.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "servosila_engineer/stream/rtsp_streamer.h"
#include "servosila_engineer/stream/stream_receiver.h"

using namespace servosila_engineer::stream;

namespace
{
// --- clocks, output, signals -------------------------------------------------------------

double monoNow()
{
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

std::uint64_t realtimeNs()
{
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<std::uint64_t>(t.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(t.tv_nsec);
}

double cpuSeconds()
{
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::mutex g_out_mutex;

// One line to stdout, whole, flushed (the driver reads it through a pipe).
void emit(const std::string& line)
{
  std::lock_guard<std::mutex> lock(g_out_mutex);
  std::fputs(line.c_str(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

// Blocks SIGUSR1/SIGTERM/SIGINT in this thread and every thread created after it
// (GStreamer's too): they are taken by sigtimedwait in waitSignals only.
sigset_t blockSignals()
{
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGUSR1);
  sigaddset(&s, SIGTERM);
  sigaddset(&s, SIGINT);
  pthread_sigmask(SIG_BLOCK, &s, nullptr);
  return s;
}

// Calls on_mark for each SIGUSR1 until SIGTERM/SIGINT, until on_mark returns false,
// until done() or until deadline (monotonic s).
void waitSignals(const sigset_t& set, double deadline, const std::function<bool()>& on_mark,
                 const std::function<bool()>& done = {})
{
  while (monoNow() < deadline && !(done && done()))
  {
    timespec tick{0, 200000000};
    const int sig = sigtimedwait(&set, nullptr, &tick);
    if (sig == SIGUSR1)
    {
      if (!on_mark())
        return;
    }
    else if (sig == SIGTERM || sig == SIGINT)
      return;
  }
}

std::string fmt(const char* f, double v)
{
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// --- camera specs ------------------------------------------------------------------------

struct CamSpec
{
  std::string path = "/cam";
  std::string encoding = "yuv422_yuy2";
  int width = 1280, height = 720;
  double fps = 50.0;
  int bitrate = 2000, max_fps = 0, out_width = 0, out_height = 0;
  double keyint = 1.0;
  unsigned seed = 1;
  int bytesPerPixel() const { return encoding == "yuv422_yuy2" || encoding == "yuv422" ? 2 : 1; }
  std::size_t frameBytes() const { return static_cast<std::size_t>(width) * height * bytesPerPixel(); }
  int frameCount() const { return std::max(2, static_cast<int>(std::lround(2.0 * fps))); }  // a 2 s loop
};

void parseSize(const std::string& v, int* w, int* h)
{
  const auto x = v.find('x');
  if (x == std::string::npos)
    throw std::runtime_error("bad size '" + v + "': expected WxH");
  *w = std::stoi(v.substr(0, x));
  *h = std::stoi(v.substr(x + 1));
}

CamSpec parseSpec(const std::string& text)
{
  CamSpec c;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
  {
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw std::runtime_error("bad camera spec item '" + item + "': expected key=value");
    const std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    if (k == "path")
      c.path = v;
    else if (k == "enc")
      c.encoding = v;
    else if (k == "size")
      parseSize(v, &c.width, &c.height);
    else if (k == "fps")
      c.fps = std::stod(v);
    else if (k == "bitrate")
      c.bitrate = std::stoi(v);
    else if (k == "max_fps")
      c.max_fps = std::stoi(v);
    else if (k == "out")
      parseSize(v, &c.out_width, &c.out_height);
    else if (k == "keyint")
      c.keyint = std::stod(v);
    else if (k == "seed")
      c.seed = static_cast<unsigned>(std::stoul(v));
    else
      throw std::runtime_error("unknown camera spec key '" + k + "'");
  }
  if (c.encoding != "yuv422_yuy2" && c.encoding.compare(0, 6, "bayer_") != 0)
    throw std::runtime_error("the benchmark makes yuv422_yuy2 and bayer_*8 frames, not " + c.encoding);
  if (c.width < 16 || c.height < 16 || (c.width & 1) || (c.height & 1) || !(c.fps > 0.0 && c.fps <= 240.0))
    throw std::runtime_error("bad camera size or rate in '" + text + "'");
  return c;
}

// --- synthetic frames --------------------------------------------------------------------
// A scene an encoder has to work for: a textured canvas (gradients, blurred noise at
// two scales, blocks, a grating) the camera pans across and back over the 2 s loop,
// a disc moving over it, and fresh sensor noise (sigma 3) in every frame.

cv::Mat makeCanvas(int w, int h, cv::RNG& rng)
{
  cv::Mat c(h, w, CV_32FC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      c.at<cv::Vec3f>(y, x) = cv::Vec3f(60.f + 100.f * x / w, 70.f + 80.f * y / h, 140.f - 60.f * x / w);
  for (const auto& octave : {std::make_pair(24, 45.f), std::make_pair(6, 18.f)})
  {
    cv::Mat small(std::max(2, h / octave.first), std::max(2, w / octave.first), CV_32FC3), big;
    rng.fill(small, cv::RNG::NORMAL, 0.0, 1.0);
    cv::resize(small, big, c.size(), 0, 0, cv::INTER_CUBIC);
    c += big * octave.second;
  }
  for (int i = 0; i < 40; ++i)
  {
    const int x = rng.uniform(0, w), y = rng.uniform(0, h);
    const cv::Rect r(x, y, rng.uniform(w / 40, w / 8), rng.uniform(h / 40, h / 6));
    cv::rectangle(c, r, cv::Scalar(rng.uniform(20, 235), rng.uniform(20, 235), rng.uniform(20, 235)), cv::FILLED);
  }
  for (int y = h / 2; y < h / 2 + h / 6 && y < h; ++y)  // a grating: fine detail
    for (int x = w / 3; x < w / 3 + w / 5 && x < w; ++x)
      c.at<cv::Vec3f>(y, x) = cv::Vec3f::all(128.f + 90.f * std::sin(0.35f * x + 0.05f * y));
  cv::Mat out;
  cv::GaussianBlur(c, c, cv::Size(3, 3), 0.8);
  c.convertTo(out, CV_8UC3);
  return out;
}

// BGR -> the camera's raw layout.
void toRaw(const cv::Mat& bgr, const CamSpec& cam, std::uint8_t* out)
{
  if (cam.encoding == "yuv422_yuy2")
  {
    cv::Mat yuv;
    cv::cvtColor(bgr, yuv, cv::COLOR_BGR2YUV);
    for (int y = 0; y < bgr.rows; ++y)
    {
      const cv::Vec3b* s = yuv.ptr<cv::Vec3b>(y);
      std::uint8_t* d = out + static_cast<std::size_t>(y) * bgr.cols * 2;
      for (int x = 0; x < bgr.cols; x += 2)
      {
        d[2 * x + 0] = s[x][0];
        d[2 * x + 1] = static_cast<std::uint8_t>((s[x][1] + s[x + 1][1] + 1) / 2);
        d[2 * x + 2] = s[x + 1][0];
        d[2 * x + 3] = static_cast<std::uint8_t>((s[x][2] + s[x + 1][2] + 1) / 2);
      }
    }
    return;
  }
  // Bayer: the colour of each site from its 2x2 pattern (channel index in BGR).
  const std::string p = cam.encoding.substr(6, 4);  // grbg, rggb, bggr, gbrg
  auto channel = [](char c) { return c == 'b' ? 0 : c == 'g' ? 1 : 2; };
  const int ch[4] = {channel(p[0]), channel(p[1]), channel(p[2]), channel(p[3])};
  for (int y = 0; y < bgr.rows; ++y)
  {
    const cv::Vec3b* s = bgr.ptr<cv::Vec3b>(y);
    std::uint8_t* d = out + static_cast<std::size_t>(y) * bgr.cols;
    for (int x = 0; x < bgr.cols; ++x)
      d[x] = s[x][ch[(y & 1) * 2 + (x & 1)]];
  }
}

using Frame = std::shared_ptr<std::vector<std::uint8_t>>;

std::vector<Frame> makeFrames(const CamSpec& cam)
{
  cv::RNG rng(cam.seed * 7919u + 17u);
  const int n = cam.frameCount();
  const int pan_x = cam.width / 8, pan_y = cam.height / 16;
  const cv::Mat canvas = makeCanvas(cam.width + pan_x, cam.height + pan_y, rng);
  std::vector<Frame> frames;
  cv::Mat noise(cam.height, cam.width, CV_16SC3), f16, f8;
  for (int i = 0; i < n; ++i)
  {
    const double a = 2.0 * M_PI * i / n;
    const int dx = static_cast<int>(std::lround(pan_x * 0.5 * (1.0 - std::cos(a))));
    const int dy = static_cast<int>(std::lround(pan_y * 0.5 * (1.0 + std::sin(a))));
    cv::Mat view = canvas(cv::Rect(std::min(dx, pan_x), std::min(dy, pan_y), cam.width, cam.height)).clone();
    const cv::Point centre(static_cast<int>(cam.width * (0.5 + 0.35 * std::sin(2 * a))),
                           static_cast<int>(cam.height * (0.5 + 0.3 * std::cos(a))));
    cv::circle(view, centre, cam.height / 10, cv::Scalar(40, 200, 230), cv::FILLED, cv::LINE_AA);
    cv::circle(view, centre, cam.height / 25, cv::Scalar(30, 30, 90), cv::FILLED, cv::LINE_AA);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 3.0);
    view.convertTo(f16, CV_16SC3);
    f16 += noise;
    f16.convertTo(f8, CV_8UC3);  // saturating
    auto raw = std::make_shared<std::vector<std::uint8_t>>(cam.frameBytes());
    toRaw(f8, cam, raw->data());
    frames.push_back(raw);
  }
  return frames;
}

// --- serve -------------------------------------------------------------------------------

int freeTcpPort()
{
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  int port = 0;
  if (fd >= 0 && bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0)
  {
    socklen_t n = sizeof a;
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
    port = ntohs(a.sin_port);
  }
  if (fd >= 0)
    close(fd);
  if (port == 0)
    throw std::runtime_error(std::string("cannot find a free TCP port: ") + std::strerror(errno));
  return port;
}

void addNs(timespec* t, std::int64_t ns)
{
  const std::int64_t v = static_cast<std::int64_t>(t->tv_nsec) + ns;
  t->tv_sec += static_cast<time_t>(v / 1000000000);
  t->tv_nsec = static_cast<long>(v % 1000000000);
}

// A camera: its frames at its rate on CLOCK_MONOTONIC, stamped with CLOCK_REALTIME at
// "capture" (the receiver's clock), pushed while a client watches.
class Producer
{
public:
  Producer(const CamSpec& cam, std::vector<Frame> frames, RtspMount* mount)
      : cam_(cam), frames_(std::move(frames)), mount_(mount)
  {
  }
  ~Producer() { stop(); }
  void start()
  {
    running_ = true;
    thread_ = std::thread([this] { loop(); });
  }
  void stop()
  {
    running_ = false;
    if (thread_.joinable())
      thread_.join();
  }
  std::uint64_t late() const { return late_; }

private:
  void loop()
  {
    const auto period = static_cast<std::int64_t>(std::llround(1e9 / cam_.fps));
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    std::uint64_t i = 0;
    while (running_)
    {
      addNs(&next, period);
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      const std::int64_t behind = (now.tv_sec - next.tv_sec) * 1000000000ll + (now.tv_nsec - next.tv_nsec);
      if (behind > period)  // a stalled camera does not burst: it skips
      {
        ++late_;
        next = now;
      }
      const Frame& data = frames_[i % frames_.size()];
      ++i;
      if (!mount_->active())
        continue;
      RawFrame f;
      f.data = data->data();
      f.size = data->size();
      f.width = static_cast<std::uint32_t>(cam_.width);
      f.height = static_cast<std::uint32_t>(cam_.height);
      f.step = static_cast<std::uint32_t>(cam_.width * cam_.bytesPerPixel());
      f.encoding = cam_.encoding;
      f.stamp_ns = realtimeNs();
      f.owner = data;
      mount_->push(f);
    }
  }
  CamSpec cam_;
  std::vector<Frame> frames_;
  RtspMount* mount_;
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> late_{0};
  std::thread thread_;
};

int serve(const std::vector<CamSpec>& cams, double max_seconds, const sigset_t& signals)
{
  const double deadline = monoNow() + max_seconds;
  std::vector<std::vector<Frame>> frames;
  for (const auto& c : cams)
    frames.push_back(makeFrames(c));
  const std::string e = initGStreamer();
  if (!e.empty())
    throw std::runtime_error(e);
  auto log = [](int level, const std::string& m)
  {
    if (level > 0)
      std::fprintf(stderr, "serve: %s\n", m.c_str());
  };
  std::shared_ptr<RtspServer> server;
  int port = 0;
  for (int attempt = 0; !server; ++attempt)
  {
    ServerConfig sc;
    sc.address = "127.0.0.1";
    sc.port = port = freeTcpPort();
    try
    {
      server = acquireServer(sc, log);
    }
    catch (const std::exception& ex)
    {
      if (attempt >= 4)
        throw;
      std::fprintf(stderr, "serve: %s; another port\n", ex.what());
    }
  }
  std::vector<std::unique_ptr<RtspMount>> mounts;
  std::vector<std::unique_ptr<Producer>> producers;
  for (std::size_t k = 0; k < cams.size(); ++k)
  {
    EncoderConfig ec;
    ec.bitrate = cams[k].bitrate;
    ec.max_fps = cams[k].max_fps;
    ec.width = cams[k].out_width;
    ec.height = cams[k].out_height;
    ec.keyframe_interval = cams[k].keyint;
    mounts.push_back(std::make_unique<RtspMount>(server, cams[k].path, ec, 4, nullptr, log));
  }
  for (std::size_t k = 0; k < cams.size(); ++k)
  {
    producers.push_back(std::make_unique<Producer>(cams[k], std::move(frames[k]), mounts[k].get()));
    producers.back()->start();
  }
  emit("port " + std::to_string(port));
  waitSignals(signals, deadline,
              [&]
              {
                const double t = monoNow(), cpu = cpuSeconds();
                for (std::size_t k = 0; k < mounts.size(); ++k)
                {
                  const MountStats s = mounts[k]->stats();
                  std::ostringstream o;
                  o << "mark path=" << mounts[k]->path() << " t=" << fmt("%.6f", t) << " cpu=" << fmt("%.6f", cpu)
                    << " clients=" << s.clients << " in=" << s.frames_in << " skipped=" << s.frames_skipped
                    << " pushed=" << s.frames_pushed << " dropped=" << s.frames_dropped
                    << " encoded=" << s.frames_encoded << " bytes=" << s.bytes_encoded
                    << " enc_s=" << fmt("%.6f", s.encode_seconds) << " timed=" << s.frames_timed
                    << " enc_max=" << fmt("%.6f", s.encode_max) << " late=" << producers[k]->late()
                    << " out=" << s.width << "x" << s.height;
                  emit(o.str());
                }
                emit("marked");
                return true;
              });
  for (auto& p : producers)
    p->stop();
  producers.clear();
  mounts.clear();
  server.reset();
  return 0;
}

// --- receive -----------------------------------------------------------------------------

struct Sample
{
  double t;        // s since the first mark
  double latency;  // ms, decoded - captured
  std::size_t bytes;
};

struct Stream
{
  std::string url;
  std::unique_ptr<StreamReceiver> receiver;
  std::mutex m;
  std::vector<Sample> samples;
  std::uint64_t without_stamp = 0;
  std::atomic<bool> seen{false};
};

double percentile(std::vector<double> v, double p)
{
  if (v.empty())
    return NAN;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

void plotLatency(const std::vector<Sample>& s, const std::string& title, const std::string& file)
{
  const int W = 1000, H = 420, L = 70, R = 20, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double tmax = 1.0, lmax = 10.0;
  std::vector<double> lat;
  for (const auto& x : s)
  {
    tmax = std::max(tmax, x.t);
    lmax = std::max(lmax, x.latency);
    lat.push_back(x.latency);
  }
  double step = 5.0;  // a round tick step, at most 8 ticks
  for (double c : {5.0, 10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 500.0, 1000.0})
  {
    step = c;
    if (lmax * 1.1 / c <= 8.0)
      break;
  }
  lmax = std::ceil(lmax * 1.1 / step) * step;
  auto px = [&](double t) { return L + static_cast<int>((W - L - R) * t / tmax); };
  auto py = [&](double l) { return H - B - static_cast<int>((H - T - B) * std::max(0.0, l) / lmax); };
  const cv::Scalar grey(200, 200, 200), black(0, 0, 0);
  for (int k = 0; k <= static_cast<int>(std::lround(lmax / step)); ++k)
  {
    const double l = step * k;
    cv::line(img, {L, py(l)}, {W - R, py(l)}, grey, 1);
    cv::putText(img, fmt("%.0f", l), {8, py(l) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  }
  for (int k = 0; k <= 10; ++k)
  {
    const double t = tmax * k / 10;
    cv::putText(img, fmt("%.1f", t), {px(t) - 12, H - B + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {L, T}, {W - R, H - B}, black, 1);
  for (std::size_t k = 1; k < s.size(); ++k)
    cv::line(img, {px(s[k - 1].t), py(s[k - 1].latency)}, {px(s[k].t), py(s[k].latency)}, cv::Scalar(180, 90, 20), 1,
             cv::LINE_AA);
  const double p50 = percentile(lat, 0.5), p99 = percentile(lat, 0.99);
  if (!std::isnan(p50))
  {
    cv::line(img, {L, py(p50)}, {W - R, py(p50)}, cv::Scalar(40, 160, 40), 1, cv::LINE_AA);
    cv::line(img, {L, py(p99)}, {W - R, py(p99)}, cv::Scalar(30, 30, 200), 1, cv::LINE_AA);
  }
  cv::putText(img, title + fmt("   p50 %.1f ms", p50) + fmt(", p99 %.1f ms", p99), {L, 25}, cv::FONT_HERSHEY_SIMPLEX,
              0.55, black, 1, cv::LINE_AA);
  cv::putText(img, "capture-to-decoded latency, ms, per frame", {L + 5, T + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black,
              1, cv::LINE_AA);
  cv::putText(img, "p50", {W - R - 80, T + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(40, 160, 40), 1,
              cv::LINE_AA);
  cv::putText(img, "p99", {W - R - 40, T + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(30, 30, 200), 1,
              cv::LINE_AA);
  cv::putText(img, "time, s", {W / 2 - 20, H - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  if (!cv::imwrite(file, img))
    std::fprintf(stderr, "receive: cannot write %s\n", file.c_str());
}

// Stream k: its receiver, started, recording into its samples while phase is 1.
std::unique_ptr<Stream> startStream(std::size_t k, const std::string& url, std::atomic<int>& phase,
                                    std::atomic<double>& t0)
{
  auto stream = std::make_unique<Stream>();
  Stream* s = stream.get();
  s->url = url;
  ReceiverConfig rc;
  rc.url = url;
  s->receiver = std::make_unique<StreamReceiver>(
      rc,
      [s, k, &phase, &t0](const DecodedFrame& f)
      {
        if (!s->seen.exchange(true))
          emit("playing " + std::to_string(k) + " " + s->url + " " + std::to_string(f.width) + "x" +
               std::to_string(f.height));
        if (phase != 1)
          return;
        std::lock_guard<std::mutex> lock(s->m);
        if (!f.has_stamp)
        {
          ++s->without_stamp;
          return;
        }
        const double lat = (static_cast<double>(f.decoded_ns) - static_cast<double>(f.stamp_ns)) * 1e-6;
        s->samples.push_back({monoNow() - t0, lat, f.access_unit_bytes});
      },
      [k](ReceiverState st, const std::string& why)
      {
        if (st == ReceiverState::kReconnecting)
          std::fprintf(stderr, "receive %zu: reconnecting: %s\n", k, why.c_str());
      });
  s->receiver->start();
  return stream;
}

// Stream k's result line over the recording's span (s), and for stream 0 the plot and the CSV if asked for.
void reportStream(std::size_t k, Stream& s, double span, const std::string& plot, const std::string& plot_title,
                  const std::string& csv)
{
  std::lock_guard<std::mutex> lock(s.m);
  std::vector<double> lat;
  std::size_t bytes = 0;
  for (const auto& x : s.samples)
  {
    lat.push_back(x.latency);
    bytes += x.bytes;
  }
  double mean = 0.0;
  for (double v : lat)
    mean += v / static_cast<double>(lat.size());
  const ReceiverStats rs = s.receiver->stats();
  std::ostringstream o;
  o << "result stream=" << k << " frames=" << lat.size() << " seconds=" << fmt("%.3f", span)
    << " fps=" << fmt("%.2f", static_cast<double>(lat.size()) / span) << " p50_ms=" << fmt("%.2f", percentile(lat, 0.5))
    << " p99_ms=" << fmt("%.2f", percentile(lat, 0.99))
    << " max_ms=" << fmt("%.2f", lat.empty() ? NAN : *std::max_element(lat.begin(), lat.end()))
    << " mean_ms=" << fmt("%.2f", mean) << " kbps=" << fmt("%.1f", 8e-3 * static_cast<double>(bytes) / span)
    << " without_stamp=" << s.without_stamp << " gaps=" << rs.sequence_gaps << " reconnects=" << rs.reconnects;
  emit(o.str());
  if (k == 0 && !plot.empty())
    plotLatency(s.samples, plot_title, plot);
  if (k == 0 && !csv.empty())
  {
    std::ofstream out(csv);
    out << "t_s,latency_ms,access_unit_bytes\n";
    for (const auto& x : s.samples)
      out << fmt("%.6f", x.t) << "," << fmt("%.3f", x.latency) << "," << x.bytes << "\n";
  }
}

int receive(const std::vector<std::string>& urls, const std::string& plot, const std::string& plot_title,
            const std::string& csv, double max_seconds, const sigset_t& signals)
{
  const double deadline = monoNow() + max_seconds;
  checkReceiverElements();
  std::atomic<int> phase{0};  // 0 warming up, 1 recording, 2 done
  std::atomic<double> t0{0.0};
  std::vector<std::unique_ptr<Stream>> streams;
  for (std::size_t k = 0; k < urls.size(); ++k)
    streams.push_back(startStream(k, urls[k], phase, t0));
  waitSignals(signals, deadline,
              [&]
              {
                if (phase == 0)
                {
                  t0 = monoNow();
                  phase = 1;
                  return true;
                }
                phase = 2;
                const double span = monoNow() - t0;
                for (std::size_t k = 0; k < streams.size(); ++k)
                  reportStream(k, *streams[k], span, plot, plot_title, csv);
                emit("done");
                return false;
              });
  for (auto& s : streams)
    s->receiver->stop();
  streams.clear();
  return 0;
}

// --- udp-count ---------------------------------------------------------------------------

int udpCount(int n, double max_seconds, const sigset_t& signals)
{
  const double deadline = monoNow() + max_seconds;
  std::vector<int> fds;
  std::string ports = "port";
  for (int k = 0; k < n; ++k)
  {
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    int rcv = 4 << 20;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcv, sizeof rcv);
    if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      throw std::runtime_error(std::string("cannot bind a UDP port on loopback: ") + std::strerror(errno));
    socklen_t len = sizeof a;
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ports += " " + std::to_string(ntohs(a.sin_port));
    fds.push_back(fd);
  }
  std::vector<std::atomic<std::uint64_t>> bytes(fds.size()), packets(fds.size()), frames(fds.size());
  std::atomic<bool> running{true};
  std::thread reader(
      [&]
      {
        std::vector<pollfd> p;
        for (int fd : fds)
          p.push_back({fd, POLLIN, 0});
        std::vector<std::uint8_t> buf(65536);
        bool flowing = false;
        while (running && monoNow() < deadline)
        {
          if (poll(p.data(), p.size(), 100) <= 0)
            continue;
          for (std::size_t k = 0; k < p.size(); ++k)
          {
            if (!(p[k].revents & POLLIN))
              continue;
            const ssize_t r = recv(fds[k], buf.data(), buf.size(), MSG_DONTWAIT);
            if (r > 12)  // the RTP payload: the H.264 bytes (and FU-A headers)
            {
              bytes[k] += static_cast<std::uint64_t>(r - 12);
              ++packets[k];
              if (buf[1] & 0x80)  // the marker bit: the last packet of an access unit
                ++frames[k];
              if (!flowing)
              {
                flowing = true;
                emit("flowing");
              }
            }
          }
        }
      });
  emit(ports);
  waitSignals(signals, deadline,
              [&]
              {
                std::ostringstream o;
                o << "mark t=" << fmt("%.6f", monoNow());
                for (std::size_t k = 0; k < fds.size(); ++k)
                  o << " bytes" << k << "=" << bytes[k] << " packets" << k << "=" << packets[k] << " frames" << k << "="
                    << frames[k];
                emit(o.str());
                return true;
              });
  running = false;
  reader.join();
  for (int fd : fds)
    close(fd);
  return 0;
}

// --- frames ------------------------------------------------------------------------------

int writeFrames(const CamSpec& cam, const std::string& file)
{
  std::ofstream out(file, std::ios::binary);
  for (const auto& f : makeFrames(cam))
    out.write(reinterpret_cast<const char*>(f->data()), static_cast<std::streamsize>(f->size()));
  out.close();
  if (!out)
    throw std::runtime_error("cannot write " + file);
  emit("frames " + std::to_string(cam.frameCount()) + " bytes " + std::to_string(cam.frameBytes()));
  return 0;
}

int usage()
{
  std::fprintf(stderr,
               "usage: stream_bench frames --cam SPEC --out FILE\n"
               "       stream_bench serve --cam SPEC [--cam SPEC ...] [--max-seconds S]\n"
               "       stream_bench receive --url URL [--url URL ...] [--plot PNG] [--title T] [--csv CSV]"
               " [--max-seconds S]\n"
               "       stream_bench udp-count [--ports N] [--max-seconds S]\n"
               "SPEC: path=/front_zoom,enc=yuv422_yuy2,size=1280x720,fps=50,bitrate=2000,max_fps=25,out=960x0,"
               "keyint=1,seed=1\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv)
{
  const sigset_t signals = blockSignals();
  if (argc < 2)
    return usage();
  const std::string cmd = argv[1];
  std::vector<CamSpec> cams;
  std::vector<std::string> urls;
  std::string out, plot, title, csv;
  double max_seconds = 300.0;
  int ports = 1;
  try
  {
    for (int i = 2; i < argc; ++i)
    {
      const std::string a = argv[i];
      if (i + 1 >= argc)
        return usage();
      const std::string v = argv[++i];
      if (a == "--cam")
        cams.push_back(parseSpec(v));
      else if (a == "--url")
        urls.push_back(v);
      else if (a == "--out")
        out = v;
      else if (a == "--plot")
        plot = v;
      else if (a == "--title")
        title = v;
      else if (a == "--csv")
        csv = v;
      else if (a == "--max-seconds")
        max_seconds = std::stod(v);
      else if (a == "--ports")
        ports = std::stoi(v);
      else
        return usage();
    }
    if (cmd == "frames" && cams.size() == 1 && !out.empty())
      return writeFrames(cams[0], out);
    if (cmd == "serve" && !cams.empty())
      return serve(cams, max_seconds, signals);
    if (cmd == "receive" && !urls.empty())
      return receive(urls, plot, title, csv, max_seconds, signals);
    if (cmd == "udp-count" && ports >= 1 && ports <= 16)
      return udpCount(ports, max_seconds, signals);
    return usage();
  }
  catch (const std::exception& e)
  {
    std::fprintf(stderr, "stream_bench %s: %s\n", cmd.c_str(), e.what());
    return 1;
  }
}
