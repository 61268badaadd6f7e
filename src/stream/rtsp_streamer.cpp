#include "servosila_engineer/stream/rtsp_streamer.h"
#include "servosila_engineer/common/clock.h"
#include "servosila_engineer/stream/auth_file.h"

#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <gst/rtsp-server/rtsp-server.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "servosila_engineer/stream/frame_stamp.h"

namespace servosila_engineer
{
namespace stream
{
namespace
{
double steadyNow()
{
  return monotonicSeconds();
}

/// The largest frame side pushed (pixels): a larger one is refused, never allocated.
constexpr std::uint32_t kMaxFrameSide = 16384;
/// s between two log lines of one kind that a network peer can cause (a wrong
/// password, a refused client, an idle connection closed): peers must not flood the log.
constexpr double kPeerLogPeriod = 10.0;

/// At most one log line per kPeerLogPeriod; the lines held back are counted and
/// said with the next one. The caller holds the mutex that guards it.
struct PeerLogThrottle
{
  double last = -1e9;
  std::uint64_t held = 0;
  /// True when a line may go out now; then *held_back is how many were not said since.
  bool pass(double now, std::uint64_t* held_back)
  {
    if (now - last < kPeerLogPeriod)
    {
      ++held;
      return false;
    }
    *held_back = held;
    held = 0;
    last = now;
    return true;
  }
};

std::string heldBack(std::uint64_t n)
{
  return n ? "; " + std::to_string(n) + " more since the last such line" : std::string();
}

struct EncodingCaps
{
  const char* encoding;
  const char* media;   // video/x-raw or video/x-bayer
  const char* format;  // GStreamer format name
  int bytes_per_pixel;
};

constexpr std::array<EncodingCaps, 9> kEncodings = {{
    {"yuv422_yuy2", "video/x-raw", "YUY2", 2},
    {"yuv422", "video/x-raw", "UYVY", 2},
    {"mono8", "video/x-raw", "GRAY8", 1},
    {"rgb8", "video/x-raw", "RGB", 3},
    {"bgr8", "video/x-raw", "BGR", 3},
    {"bayer_grbg8", "video/x-bayer", "grbg", 1},
    {"bayer_rggb8", "video/x-bayer", "rggb", 1},
    {"bayer_bggr8", "video/x-bayer", "bggr", 1},
    {"bayer_gbrg8", "video/x-bayer", "gbrg", 1},
}};

const EncodingCaps* findEncoding(const std::string& encoding)
{
  for (const auto& e : kEncodings)
  {
    if (encoding == e.encoding)
      return &e;
  }
  return nullptr;
}

std::size_t roundUp4(std::size_t v)
{
  return (v + 3) & ~static_cast<std::size_t>(3);
}

std::string gerrorText(GError* e)
{
  std::string s = e ? e->message : "unknown error";
  if (e)
    g_error_free(e);
  return s;
}

// The caps that name our reference timestamp meta (capture stamp; duration = sequence).
GstCaps* stampCaps()
{
  static GstCaps* caps = gst_caps_new_empty_simple("timestamp/x-servosila-capture");
  return caps;
}

bool hasProperty(GstElement* e, const char* name)
{
  return g_object_class_find_property(G_OBJECT_GET_CLASS(e), name) != nullptr;
}

// The path of a request: the mount path without the control suffix ("/stream=0").
std::string requestPath(GstRTSPContext* ctx)
{
  if (!ctx || !ctx->uri || !ctx->uri->abspath)
    return "";
  return ctx->uri->abspath;
}

std::string peerOf(GstRTSPClient* client)
{
  GstRTSPConnection* c = gst_rtsp_client_get_connection(client);
  const gchar* ip = c ? gst_rtsp_connection_get_ip(c) : nullptr;
  return ip ? ip : "?";
}

}  // namespace

std::string supportedEncodings()
{
  return "yuv422_yuy2, yuv422, bayer_grbg8, bayer_rggb8, bayer_bggr8, bayer_gbrg8, mono8, rgb8, bgr8";
}

bool encodingSupported(const std::string& encoding)
{
  return findEncoding(encoding) != nullptr;
}

std::string initGStreamer()
{
  static std::once_flag once;
  static std::string error;
  std::call_once(once,
                 []
                 {
                   GError* e = nullptr;
                   if (!gst_init_check(nullptr, nullptr, &e))
                     error = "cannot initialise GStreamer: " + gerrorText(e);
                 });
  return error;
}

// --- the server ------------------------------------------------------------------------

class RtspServer
{
public:
  RtspServer(const ServerConfig& config, RtspMount::LogFn log);
  ~RtspServer();

  /// Runs fn on the server's main-context thread and waits for it.
  void invoke(const std::function<void()>& fn);

  void addMount(const std::string& path, RtspMount::Impl* mount, GstRTSPMediaFactory* factory);
  void removeMount(const std::string& path);
  RtspMount::Impl* mountFor(const std::string& request_path, std::string* mount_path);

  const ServerConfig config_;
  const RtspMount::LogFn log_;
  GMainContext* context_ = nullptr;
  GMainLoop* loop_ = nullptr;
  GstRTSPServer* server_ = nullptr;
  GstRTSPAuth* auth_ = nullptr;
  std::thread thread_;
  guint source_id_ = 0, pool_watch_id_ = 0;

  std::mutex mutex_;
  std::map<std::string, RtspMount::Impl*> mounts_;  // server thread + add/remove
  // Server thread only: every client is attached to context_ (the thread pool has
  // max_threads 0), so every client, session-pool and media-factory signal runs there.
  std::map<GstRTSPClient*, std::vector<GstRTSPSession*>> sessions_;  // server thread only (refs)
  std::map<GstRTSPClient*, guint> idle_timers_;                      // server thread only: the idle check
  std::set<GstRTSPClient*> connected_;                               // server thread only
  ServerStats stats_;
  // The "wrong credentials", "closed an idle connection" and "closed on arrival" lines
  // (under mutex_).
  PeerLogThrottle auth_log_, idle_log_, cap_log_;

