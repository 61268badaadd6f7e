#include "servosila_engineer/gui/camera_view.h"

#include <QCheckBox>
#include <QComboBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QMouseEvent>
#include <QPixmap>
#include <QVBoxLayout>

#include <chrono>

#include "servosila_engineer/common/clock.h"

namespace servosila_engineer
{
namespace gui
{
namespace
{
constexpr std::int64_t kNoVideoAfterNs = 2000000000;  // 2 s
constexpr std::int64_t kRateWindowNs = 2000000000;    // fps and bitrate over the last 2 s
}  // namespace

std::int64_t steadyNs()
{
  return monotonicNs();
}

CameraView::CameraView(int index, const QString& name, QWidget* parent) : QFrame(parent), index_(index)
{
  qRegisterMetaType<ViewFrame>();
  setFrameShape(QFrame::StyledPanel);
  setFocusPolicy(Qt::NoFocus);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(3, 3, 3, 3);
  layout->setSpacing(2);
  auto* header = new QHBoxLayout();
  title_ = new QLabel(QString("<b>%1</b> %2").arg(index + 1).arg(name), this);
  header->addWidget(title_);
  kind_ = new QComboBox(this);
  kind_->addItem(tr("topic"));
  kind_->addItem(tr("RTSP"));
  kind_->setFocusPolicy(Qt::NoFocus);  // a click opens it; the keys stay the window's
  header->addWidget(kind_);
  source_ = new QComboBox(this);
  source_->setEditable(true);
  source_->setInsertPolicy(QComboBox::NoInsert);
  source_->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
  source_->setMinimumContentsLength(12);
  // Only a deliberate click puts the cursor in the editor: never focus at start-up
  // or by Tab, so that W/S/A/D drive from the start.
  source_->setFocusPolicy(Qt::ClickFocus);
  source_->lineEdit()->setFocusPolicy(Qt::ClickFocus);
  header->addWidget(source_, 1);
  rectify_ = new QCheckBox(tr("rectified"), this);
  rectify_->setFocusPolicy(Qt::NoFocus);
  rectify_->setToolTip(tr("Show the picture rectified with the camera's calibration (its camera_info)"));
  header->addWidget(rectify_);
  layout->addLayout(header);
  picture_ = new QLabel(this);
  picture_->setMinimumSize(240, 150);
  picture_->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Ignored);
  picture_->setAlignment(Qt::AlignCenter);
  picture_->setStyleSheet("background: #202020; color: #e04040; font-size: 16pt;");
  layout->addWidget(picture_, 1);
  info_ = new QLabel(this);
  info_->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Preferred);
  layout->addWidget(info_);
  reset(QString());
}

void CameraView::reset(const QString& source_description)
{
  description_ = source_description;
  arrivals_.clear();
  last_frame_ns_ = -1;
  last_ = QImage();
  fps_ = kbps_ = 0.0;
  latency_ms_ = -1.0;
  state_ = FeedState::kIdle;
  why_.clear();
  last_error_.clear();
  last_error_ns_ = -1;
  rectification_.clear();
  updateState();
}

void CameraView::setFeedState(FeedState state, const QString& why)
{
  state_ = state;
  if (!why.isEmpty() || state == FeedState::kPlaying || state == FeedState::kConnecting)
    why_ = why;
  updateState();
}

void CameraView::showFrame(const ViewFrame& f)
{
  const std::int64_t now = steadyNs();
  if (!f.error.isEmpty() || f.image.isNull())
  {
    // Frames come but cannot be shown (an encoding the GUI does not know).
    last_error_ = tr("cannot show: %1").arg(f.error.isEmpty() ? tr("empty frame") : f.error);
    last_error_ns_ = now;
    last_frame_ns_ = -1;
    updateState();
    return;
  }
  arrivals_.push_back({now, std::max(1, f.frames), f.bytes});
  while (arrivals_.size() > 2 && now - arrivals_.front().t_ns > kRateWindowNs)
    arrivals_.pop_front();
  if (arrivals_.size() >= 2)
  {
    // Inter-arrival estimate: what came after the oldest arrival, over the span.
    const double span = 1e-9 * static_cast<double>(arrivals_.back().t_ns - arrivals_.front().t_ns);
    std::int64_t frames = 0, bytes = 0;
    for (std::size_t i = 1; i < arrivals_.size(); ++i)
    {
      frames += arrivals_[i].frames;
      bytes += arrivals_[i].bytes;
    }
    if (span > 0.0)
    {
      fps_ = static_cast<double>(frames) / span;
      kbps_ = 8e-3 * static_cast<double>(bytes) / span;
    }
  }
  latency_ms_ = f.has_stamp ? 1e3 * (f.age_at_convert + 1e-9 * static_cast<double>(now - f.converted_ns)) : -1.0;
  last_frame_ns_ = now;
  last_ = f.image;
  encoding_ = f.encoding;
  rectification_ = f.rectification;
  showPicture();
  updateState();
}

void CameraView::showPicture()
{
  if (last_.isNull() || picture_->width() < 2 || picture_->height() < 2)
    return;
  picture_->setPixmap(QPixmap::fromImage(last_.scaled(picture_->size(), Qt::KeepAspectRatio, Qt::FastTransformation)));
}

void CameraView::setStatus(const QString& s)
{
  status_ = s;
}

void CameraView::updateState()
{
  const std::int64_t now = steadyNs();
  const bool fresh = last_frame_ns_ >= 0 && now - last_frame_ns_ <= kNoVideoAfterNs;
  if (fresh)
  {
    setStatus(QString());
    QString figures = QString::asprintf("%.1f fps, ", fps_);
    figures += latency_ms_ >= 0.0 ? QString::asprintf("latency %.0f ms", latency_ms_) : tr("latency n/a (no stamp)");
    figures += QString::asprintf(", %.0f kbit/s", kbps_);
    if (!encoding_.isEmpty())
      figures += ", " + encoding_;
    if (!rectification_.isEmpty())
      figures += ", " + rectification_;
    info_->setText(figures);
    info_->setToolTip(figures);
    return;
  }
  QString status;
  const bool failing = last_error_ns_ >= 0 && now - last_error_ns_ <= kNoVideoAfterNs;
  switch (failing ? FeedState::kFailed : state_)
  {
    case FeedState::kConnecting:
      status = tr("connecting");
      break;
    case FeedState::kReconnecting:
      status = tr("reconnecting");
      break;
    case FeedState::kFailed:
      status = failing ? last_error_ : tr("cannot play");
      break;
    default:
      status = tr("no video");
  }
  setStatus(status);
  picture_->setPixmap(QPixmap());
  picture_->setText(status);
  last_ = QImage();
  fps_ = kbps_ = 0.0;
  arrivals_.clear();
  QString info = last_frame_ns_ < 0
                     ? tr("no frame yet from %1").arg(description_)
                     : tr("no frame for %1 s").arg(1e-9 * static_cast<double>(now - last_frame_ns_), 0, 'f', 1);
  if (!why_.isEmpty())
    info += " (" + why_ + ")";
  info_->setText(info);
  info_->setToolTip(info);
}

void CameraView::mousePressEvent(QMouseEvent* e)
{
  if (e->button() == Qt::LeftButton)
  {
    emit clicked(index_);
    e->accept();
    return;
  }
  QFrame::mousePressEvent(e);
}

void CameraView::resizeEvent(QResizeEvent* e)
{
  QFrame::resizeEvent(e);
  showPicture();
}

}  // namespace gui
}  // namespace servosila_engineer
