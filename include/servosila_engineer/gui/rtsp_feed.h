// A camera view fed over RTSP (the wireless link): the streaming core's
// StreamReceiver decodes in GStreamer's threads, and each frame is converted to a
// QImage there too, and rectified there if the view asks (its Rectifier). Frames cross to the widget thread by a queued
// signal through a mailbox that holds at most one frame: a newer frame replaces an older one still waiting (the older
// is dropped, its bytes and count carried over). The widget thread never waits on the network: stopping a receiver (an
// RTSP TEARDOWN over a bad link can take seconds) happens in a thread of its own. ROS-free.
#pragma once

#include <QObject>
#include <QString>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "servosila_engineer/gui/camera_view.h"
#include "servosila_engineer/gui/rectifier.h"

namespace servosila_engineer
{
namespace stream
{
class StreamReceiver;
struct DecodedFrame;
}  // namespace stream

namespace gui
{
/// Between GStreamer's threads and the widget thread; lives in the widget thread.
class FeedMailbox : public QObject
{
  Q_OBJECT
public:
  /// Before the first put: the view's rectification (none: frames as they come).
  void setRectifier(std::shared_ptr<Rectifier> r) { rectifier_ = std::move(r); }
  /// GStreamer's thread: converts (and rectifies) and leaves the frame (replacing a
  /// waiting one). Its encoding says "h264", and the frames the receiver dropped
  /// (damaged, stamp backwards: stream::FrameGate) once there are any.
  void put(const stream::DecodedFrame& f);
  /// Widget thread: the waiting frame, if any.
  bool take(ViewFrame* out);
  void close() { closed_ = true; }
  bool closed() const { return closed_; }

signals:
  void frameWaiting();  // queued to the view: at most one in flight
  void stateChanged(int state, const QString& why);

private:
  std::shared_ptr<Rectifier> rectifier_;  // set before the first put
  std::mutex mutex_;
  bool has_frame_ = false, signalled_ = false;
  ViewFrame pending_;
  int frames_ = 0;
  std::int64_t bytes_ = 0;
  std::atomic<bool> closed_{false};
};

class RtspFeed
{
public:
  using FrameFn = std::function<void(const ViewFrame&)>;
  using StateFn = std::function<void(FeedState, const QString&)>;
  /// on_frame and on_state are called on context's thread (the widget thread), and
  /// never after the feed is destroyed. rectifier: the view's (frames are rectified in
  /// GStreamer's thread while it is enabled), or none.
  /// user, password: for RTSP authentication (from an auth file); a URL's own
  /// userinfo is never used (the URL is taken as displayUrl gives it).
  RtspFeed(const QString& url, QObject* context, const FrameFn& on_frame, const StateFn& on_state,
           std::shared_ptr<Rectifier> rectifier = nullptr, const std::string& user = std::string(),
           const std::string& password = std::string());
  ~RtspFeed();
  RtspFeed(const RtspFeed&) = delete;
  RtspFeed& operator=(const RtspFeed&) = delete;

  /// Starts connecting in the background; a receiver that cannot start (no
  /// GStreamer decoder, not an RTSP URL) reports FeedState::kFailed.
  void start();
  const QString& url() const { return url_; }

private:
  QString url_;
  std::shared_ptr<FeedMailbox> mailbox_;
  std::unique_ptr<stream::StreamReceiver> receiver_;
};

/// Waits for the receivers being stopped in the background (at exit).
void joinRetiredFeeds();

/// The URL without its userinfo (user and password), for showing, storing and logging.
QString displayUrl(const QString& url);

}  // namespace gui
}  // namespace servosila_engineer