  /// A new connection over max_connections or max_connections_per_peer: counted,
  /// logged, closed on the loop's next turn; true.
  bool overCap(GstRTSPClient* client);
  static void onClientConnected(GstRTSPServer*, GstRTSPClient* client, gpointer self);
  static void onSessionRemoved(GstRTSPSessionPool*, GstRTSPSession* session, gpointer self);
};

namespace
{
void onClosed(GstRTSPClient* c, gpointer p);  // a connection gone (below)

// The frame as a GstBuffer: its own memory, kept alive by its owner (no copy), or a
// copy when its rows are padded otherwise than GStreamer's default stride.
GstBuffer* wrapFrame(const RawFrame& f, const EncodingCaps& ec, std::size_t stride)
{
  GstBuffer* buf = nullptr;
  if (f.step == stride && f.owner)
  {
    auto* holder = new std::shared_ptr<const void>(f.owner);
    const std::size_t bytes = stride * static_cast<std::size_t>(f.height);
    buf = gst_buffer_new_wrapped_full(GST_MEMORY_FLAG_READONLY, const_cast<std::uint8_t*>(f.data), bytes, 0, bytes,
                                      holder, [](gpointer p) { delete static_cast<std::shared_ptr<const void>*>(p); });
  }
  else
  {
    buf = gst_buffer_new_allocate(nullptr, stride * static_cast<std::size_t>(f.height), nullptr);
    GstMapInfo map;
    if (!buf)
      return nullptr;
    if (!gst_buffer_map(buf, &map, GST_MAP_WRITE))
    {
      gst_buffer_unref(buf);
      return nullptr;
    }
    const std::size_t row = static_cast<std::size_t>(f.width) * ec.bytes_per_pixel;
    for (std::uint32_t y = 0; y < f.height; ++y)
      std::memcpy(map.data + static_cast<std::size_t>(y) * stride, f.data + static_cast<std::size_t>(y) * f.step, row);
    gst_buffer_unmap(buf, &map);
  }
  return buf;
}

}  // namespace

struct RtspMount::Impl
{
  RtspServer* server = nullptr;
  std::shared_ptr<RtspServer> server_ref;
  std::string path;
  EncoderConfig config;
  int max_clients = 4;
  ActiveFn on_active;
  LogFn log;
  GstRTSPMediaFactory* factory = nullptr;

  mutable std::mutex mutex;
  bool dead = false;
  GstRTSPMedia* media = nullptr;  // the shared media while it is prepared (ref)
  GstElement* bin = nullptr;      // its pipeline bin (ref)
  GstElement* appsrc = nullptr;   // (ref)
  GstElement* enc = nullptr;      // (ref)
  bool configured = false;        // the media's first frame has set its caps and converters
  std::string media_encoding;
  std::uint32_t media_width = 0, media_height = 0;
  int media_fps = 0;                 // the frame rate in the caps
  std::uint64_t first_stamp_ns = 0;  // max_fps 0: the first frame's stamp, for the source's rate
  /// The sessions playing this mount (max_clients limits them) and their connections.
  std::map<GstRTSPSession*, GstRTSPClient*> sessions;
  MountStats stats;
  PeerLogThrottle refused_log;  // the 503 warning (under mutex)
  GstClockTime last_pts = GST_CLOCK_TIME_NONE;
  std::uint32_t sequence = 0;
  double next_due = 0.0;  // s, capture time of the next frame max_fps lets through

  struct Pending  // a frame handed to the encoder, for its encode time
  {
    FrameStamp stamp;
    double pushed = 0.0;
  };
  std::array<Pending, 64> pending{};
  std::size_t pending_next = 0;

  void say(int level, const std::string& m) const
  {
    if (log)
      log(level, path + ": " + m);
  }

  std::string launchString() const;
  void onMediaConfigure(GstRTSPMedia* media);
  void onUnprepared(GstRTSPMedia* media);
  void releaseMediaLocked();
  bool configureForFrame(const RawFrame& f, const EncodingCaps& caps, std::string* why);
  /// Under mutex: the frame's checks, max_fps, the first frame's configuration and a
  /// size change; false (counted, with the reason) if it is not to be pushed.
  bool admit(const RawFrame& f, const EncodingCaps& ec);
  /// Under mutex: the pipeline's running time now (as do-timestamp would), unique.
  GstClockTime nextPts();
  GstPadProbeReturn onEncoded(GstPadProbeInfo* info);

