#include "servosila_engineer/gui/rtsp_feed.h"

#include <chrono>
#include <exception>
#include <thread>
#include <vector>

#include "servosila_engineer/common/clock.h"
#include "servosila_engineer/stream/stream_receiver.h"

namespace servosila_engineer
{
namespace gui
{
namespace
{
std::int64_t systemNs()
{
  return realtimeNs();
}

FeedState feedState(stream::ReceiverState s)
{
  switch (s)
  {
    case stream::ReceiverState::kConnecting:
      return FeedState::kConnecting;
    case stream::ReceiverState::kPlaying:
      return FeedState::kPlaying;
    case stream::ReceiverState::kReconnecting:
      return FeedState::kReconnecting;
    case stream::ReceiverState::kStopped:
      break;
  }
  return FeedState::kIdle;
}

// Receivers being stopped, each in a thread of its own.
struct Retired
{
  std::mutex mutex;
  std::vector<std::thread> threads;
  ~Retired() { join(); }
  void add(std::unique_ptr<stream::StreamReceiver> r)
  {
    std::lock_guard<std::mutex> lock(mutex);
    threads.emplace_back([r = std::move(r)]() mutable { r.reset(); });
  }
  void join()
  {
    std::vector<std::thread> t;
    {
      std::lock_guard<std::mutex> lock(mutex);
      t.swap(threads);
    }
    for (auto& th : t)
      th.join();
  }
};

Retired& retired()
{
  static Retired r;
  return r;
}

}  // namespace

void FeedMailbox::put(const stream::DecodedFrame& f)
{
  if (closed_)
    return;
  ViewFrame v;
  // The conversion (a copy out of GStreamer's buffer, or the rectified picture) happens
  // here, off the widget thread.
  const QImage decoded(f.rgb, static_cast<int>(f.width), static_cast<int>(f.height), static_cast<int>(f.step),
                       QImage::Format_RGB888);
  v.image = rectifier_ ? rectifier_->apply(decoded, &v.rectification) : decoded;
  if (v.image.constBits() == f.rgb)
    v.image = v.image.copy();  // not rectified: still GStreamer's buffer
  v.has_stamp = f.has_stamp;
  if (f.has_stamp)
    v.age_at_convert = 1e-9 * static_cast<double>(systemNs() - static_cast<std::int64_t>(f.stamp_ns));
  v.converted_ns = steadyNs();
  v.encoding = "h264";
  if (f.frames_damaged > 0 || f.frames_backwards > 0)
    v.encoding += QString(", dropped %1 damaged, %2 stamp backwards")
                      .arg(static_cast<qulonglong>(f.frames_damaged))
                      .arg(static_cast<qulonglong>(f.frames_backwards));
  bool signal = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_;
    bytes_ += static_cast<std::int64_t>(f.access_unit_bytes);
    v.frames = frames_;
    v.bytes = bytes_;
    pending_ = std::move(v);  // an older frame still waiting is dropped
    has_frame_ = true;
    signal = !signalled_;
    signalled_ = true;
  }
  if (signal)
    emit frameWaiting();
}

bool FeedMailbox::take(ViewFrame* out)
{
  std::lock_guard<std::mutex> lock(mutex_);
  signalled_ = false;
  if (!has_frame_)
    return false;
  *out = std::move(pending_);
  pending_ = ViewFrame();
  has_frame_ = false;
  frames_ = 0;
  bytes_ = 0;
  return true;
}

RtspFeed::RtspFeed(const QString& url, QObject* context, const FrameFn& on_frame, const StateFn& on_state,
                   std::shared_ptr<Rectifier> rectifier, const std::string& user, const std::string& password)
    : url_(displayUrl(url))
{
  // Deleted in its own (the widget) thread, whichever thread lets it go last.
  mailbox_.reset(new FeedMailbox(), [](FeedMailbox* m) { m->deleteLater(); });
  mailbox_->setRectifier(std::move(rectifier));
  FeedMailbox* box = mailbox_.get();
  QObject::connect(
      box, &FeedMailbox::frameWaiting, context,
      [box, on_frame]
      {
        ViewFrame f;
        if (!box->closed() && box->take(&f))
          on_frame(f);
      },
      Qt::QueuedConnection);
  QObject::connect(
      box, &FeedMailbox::stateChanged, context,
      [box, on_state](int s, const QString& why)
      {
        if (!box->closed())
          on_state(static_cast<FeedState>(s), why);
      },
      Qt::QueuedConnection);
  stream::ReceiverConfig c;
  c.url = url_.toStdString();  // never a URL's own credentials
  c.user = user;
  c.password = password;
  std::shared_ptr<FeedMailbox> m = mailbox_;
  receiver_.reset(new stream::StreamReceiver(
      c, [m](const stream::DecodedFrame& f) { m->put(f); },
      [m, password](stream::ReceiverState s, const std::string& why)
      {
        if (m->closed())
          return;
        // Messages may name the URL (never with userinfo), never the password.
        QString w = QString::fromStdString(why);
        if (!password.empty())
          w.replace(QString::fromStdString(password), "***");
        emit m->stateChanged(static_cast<int>(feedState(s)), w);
      }));
}

RtspFeed::~RtspFeed()
{
  mailbox_->close();
  mailbox_->disconnect();
  if (receiver_)
    retired().add(std::move(receiver_));
}

void RtspFeed::start()
{
  try
  {
    receiver_->start();
  }
  catch (const std::exception& e)
  {
    emit mailbox_->stateChanged(static_cast<int>(FeedState::kFailed), QString::fromUtf8(e.what()));
  }
}

void joinRetiredFeeds()
{
  retired().join();
}

QString displayUrl(const QString& url)
{
  return QString::fromStdString(stream::urlWithoutUserinfo(url.trimmed().toStdString()));
}

}  // namespace gui
}  // namespace servosila_engineer
