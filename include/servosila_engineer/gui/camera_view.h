// One camera's view in the operator's window: the picture, a header to choose its
// source (a sensor_msgs/Image topic or an RTSP URL) and whether it is shown rectified
// (the "rectified" box), and a line with the frame rate, the latency (capture stamp to
// shown), the bitrate and the rectification ("rectified", or why not: "uncalibrated:
// not rectified", "no camera_info yet"), or why there is no picture ("no video",
// "connecting", "reconnecting"). ROS-free: frames arrive already converted (ViewFrame),
// and rectified (rectifier.h), from RosLink's thread or from GStreamer's (RtspFeed).
#pragma once

#include <QFrame>
#include <QImage>
#include <QMetaType>
#include <QString>

#include <cstdint>
#include <deque>

class QCheckBox;
class QComboBox;
class QLabel;

namespace servosila_engineer
{
namespace gui
{
/// Nanoseconds of std::chrono::steady_clock (the same clock in every thread).
std::int64_t steadyNs();

/// A frame converted for display, with what the view needs for its figures.
struct ViewFrame
{
  QImage image;                   ///< RGB; null if error
  bool has_stamp = false;         ///< false: no capture stamp, no latency
  double age_at_convert = 0.0;    ///< s from the capture stamp to converted
  std::int64_t converted_ns = 0;  ///< steadyNs() when converted
  int frames = 1;                 ///< frames received since the last one delivered (this one included)
  std::int64_t bytes = 0;         ///< their bytes: compressed (RTSP) or messages (topics)
  QString encoding, error;
  QString topic;  ///< the topic it came from ("" over RTSP): a frame of a topic the view left is not shown
  /// "" if the view's toggle was off, else "rectified ..." or why not (Rectifier::apply)
  QString rectification;
};

/// What feeds a view.
struct CameraSource
{
  enum class Kind
  {
    kTopic,
    kRtsp
  };
  Kind kind = Kind::kTopic;
  QString topic;  ///< sensor_msgs/Image topic
  QString url;    ///< rtsp://host:8554/mount
  bool operator==(const CameraSource& o) const { return kind == o.kind && topic == o.topic && url == o.url; }
};

/// The state of a view's feed (for RTSP, the receiver's).
enum class FeedState
{
  kIdle,  ///< a topic, or not started
  kConnecting,
  kPlaying,
  kReconnecting,
  kFailed  ///< cannot play at all (e.g. a GStreamer element missing, a bad URL)
};

class CameraView : public QFrame
{
  Q_OBJECT
public:
  CameraView(int index, const QString& name, QWidget* parent = nullptr);

  int index() const { return index_; }
  QLabel* pictureLabel() const { return picture_; }
  QLabel* infoLabel() const { return info_; }
  QComboBox* kindBox() const { return kind_; }
  QComboBox* sourceEdit() const { return source_; }
  /// The "rectified" toggle (the window keeps it in QSettings).
  QCheckBox* rectifyBox() const { return rectify_; }
  /// The last frame's rectification ("" if not asked; ViewFrame::rectification).
  QString rectification() const { return rectification_; }
  /// The frame shown, at its own size (null while none is).
  QImage shownImage() const { return last_; }
  /// "" while a picture is shown, else what the picture area says ("no video",
  /// "connecting", "reconnecting", "cannot show ...").
  QString statusText() const { return status_; }
  double fps() const { return fps_; }
  double kbps() const { return kbps_; }
  /// Capture stamp to shown, of the last frame; < 0 if unknown.
  double latencyMs() const { return latency_ms_; }
  FeedState feedState() const { return state_; }

  /// Forgets the figures and the picture (a new source).
  void reset(const QString& source_description);
  void showFrame(const ViewFrame& frame);
  void setFeedState(FeedState state, const QString& why);
  /// "no video" once the last frame is older than 2 s (called periodically).
  void updateState();

signals:
  void clicked(int index);

protected:
  void mousePressEvent(QMouseEvent* e) override;
  void resizeEvent(QResizeEvent* e) override;

private:
  void showPicture();
  void setStatus(const QString& s);

  struct Arrival
  {
    std::int64_t t_ns;
    int frames;
    std::int64_t bytes;
  };
  int index_;
  QLabel *title_ = nullptr, *picture_ = nullptr, *info_ = nullptr;
  QComboBox *kind_ = nullptr, *source_ = nullptr;
  QCheckBox* rectify_ = nullptr;
  QString description_, status_, why_, encoding_, last_error_, rectification_;
  QImage last_;
  std::deque<Arrival> arrivals_;
  std::int64_t last_frame_ns_ = -1, last_error_ns_ = -1;
  double fps_ = 0.0, kbps_ = 0.0, latency_ms_ = -1.0;
  FeedState state_ = FeedState::kIdle;
};

}  // namespace gui
}  // namespace servosila_engineer

Q_DECLARE_METATYPE(servosila_engineer::gui::ViewFrame)