  static void mediaConfigureCb(GstRTSPMediaFactory*, GstRTSPMedia* media, gpointer self)
  {
    static_cast<Impl*>(self)->onMediaConfigure(media);
  }
  static void unpreparedCb(GstRTSPMedia* media, gpointer self) { static_cast<Impl*>(self)->onUnprepared(media); }
  static GstPadProbeReturn encodedCb(GstPad*, GstPadProbeInfo* info, gpointer self)
  {
    return static_cast<Impl*>(self)->onEncoded(info);
  }
};

namespace
{
std::mutex g_registry_mutex;
std::map<int, std::weak_ptr<RtspServer>> g_servers;

// The htdigest users, through gst-rtsp-server's own reader: it takes a file, so the
// lines our parser validated go to a private temporary file (0600), read and removed.
void addHtdigestUsers(GstRTSPAuth* auth, const std::vector<AuthEntry>& users, GstRTSPToken* token,
                      const std::string& file)
{
  std::string text;
  for (const auto& u : users)
  {
    if (!u.ha1.empty())
      text += u.user + ":" + u.realm + ":" + u.ha1 + "\n";
  }
  if (text.empty())
    return;
  gchar* dir = g_strdup(g_get_tmp_dir());
  std::string tmpl = std::string(dir) + "/servosila_htdigest_XXXXXX";
  g_free(dir);
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = mkstemp(name.data());  // 0600
  if (fd < 0)
    throw std::runtime_error(file + ": cannot pass its htdigest users to the server: cannot create a temporary file: " +
                             std::strerror(errno));
  const bool written = write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  close(fd);
  const gboolean parsed = written && gst_rtsp_auth_parse_htdigest(auth, name.data(), token);
  unlink(name.data());
  if (!parsed)
    throw std::runtime_error(file + ": cannot pass its htdigest users to the server");
}

}  // namespace

std::shared_ptr<RtspServer> acquireServer(const ServerConfig& config, RtspMount::LogFn log)
{
  const std::string e = initGStreamer();
  if (!e.empty())
    throw std::runtime_error(e);
  if (config.port < 1 || config.port > 65535)
    throw std::runtime_error("RTSP port " + std::to_string(config.port) + " is out of range 1..65535");
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  auto it = g_servers.find(config.port);
  if (it != g_servers.end())
  {
    if (auto s = it->second.lock())
    {
      if (s->config_.address != config.address || s->config_.auth_file != config.auth_file ||
          s->config_.realm != config.realm)
        throw std::runtime_error("RTSP port " + std::to_string(config.port) +
                                 " is already served in this process with another address, auth_file or realm (" +
                                 s->config_.address + ")");
      return s;
    }
  }
  auto s = std::make_shared<RtspServer>(config, std::move(log));
  g_servers[config.port] = s;
  return s;
}

ServerStats serverStats(const RtspServer& server)
{
  auto& s = const_cast<RtspServer&>(server);
  std::lock_guard<std::mutex> lock(s.mutex_);
  return s.stats_;
}

RtspServer::RtspServer(const ServerConfig& config, RtspMount::LogFn log) : config_(config), log_(std::move(log))
{
  std::vector<AuthEntry> users;
  if (!config.auth_file.empty())
  {
    if (config.realm.empty())
      throw std::runtime_error("the RTSP realm is empty: an auth_file needs one (the realm of its htdigest lines)");
    users = readAuthFile(config.auth_file);
    // A HA1 hashes the password with the realm: a user of another realm could never log in.
    for (const auto& u : users)
    {
      if (!u.ha1.empty() && u.realm != config.realm)
        throw std::runtime_error(config.auth_file + ":" + std::to_string(u.line) + ": user '" + u.user +
                                 "' is of realm '" + u.realm + "', the server's realm is '" + config.realm +
                                 "' (realm): write the line with htdigest " + config.auth_file + " '" + config.realm +
                                 "' " + u.user);
    }
  }
  context_ = g_main_context_new();
  loop_ = g_main_loop_new(context_, FALSE);
  server_ = gst_rtsp_server_new();
  gst_rtsp_server_set_address(server_, config.address.c_str());
  gst_rtsp_server_set_service(server_, std::to_string(config.port).c_str());
  // The kernel's accept queue (gst-rtsp-server's default is 5): a burst of connections
  // waits in it instead of in SYN retries of a second, and the caps below decide.
  gst_rtsp_server_set_backlog(server_, std::max(16, config.max_connections));
  if (!users.empty())
  {
    auth_ = gst_rtsp_auth_new();
    gst_rtsp_auth_set_supported_methods(auth_, GST_RTSP_AUTH_DIGEST);
    gst_rtsp_auth_set_realm(auth_, config.realm.c_str());
    GstRTSPToken* token = gst_rtsp_token_new(GST_RTSP_TOKEN_MEDIA_FACTORY_ROLE, G_TYPE_STRING, "viewer", nullptr);
    try
    {
      for (const auto& u : users)
      {
        if (!u.password.empty())
          gst_rtsp_auth_add_digest(auth_, u.user.c_str(), u.password.c_str(), token);
      }
      addHtdigestUsers(auth_, users, token, config.auth_file);
    }
    catch (...)
    {
      gst_rtsp_token_unref(token);
      g_object_unref(auth_);
      g_object_unref(server_);
      g_main_loop_unref(loop_);
      g_main_context_unref(context_);
      throw;
    }
    gst_rtsp_token_unref(token);
    gst_rtsp_server_set_auth(server_, auth_);
  }
  // No client threads: gst-rtsp-server then attaches each connection to the context of
  // the source that accepted it, context_, so every client callback (admit, SETUP,
  // TEARDOWN, new-session, closed, send-message, media-configure) runs on thread_,
  // serialised with the idle check and with invoke(). The default pool has one client
  // thread of its own, which would race with thread_.
  GstRTSPThreadPool* threads = gst_rtsp_server_get_thread_pool(server_);
  gst_rtsp_thread_pool_set_max_threads(threads, 0);
  g_object_unref(threads);
  GError* err = nullptr;
  GSource* source = gst_rtsp_server_create_source(server_, nullptr, &err);
  if (!source)
  {
    const std::string why = gerrorText(err);
    if (auth_)
      g_object_unref(auth_);
    g_object_unref(server_);
    g_main_loop_unref(loop_);
    g_main_context_unref(context_);
    throw std::runtime_error("cannot serve RTSP on " + config.address + ":" + std::to_string(config.port) + ": " + why);
  }
  source_id_ = g_source_attach(source, context_);
  g_source_unref(source);
  GstRTSPSessionPool* pool = gst_rtsp_server_get_session_pool(server_);
  GSource* watch = gst_rtsp_session_pool_create_watch(pool);
  pool_watch_id_ = g_source_attach(watch, context_);
  g_source_unref(watch);
  g_signal_connect(pool, "session-removed", G_CALLBACK(onSessionRemoved), this);
  g_object_unref(pool);
  g_signal_connect(server_, "client-connected", G_CALLBACK(onClientConnected), this);
  thread_ = std::thread(
      [this]
      {
        g_main_context_push_thread_default(context_);
        g_main_loop_run(loop_);
        g_main_context_pop_thread_default(context_);
      });
}

RtspServer::~RtspServer()
{
  {
    std::lock_guard<std::mutex> lock(g_registry_mutex);
    auto it = g_servers.find(config_.port);
    if (it != g_servers.end() && it->second.expired())
      g_servers.erase(it);
  }
  invoke(
      [this]
      {
        // Close every connection, so that no client callback runs after this. A client
        // that still has sessions emits "closed" only when they time out, maybe after
        // this server has gone: our handlers go first and its clean-up is done here.
        gst_rtsp_server_client_filter(
            server_,
            [](GstRTSPServer*, GstRTSPClient* c, gpointer self)
            {
              g_signal_handlers_disconnect_by_data(c, self);
              onClosed(c, self);
              gst_rtsp_client_close(c);
              return GST_RTSP_FILTER_REMOVE;
            },
            this);
        GSource* s = g_main_context_find_source_by_id(context_, source_id_);
        if (s)
          g_source_destroy(s);
        s = g_main_context_find_source_by_id(context_, pool_watch_id_);
        if (s)
          g_source_destroy(s);
        // On this thread, where they run: none is inside a handler now.
        g_signal_handlers_disconnect_by_data(server_, this);
        GstRTSPSessionPool* pool = gst_rtsp_server_get_session_pool(server_);
        g_signal_handlers_disconnect_by_data(pool, this);
        g_object_unref(pool);
        for (auto& c : sessions_)
        {
          for (GstRTSPSession* session : c.second)
            g_object_unref(session);
        }
        sessions_.clear();
      });
  g_main_loop_quit(loop_);
  if (thread_.joinable())
    thread_.join();
  if (auth_)
    g_object_unref(auth_);
  g_object_unref(server_);
  g_main_loop_unref(loop_);
  g_main_context_unref(context_);
}

void RtspServer::invoke(const std::function<void()>& fn)
{
  if (std::this_thread::get_id() == thread_.get_id())
  {
    fn();
    return;
  }
  struct Call
  {
    const std::function<void()>* fn;
    std::mutex m;
    std::condition_variable cv;
    bool done = false;
    std::exception_ptr error;
  } call;
  call.fn = &fn;
  g_main_context_invoke(
      context_,
      [](gpointer p) -> gboolean
      {
        auto* c = static_cast<Call*>(p);
        try
        {
          (*c->fn)();
        }
        catch (...)
        {
          c->error = std::current_exception();
        }
        std::lock_guard<std::mutex> lock(c->m);
        c->done = true;
        c->cv.notify_all();
        return G_SOURCE_REMOVE;
      },
      &call);
  std::unique_lock<std::mutex> lock(call.m);
  call.cv.wait(lock, [&] { return call.done; });
  if (call.error)
    std::rethrow_exception(call.error);
}

void RtspServer::addMount(const std::string& path, RtspMount::Impl* mount, GstRTSPMediaFactory* factory)
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (mounts_.count(path))
      throw std::runtime_error("RTSP mount " + path + " on port " + std::to_string(config_.port) +
                               " is already served by another streamer");
    mounts_[path] = mount;
  }
  GstRTSPMountPoints* mp = gst_rtsp_server_get_mount_points(server_);
  gst_rtsp_mount_points_add_factory(mp, path.c_str(), factory);  // takes the reference
  g_object_unref(mp);
}

void RtspServer::removeMount(const std::string& path)
{
  GstRTSPMountPoints* mp = gst_rtsp_server_get_mount_points(server_);
  gst_rtsp_mount_points_remove_factory(mp, path.c_str());
  g_object_unref(mp);
  std::lock_guard<std::mutex> lock(mutex_);
  mounts_.erase(path);
}

RtspMount::Impl* RtspServer::mountFor(const std::string& request_path, std::string* mount_path)
{
  std::lock_guard<std::mutex> lock(mutex_);
  RtspMount::Impl* best = nullptr;
  std::size_t best_len = 0;
  for (const auto& m : mounts_)
  {
    const std::string& p = m.first;
    if (request_path.compare(0, p.size(), p) == 0 &&
        (request_path.size() == p.size() || request_path[p.size()] == '/') && p.size() > best_len)
    {
      best = m.second;
      best_len = p.size();
      if (mount_path)
        *mount_path = p;
    }
  }
  return best;
}

namespace
{
RtspServer* serverOf(gpointer p)
{
  return static_cast<RtspServer*>(p);
}

GstRTSPStatusCode admit(GstRTSPClient* client, GstRTSPContext* ctx, gpointer self)
{
  RtspServer* s = serverOf(self);
  RtspMount::Impl* m = s->mountFor(requestPath(ctx), nullptr);
  if (!m)
    return GST_RTSP_STS_OK;  // the server answers 404 itself
  std::unique_lock<std::mutex> lock(m->mutex);
  // A SETUP in a session that already plays this mount (another stream of it) adds
  // no session; any other SETUP would, and so would the DESCRIBE before it.
  if (ctx && ctx->session && m->sessions.count(ctx->session))
    return GST_RTSP_STS_OK;
  if (static_cast<int>(m->sessions.size()) < m->max_clients)
    return GST_RTSP_STS_OK;
  ++m->stats.refused;  // exact; the warning is throttled
  const int n = static_cast<int>(m->sessions.size());
  std::uint64_t held = 0;
  const bool say = m->refused_log.pass(steadyNow(), &held);
  lock.unlock();
  if (say)
    m->say(1, "refused a client from " + peerOf(client) + " (503): max_clients " + std::to_string(n) +
                  " sessions already play it" + heldBack(held));
  return GST_RTSP_STS_SERVICE_UNAVAILABLE;
}

// Forgets the sessions that match (a session, or every session of a connection) in
// the mounts that match (one path, or "" for all).
void forgetSessions(RtspServer* s, GstRTSPSession* session, GstRTSPClient* client, const std::string& only_path)
{
  std::vector<RtspMount::Impl*> mounts;
  {
    std::lock_guard<std::mutex> lock(s->mutex_);
    for (const auto& m : s->mounts_)
    {
      if (only_path.empty() || m.first == only_path)
        mounts.push_back(m.second);
    }
  }
  for (auto* m : mounts)
  {
    std::lock_guard<std::mutex> lock(m->mutex);
    for (auto it = m->sessions.begin(); it != m->sessions.end();)
    {
      if ((session && it->first == session) || (client && it->second == client))
        it = m->sessions.erase(it);
      else
        ++it;
    }
    m->stats.clients = static_cast<int>(m->sessions.size());
  }
}

// setup-request: the session plays the mount from now on (max_clients counts it).
void onSetupRequest(GstRTSPClient* c, GstRTSPContext* ctx, gpointer p)
{
  RtspServer* srv = serverOf(p);
  RtspMount::Impl* m = srv->mountFor(requestPath(ctx), nullptr);
  if (!m || !ctx->session)
    return;
  std::lock_guard<std::mutex> lock(m->mutex);
  m->sessions[ctx->session] = c;
  m->stats.clients = static_cast<int>(m->sessions.size());
}

// teardown-request: that session stops playing the mount (the connection's other
// sessions still do).
void onTeardownRequest(GstRTSPClient*, GstRTSPContext* ctx, gpointer p)
{
  RtspServer* srv = serverOf(p);
  std::string path;
  if (ctx->session && srv->mountFor(requestPath(ctx), &path))
    forgetSessions(srv, ctx->session, nullptr, path);
}

// Every session_timeout s: a connection without a session at this check and at the
// one before (or, the first time, since it connected) is closed, so a connection
// that never does SETUP holds no socket or memory for long.
struct IdleCheck
{
  RtspServer* server;
  GstRTSPClient* client;  // a reference, dropped with the check
  bool idle_before = true;
};

gboolean idleCheckCb(gpointer p)
{
  auto* check = static_cast<IdleCheck*>(p);
  GList* sessions = gst_rtsp_client_session_filter(check->client, nullptr, nullptr);
  const bool has_session = sessions != nullptr;
  g_list_free_full(sessions, g_object_unref);
  if (has_session || !check->idle_before)
  {
    check->idle_before = !has_session;
    return G_SOURCE_CONTINUE;
  }
  RtspServer* srv = check->server;
  GstRTSPClient* client = check->client;
  srv->idle_timers_.erase(client);  // this source ends by returning G_SOURCE_REMOVE
  std::uint64_t held = 0;
  bool say = false;
  {
    std::lock_guard<std::mutex> lock(srv->mutex_);
    ++srv->stats_.idle_closed;  // exact; the line is throttled
    say = srv->idle_log_.pass(steadyNow(), &held);
  }
  if (say && srv->log_)
  {
    char t[32];
    std::snprintf(t, sizeof t, "%g", srv->config_.session_timeout);
    srv->log_(0, "closed an RTSP connection from " + peerOf(client) + ": no session (SETUP) for session_timeout " + t +
                     " s" + heldBack(held));
  }
  // The check's reference keeps the client while it closes (closing drops the
  // server's; it must not be finalised inside gst_rtsp_client_close).
  gst_rtsp_client_close(client);
  return G_SOURCE_REMOVE;
}

void onNewSession(GstRTSPClient* c, GstRTSPSession* session, gpointer p)
{
  RtspServer* srv = serverOf(p);
  gst_rtsp_session_set_timeout(session, static_cast<guint>(std::max(1.0, srv->config_.session_timeout)));
  srv->sessions_[c].push_back(GST_RTSP_SESSION(g_object_ref(session)));
  std::lock_guard<std::mutex> lock(srv->mutex_);
  ++srv->stats_.sessions;
}

// A connection gone: its idle check, its sessions (a client that vanished without
// TEARDOWN: they go now, not at their timeout, so the last one frees the encoder at once).
void onClosed(GstRTSPClient* c, gpointer p)
{
  RtspServer* srv = serverOf(p);
  auto timer = srv->idle_timers_.find(c);
  if (timer != srv->idle_timers_.end())
  {
    GSource* s = g_main_context_find_source_by_id(srv->context_, timer->second);
    if (s)
      g_source_destroy(s);
    srv->idle_timers_.erase(timer);
  }
  forgetSessions(srv, nullptr, c, "");
  if (srv->connected_.erase(c) == 0)
    return;  // already closed
  {
    std::lock_guard<std::mutex> lock(srv->mutex_);
    --srv->stats_.connections;
  }
  auto it = srv->sessions_.find(c);
  if (it == srv->sessions_.end())
    return;
  // Out of the map first: removing a session from the pool emits session-removed
  // (onSessionRemoved), which must find nothing left to drop.
  const std::vector<GstRTSPSession*> sessions = std::move(it->second);
  srv->sessions_.erase(it);
  {
    std::lock_guard<std::mutex> lock(srv->mutex_);
    srv->stats_.sessions -= static_cast<int>(sessions.size());
  }
  GstRTSPSessionPool* pool = gst_rtsp_server_get_session_pool(srv->server_);
  for (GstRTSPSession* session : sessions)
  {
    gst_rtsp_session_pool_remove(pool, session);
    g_object_unref(session);
  }
  g_object_unref(pool);
}

// send-message: counts the server's 401s to wrong credentials and its 404s.
void onSendMessage(GstRTSPClient* c, GstRTSPContext* ctx, GstRTSPMessage* message, gpointer p)
{
  RtspServer* srv = serverOf(p);
  if (gst_rtsp_message_get_type(message) != GST_RTSP_MESSAGE_RESPONSE)
    return;
  GstRTSPStatusCode code = GST_RTSP_STS_OK;
  gst_rtsp_message_parse_response(message, &code, nullptr, nullptr);
  const std::string path = requestPath(ctx);
  if (code == GST_RTSP_STS_UNAUTHORIZED && ctx && ctx->request)
  {
    gchar* value = nullptr;
    if (gst_rtsp_message_get_header(ctx->request, GST_RTSP_HDR_AUTHORIZATION, &value, 0) == GST_RTSP_OK)
    {
      // At most one warning per kPeerLogPeriod (a password guesser must not flood
      // the log); the count stays exact. The peer and the path only: never the credentials.
      std::uint64_t held = 0;
      bool warn = false;
      {
        std::lock_guard<std::mutex> lock(srv->mutex_);
        ++srv->stats_.auth_failures;
        warn = srv->auth_log_.pass(steadyNow(), &held);
      }
      if (warn && srv->log_)
        srv->log_(1, "rejected wrong credentials from " + peerOf(c) + " for " + path + " (401)" + heldBack(held));
    }
  }
  else if (code == GST_RTSP_STS_NOT_FOUND)
  {
    std::lock_guard<std::mutex> lock(srv->mutex_);
    ++srv->stats_.not_found;
  }
}

}  // namespace

void RtspServer::onSessionRemoved(GstRTSPSessionPool*, GstRTSPSession* session, gpointer self)
{
  // Torn down, timed out or its connection closed: it plays nothing any more, and
  // its connection no longer holds it (a SETUP/TEARDOWN loop must not grow sessions_).
  RtspServer* srv = serverOf(self);
  forgetSessions(srv, session, nullptr, "");
  for (auto it = srv->sessions_.begin(); it != srv->sessions_.end(); ++it)
  {
    auto& v = it->second;
    auto s = std::find(v.begin(), v.end(), session);
    if (s == v.end())
      continue;
    v.erase(s);
    if (v.empty())
      srv->sessions_.erase(it);
    {
      std::lock_guard<std::mutex> lock(srv->mutex_);
      --srv->stats_.sessions;
    }
    g_object_unref(session);  // the pool holds its own reference while it emits this
    break;
  }
}

// A connection over a cap: closed from the server's context once the accept is done (the
// client is not finalised inside its own signal).
struct RefusedClose
{
  GstRTSPClient* client;  // a reference, dropped with this
};

gboolean refusedCloseCb(gpointer p)
{
  gst_rtsp_client_close(static_cast<RefusedClose*>(p)->client);
  return G_SOURCE_REMOVE;
}

bool RtspServer::overCap(GstRTSPClient* client)
{
  const std::string peer = peerOf(client);
  std::size_t same_peer = 0;
  for (GstRTSPClient* c : connected_)
    same_peer += peerOf(c) == peer ? 1 : 0;
  const bool total = connected_.size() >= static_cast<std::size_t>(std::max(1, config_.max_connections));
  const bool per_peer = same_peer >= static_cast<std::size_t>(std::max(1, config_.max_connections_per_peer));
  if (!total && !per_peer)
    return false;
  std::uint64_t held = 0;
  bool say = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.refused_connections;
    say = cap_log_.pass(steadyNow(), &held);
  }
  if (say && log_)
    log_(1, "closed an RTSP connection from " + peer + " on arrival: " +
                (total ? "max_connections " + std::to_string(config_.max_connections) + " are open"
                       : "max_connections_per_peer " + std::to_string(config_.max_connections_per_peer) +
                             " are open from that address") +
                heldBack(held));
  GSource* close = g_idle_source_new();
  g_source_set_callback(close, refusedCloseCb, new RefusedClose{GST_RTSP_CLIENT(g_object_ref(client))},
                        [](gpointer p)
                        {
                          auto* r = static_cast<RefusedClose*>(p);
                          g_object_unref(r->client);
                          delete r;
                        });
  g_source_attach(close, context_);
  g_source_unref(close);
  return true;
}

void RtspServer::onClientConnected(GstRTSPServer*, GstRTSPClient* client, gpointer self)
{
  RtspServer* s = serverOf(self);
  if (s->overCap(client))
    return;  // no signals, no idle check: it closes on the next turn of the loop
  s->connected_.insert(client);
  {
    std::lock_guard<std::mutex> lock(s->mutex_);
    ++s->stats_.connections;
  }
  GSource* idle = g_timeout_source_new(static_cast<guint>(std::max(1.0, s->config_.session_timeout) * 1000.0));
  g_source_set_callback(idle, idleCheckCb, new IdleCheck{s, GST_RTSP_CLIENT(g_object_ref(client))},
                        [](gpointer p)
                        {
                          auto* check = static_cast<IdleCheck*>(p);
                          g_object_unref(check->client);
                          delete check;
                        });
  s->idle_timers_[client] = g_source_attach(idle, s->context_);
  g_source_unref(idle);
  g_signal_connect(client, "pre-describe-request", G_CALLBACK(admit), self);
  g_signal_connect(client, "pre-setup-request", G_CALLBACK(admit), self);
  g_signal_connect(client, "setup-request", G_CALLBACK(onSetupRequest), self);
  g_signal_connect(client, "teardown-request", G_CALLBACK(onTeardownRequest), self);
  g_signal_connect(client, "new-session", G_CALLBACK(onNewSession), self);
  g_signal_connect(client, "closed", G_CALLBACK(onClosed), self);
  g_signal_connect(client, "send-message", G_CALLBACK(onSendMessage), self);
}

// --- a mount ---------------------------------------------------------------------------

std::string RtspMount::Impl::launchString() const
{
  const int fps = config.max_fps > 0 ? config.max_fps : 30;
  const int key_int = std::max(1, static_cast<int>(std::lround(config.keyframe_interval * fps)));
  std::ostringstream enc;
  enc << config.encoder << " name=enc";
  if (config.encoder == "x264enc")
  {
    enc << " tune=zerolatency speed-preset=" << config.speed_preset << " bframes=0 b-adapt=false"
        << " key-int-max=" << key_int << " bitrate=" << config.bitrate << " byte-stream=true"
        << " vbv-buf-capacity=" << std::max(100, 1000 / fps * 3);
  }
  std::ostringstream s;
  // appsrc: at most one frame waiting for the encoder; a newer frame pushes the older
  // one out (leaky downstream), it is never queued behind it.
  s << "( appsrc name=src is-live=true format=time do-timestamp=false block=false max-buffers=1"
    << " leaky-type=downstream ! videoconvert name=conv ! videoscale ! capsfilter name=size"
    << " caps=video/x-raw,format=I420 ! " << enc.str()
    << " ! video/x-h264,stream-format=byte-stream,alignment=au ! rtph264pay name=pay0 pt=96 config-interval=0 )";
  return s.str();
}

void RtspMount::Impl::onMediaConfigure(GstRTSPMedia* m)
{
  GstElement* element = gst_rtsp_media_get_element(m);
  GstElement* src = gst_bin_get_by_name(GST_BIN(element), "src");
  GstElement* encoder = gst_bin_get_by_name(GST_BIN(element), "enc");
  if (!src || !encoder)
  {
    say(2, "the pipeline has no appsrc 'src' or encoder 'enc'");
    if (src)
      gst_object_unref(src);
    if (encoder)
      gst_object_unref(encoder);
    gst_object_unref(element);
    return;
  }
  // Settings changed at runtime (dynamic_reconfigure) apply to new media too.
  if (hasProperty(encoder, "bitrate"))
    g_object_set(encoder, "bitrate", static_cast<guint>(config.bitrate), nullptr);
  GstPad* pad = gst_element_get_static_pad(encoder, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, &Impl::encodedCb, this, nullptr);
  gst_object_unref(pad);
  g_signal_connect(m, "unprepared", G_CALLBACK(&Impl::unpreparedCb), this);
  {
    std::lock_guard<std::mutex> lock(mutex);
    releaseMediaLocked();
    media = GST_RTSP_MEDIA(g_object_ref(m));
    bin = element;
    appsrc = src;
    enc = encoder;
    configured = false;
    media_encoding.clear();
    media_width = media_height = 0;  // a new appsrc has no caps yet
    media_fps = 0;
    first_stamp_ns = 0;
    last_pts = GST_CLOCK_TIME_NONE;
    next_due = 0.0;
    ++stats.sessions;
  }
  say(0, "a client is watching: streaming starts");
  if (on_active)
    on_active(true);
}

void RtspMount::Impl::releaseMediaLocked()
{
  if (appsrc)
    gst_object_unref(appsrc);
  if (enc)
    gst_object_unref(enc);
  if (bin)
    gst_object_unref(bin);
  if (media)
  {
    g_signal_handlers_disconnect_by_data(media, this);
    g_object_unref(media);
  }
  appsrc = enc = bin = nullptr;
  media = nullptr;
}

void RtspMount::Impl::onUnprepared(GstRTSPMedia* m)
{
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (m != media || dead)
      return;
    releaseMediaLocked();
  }
  say(0, "no client is watching: streaming stops");
  if (on_active)
    on_active(false);
}

bool RtspMount::Impl::configureForFrame(const RawFrame& f, const EncodingCaps& ec, std::string* why)
{
  // The first frame of a media decides its input caps and, for Bayer, the
  // demosaicing element; nothing has flowed yet, so the pipeline can be relinked.
  if (std::string(ec.media) == "video/x-bayer")
  {
    GstElement* conv = gst_bin_get_by_name(GST_BIN(bin), "conv");
    GstElement* bayer = gst_element_factory_make("bayer2rgb", nullptr);
    if (!bayer)
    {
      gst_object_unref(conv);
      *why = "GStreamer's bayer2rgb (gstreamer1.0-plugins-bad) is missing: cannot stream " + f.encoding;
      return false;
    }
    gst_element_unlink(appsrc, conv);
    gst_bin_add(GST_BIN(bin), bayer);
    if (!gst_element_link(appsrc, bayer) || !gst_element_link(bayer, conv))
    {
      gst_object_unref(conv);
      *why = "cannot link bayer2rgb into the pipeline";
      return false;
    }
    gst_element_sync_state_with_parent(bayer);
    gst_object_unref(conv);
  }
  // Output size: downscale only, even dimensions, aspect kept when one is 0.
  int w = config.width, h = config.height;
  if (w <= 0 && h <= 0)
  {
    w = static_cast<int>(f.width);
    h = static_cast<int>(f.height);
  }
  else if (w <= 0)
    w = static_cast<int>(std::lround(static_cast<double>(h) * f.width / f.height));
  else if (h <= 0)
    h = static_cast<int>(std::lround(static_cast<double>(w) * f.height / f.width));
  w = std::max(2, std::min(w, static_cast<int>(f.width)) & ~1);
  h = std::max(2, std::min(h, static_cast<int>(f.height)) & ~1);
  // A key frame every keyframe_interval s at the rate frames are sent.
  GstElement* encoder = gst_bin_get_by_name(GST_BIN(bin), "enc");
  if (encoder && hasProperty(encoder, "key-int-max"))
    g_object_set(encoder, "key-int-max",
                 static_cast<guint>(std::max(1L, std::lround(config.keyframe_interval * media_fps))), nullptr);
  if (encoder)
    gst_object_unref(encoder);
  GstElement* size = gst_bin_get_by_name(GST_BIN(bin), "size");
  GstCaps* out = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "I420", "width", G_TYPE_INT, w, "height",
                                     G_TYPE_INT, h, nullptr);
  g_object_set(size, "caps", out, nullptr);
  gst_caps_unref(out);
  gst_object_unref(size);
  return true;
}

GstPadProbeReturn RtspMount::Impl::onEncoded(GstPadProbeInfo* info)
{
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  if (!buf)
    return GST_PAD_PROBE_OK;
  // The stamp rides on the raw buffer as a reference timestamp meta, which the
  // converters and GstVideoEncoder copy to the access unit (the encoder rebases PTS,
  // so the PTS cannot be the key).
  Pending p;
  GstReferenceTimestampMeta* meta = gst_buffer_get_reference_timestamp_meta(buf, stampCaps());
  const bool stamped = meta != nullptr;
  if (stamped)
  {
    p.stamp.stamp_ns = meta->timestamp;
    p.stamp.sequence = static_cast<std::uint32_t>(meta->duration);
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& e : pending)
    {
      if (e.stamp.sequence == p.stamp.sequence && e.stamp.stamp_ns == p.stamp.stamp_ns)
      {
        p.pushed = e.pushed;
        break;
      }
    }
  }
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ))
    return GST_PAD_PROBE_OK;
  std::size_t out_size = map.size;
  if (stamped)
  {
    std::vector<std::uint8_t> au = insertStampSei(map.data, map.size, p.stamp);
    gst_buffer_unmap(buf, &map);
    out_size = au.size();
    GstBuffer* nb = gst_buffer_new_allocate(nullptr, au.size(), nullptr);
    gst_buffer_fill(nb, 0, au.data(), au.size());
    gst_buffer_copy_into(nb, buf, static_cast<GstBufferCopyFlags>(GST_BUFFER_COPY_FLAGS | GST_BUFFER_COPY_TIMESTAMPS),
                         0, static_cast<gsize>(-1));
    gst_buffer_unref(buf);
    GST_PAD_PROBE_INFO_DATA(info) = nb;
  }
  else
  {
    gst_buffer_unmap(buf, &map);
  }
  const double now = steadyNow();
  std::lock_guard<std::mutex> lock(mutex);
  ++stats.frames_encoded;
  stats.bytes_encoded += out_size;
  if (stamped && p.pushed > 0.0)
  {
    const double dt = now - p.pushed;
    stats.encode_seconds += dt;
    ++stats.frames_timed;
    stats.encode_max = std::max(stats.encode_max, dt);
  }
  return GST_PAD_PROBE_OK;
}

RtspMount::RtspMount(std::shared_ptr<RtspServer> server, const std::string& path, const EncoderConfig& config,
                     int max_clients, ActiveFn on_active, LogFn log)
    : impl_(std::make_shared<Impl>())
{
  if (path.size() < 2 || path[0] != '/' || path.back() == '/' || path.find("//") != std::string::npos ||
      path.find_first_of(" \t?#%") != std::string::npos)
    throw std::runtime_error("bad RTSP mount '" + path + "': expected a path like /front_zoom or /stereo/left");
  if (config.bitrate < 1 || config.bitrate > 1000000)
    throw std::runtime_error("bitrate " + std::to_string(config.bitrate) + " kbit/s is out of range 1..1000000");
  if (config.max_fps < 0 || config.max_fps > 1000)
    throw std::runtime_error("max_fps " + std::to_string(config.max_fps) + " is out of range 0..1000");
  if (config.width < 0 || config.height < 0 || config.width > 16384 || config.height > 16384)
    throw std::runtime_error("width/height must be 0..16384");
  if (!(config.keyframe_interval > 0.0 && config.keyframe_interval <= 3600.0))
    throw std::runtime_error("keyframe_interval must be in (0, 3600] s");
  if (!(config.retransmission_time >= 0.0 && config.retransmission_time <= 10.0))
    throw std::runtime_error("retransmission_time must be in [0, 10] s");
  if (max_clients < 1)
    throw std::runtime_error("max_clients must be >= 1");
  GstElementFactory* ef = gst_element_factory_find(config.encoder.c_str());
  if (!ef)
    throw std::runtime_error("unknown GStreamer encoder element '" + config.encoder +
                             "' (gst-inspect-1.0 | grep -i h264 lists this machine's H.264 encoders)");
  const bool is_encoder = gst_element_factory_list_is_type(ef, GST_ELEMENT_FACTORY_TYPE_ENCODER);
  gst_object_unref(ef);
  if (!is_encoder)
    throw std::runtime_error("GStreamer element '" + config.encoder + "' is not an encoder");
  Impl& m = *impl_;
  m.server_ref = server;
  m.server = server.get();
  m.path = path;
  m.config = config;
  m.max_clients = max_clients;
  m.on_active = std::move(on_active);
  m.log = std::move(log);
  m.stats.bitrate = config.bitrate;
  m.stats.max_fps = config.max_fps;
  m.factory = gst_rtsp_media_factory_new();
  gst_rtsp_media_factory_set_launch(m.factory, m.launchString().c_str());
  gst_rtsp_media_factory_set_shared(m.factory, TRUE);
  gst_rtsp_media_factory_set_suspend_mode(m.factory, GST_RTSP_SUSPEND_MODE_NONE);
  gst_rtsp_media_factory_set_latency(m.factory, 0);
  if (config.retransmission_time > 0.0)
  {
    gst_rtsp_media_factory_set_profiles(m.factory,
                                        static_cast<GstRTSPProfile>(GST_RTSP_PROFILE_AVP | GST_RTSP_PROFILE_AVPF));
    gst_rtsp_media_factory_set_retransmission_time(m.factory,
                                                   static_cast<GstClockTime>(config.retransmission_time * GST_SECOND));
  }
  if (server->auth_)
  {
    gst_rtsp_media_factory_add_role(m.factory, "viewer", GST_RTSP_PERM_MEDIA_FACTORY_ACCESS, G_TYPE_BOOLEAN, TRUE,
                                    GST_RTSP_PERM_MEDIA_FACTORY_CONSTRUCT, G_TYPE_BOOLEAN, TRUE, nullptr);
  }
  g_signal_connect(m.factory, "media-configure", G_CALLBACK(&Impl::mediaConfigureCb), impl_.get());
  try
  {
    g_object_ref(m.factory);  // one for the mount points, one for us
    server->invoke([&] { server->addMount(path, impl_.get(), m.factory); });
  }
  catch (...)
  {
    g_signal_handlers_disconnect_by_data(m.factory, impl_.get());
    g_object_unref(m.factory);
    g_object_unref(m.factory);
    throw;
  }
}

RtspMount::~RtspMount()
{
  Impl& m = *impl_;
  m.server->invoke(
      [&]
      {
        m.server->removeMount(m.path);
        g_signal_handlers_disconnect_by_data(m.factory, impl_.get());
        GstRTSPMedia* media = nullptr;
        std::set<GstRTSPClient*> watching;
        {
          std::lock_guard<std::mutex> lock(m.mutex);
          m.dead = true;
          if (m.media)
            media = GST_RTSP_MEDIA(g_object_ref(m.media));
          m.releaseMediaLocked();
          for (const auto& session : m.sessions)
            watching.insert(session.second);
        }
        // Its clients first, so that no session is left playing a pipeline that goes.
        gst_rtsp_server_client_filter(
            m.server->server_,
            [](GstRTSPServer*, GstRTSPClient* c, gpointer p)
            {
              if (static_cast<std::set<GstRTSPClient*>*>(p)->count(c))
                gst_rtsp_client_close(c);
              return GST_RTSP_FILTER_KEEP;
            },
            &watching);
        if (media)
        {
          gst_rtsp_media_unprepare(media);
          g_object_unref(media);
        }
      });
  g_object_unref(m.factory);
}

bool RtspMount::Impl::admit(const RawFrame& f, const EncodingCaps& ec)
{
  // Every size in 64 bits: a 32-bit width x bytes per pixel wraps (2^31 x 2 = 0).
  const std::uint64_t row = static_cast<std::uint64_t>(f.width) * static_cast<std::uint64_t>(ec.bytes_per_pixel);
  const std::uint64_t need = static_cast<std::uint64_t>(f.step) * static_cast<std::uint64_t>(f.height);
  std::string why;
  if (f.width < 2 || f.height < 2 || f.width > kMaxFrameSide || f.height > kMaxFrameSide)
    why = "frame " + std::to_string(f.width) + "x" + std::to_string(f.height) + " is outside 2.." +
          std::to_string(kMaxFrameSide) + " pixels a side";
  else if (f.step < row)
    why = "step " + std::to_string(f.step) + " < width " + std::to_string(f.width) + " x " +
          std::to_string(ec.bytes_per_pixel) + " bytes";
  else if (!f.data || f.size < need)
    why = "frame " + std::to_string(f.width) + "x" + std::to_string(f.height) + " step " + std::to_string(f.step) +
          " needs " + std::to_string(need) + " bytes, has " + std::to_string(f.data ? f.size : 0);
  if (!why.empty())
  {
    ++stats.frames_rejected;
    stats.last_error = why;
    return false;
  }
  // max_fps, by capture time (a little early is on time: the source's jitter).
  const double t = static_cast<double>(f.stamp_ns) * 1e-9;
  if (config.max_fps > 0)
  {
    const double period = 1.0 / config.max_fps;
    if (next_due > 0.0 && t < next_due - 0.25 * period)
    {
      ++stats.frames_skipped;
      return false;
    }
    next_due = (next_due > 0.0 && t < next_due + period) ? next_due + period : t + period;
  }
  if (!configured)
  {
    // The caps need a real frame rate: with 0/1 x264enc feeds x264 variable-rate input
    // and holds every frame until the next one comes (one frame period of latency).
    // max_fps, or else the source's rate from the first two capture stamps.
    if (config.max_fps > 0)
      media_fps = config.max_fps;
    else if (first_stamp_ns == 0 || f.stamp_ns <= first_stamp_ns)
    {
      first_stamp_ns = f.stamp_ns;
      ++stats.frames_skipped;
      return false;
    }
    else
    {
      const double dt = 1e-9 * static_cast<double>(f.stamp_ns - first_stamp_ns);
      media_fps = std::max(1, std::min(240, static_cast<int>(std::lround(1.0 / dt))));
    }
    std::string why;
    if (!configureForFrame(f, ec, &why))
    {
      ++stats.frames_rejected;
      stats.last_error = why;
      return false;
    }
    configured = true;
    media_encoding = f.encoding;
  }
  else if (f.encoding != media_encoding)
  {
    ++stats.frames_rejected;
    stats.last_error = "the encoding changed from " + media_encoding + " to " + f.encoding +
                       " while streaming: clients must reconnect to see it";
    return false;
  }
  if (f.width != media_width || f.height != media_height)
  {
    GstCaps* caps = gst_caps_new_simple(ec.media, "format", G_TYPE_STRING, ec.format, "width", G_TYPE_INT,
                                        static_cast<int>(f.width), "height", G_TYPE_INT, static_cast<int>(f.height),
                                        "framerate", GST_TYPE_FRACTION, media_fps, 1, nullptr);
    gst_app_src_set_caps(GST_APP_SRC(appsrc), caps);
    gst_caps_unref(caps);
    media_width = f.width;
    media_height = f.height;
  }
  stats.encoding = f.encoding;
  stats.width = f.width;
  stats.height = f.height;
  return true;
}

GstClockTime RtspMount::Impl::nextPts()
{
  GstClockTime pts = 0;
  GstClock* clock = gst_element_get_clock(appsrc);
  if (clock)
  {
    const GstClockTime now = gst_clock_get_time(clock);
    const GstClockTime base = gst_element_get_base_time(appsrc);
    pts = now > base ? now - base : 0;
    gst_object_unref(clock);
  }
  if (last_pts != GST_CLOCK_TIME_NONE && pts <= last_pts)
    pts = last_pts + 1;
  last_pts = pts;
  return pts;
}

void RtspMount::push(const RawFrame& f)
{
  Impl& m = *impl_;
  const EncodingCaps* ec = findEncoding(f.encoding);
  std::unique_lock<std::mutex> lock(m.mutex);
  ++m.stats.frames_in;
  if (!m.appsrc || m.dead)
    return;
  if (!ec)
  {
    ++m.stats.frames_rejected;
    m.stats.last_error = "unsupported encoding '" + f.encoding + "' (supported: " + supportedEncodings() + ")";
    return;
  }
  if (!m.admit(f, *ec))
    return;
  // admit() bounds width to kMaxFrameSide: no overflow.
  const std::size_t stride =
      roundUp4(static_cast<std::size_t>(f.width) * static_cast<std::size_t>(ec->bytes_per_pixel));
  GstBuffer* buf = wrapFrame(f, *ec, stride);
  if (!buf)
  {
    ++m.stats.frames_rejected;
    m.stats.last_error = "cannot allocate " + std::to_string(stride * f.height) + " bytes for a " +
                         std::to_string(f.width) + "x" + std::to_string(f.height) + " frame";
    return;
  }
  const GstClockTime pts = m.nextPts();
  GST_BUFFER_PTS(buf) = pts;
  GST_BUFFER_DTS(buf) = pts;
  gst_buffer_add_reference_timestamp_meta(buf, stampCaps(), f.stamp_ns, m.sequence);
  Impl::Pending& p = m.pending[m.pending_next];
  m.pending_next = (m.pending_next + 1) % m.pending.size();
  p.stamp.stamp_ns = f.stamp_ns;
  p.stamp.sequence = m.sequence++;
  p.pushed = steadyNow();
  GstElement* src = GST_ELEMENT(gst_object_ref(m.appsrc));
  // A frame still waiting for the encoder is pushed out by this one.
  guint64 waiting = gst_app_src_get_current_level_buffers(GST_APP_SRC(src));
  if (waiting > 0)
    ++m.stats.frames_dropped;
  ++m.stats.frames_pushed;
  lock.unlock();
  gst_app_src_push_buffer(GST_APP_SRC(src), buf);  // takes buf
  gst_object_unref(src);
}

void RtspMount::setBitrate(int kbps)
{
  Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  m.config.bitrate = kbps;
  m.stats.bitrate = kbps;
  if (m.enc && hasProperty(m.enc, "bitrate"))
    g_object_set(m.enc, "bitrate", static_cast<guint>(kbps), nullptr);
}

void RtspMount::setMaxFps(int fps)
{
  Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  m.config.max_fps = fps;
  m.stats.max_fps = fps;
  m.next_due = 0.0;
}

bool RtspMount::active() const
{
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->appsrc != nullptr;
}

MountStats RtspMount::stats() const
{
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

const std::string& RtspMount::path() const
{
  return impl_->path;
}

}  // namespace stream
}  // namespace servosila_engineer
