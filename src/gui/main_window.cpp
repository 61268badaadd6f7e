#include "servosila_engineer/gui/main_window.h"

#include <QApplication>
#include <QCheckBox>
#include <QCloseEvent>
#include <QComboBox>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QMouseEvent>
#include <QProgressBar>
#include <QPushButton>
#include <QSettings>
#include <QSlider>
#include <QTableWidget>
#include <QTimer>
#include <QUrl>
#include <QVBoxLayout>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "servosila_engineer/gui/frame_image.h"
#include "servosila_engineer/gui/gamepad_feed.h"
#include "servosila_engineer/gui/joystick_widget.h"
#include "servosila_engineer/gui/rtsp_feed.h"
#include "servosila_engineer/stream/auth_file.h"

namespace servosila_engineer
{
namespace gui
{
namespace
{
constexpr double kLinearStep = 0.05, kAngularStep = 0.05;  // slider units

const char* const kCameraTopics[] = {"/front_zoom/image_raw", "/stereo/left/image_raw", "/stereo/right/image_raw",
                                     "/rear/image_raw", "/grasp/image_raw"};
const char* const kCameraNames[kCameraViews] = {"front_zoom", "stereo/left", "stereo/right", "rear"};
constexpr int kRtspPort = 8554;

// A widget that takes text: a line edit, or an editable combo box (whose line edit
// hands its focus to the combo box).
bool takesText(const QWidget* w)
{
  if (qobject_cast<const QLineEdit*>(w))
    return true;
  const auto* combo = qobject_cast<const QComboBox*>(w);
  return combo && combo->isEditable();
}

// The arm's hold keys: the upper key of each pair moves the joint's angle up (+),
// the lower one down; Q/E turn the waist left (+) / right.
struct ArmKey
{
  int key;
  int joint;  // teleop::Joint, or -1 for the gripper
  int direction;
};
constexpr ArmKey kArmKeys[] = {
    {Qt::Key_Q, 0, 1},  {Qt::Key_E, 0, -1},   // waist
    {Qt::Key_R, 1, 1},  {Qt::Key_F, 1, -1},   // shoulder
    {Qt::Key_T, 2, 1},  {Qt::Key_G, 2, -1},   // elbow
    {Qt::Key_Y, 3, 1},  {Qt::Key_H, 3, -1},   // neck
    {Qt::Key_U, 4, 1},  {Qt::Key_J, 4, -1},   // flippers
    {Qt::Key_O, -1, 1}, {Qt::Key_P, -1, -1},  // gripper open / close
};
struct DriveKeyMap
{
  int key;
  DriveKey drive;
};
constexpr DriveKeyMap kDriveKeys[] = {
    {Qt::Key_W, DriveKey::kForward},     {Qt::Key_Up, DriveKey::kForward},  {Qt::Key_S, DriveKey::kBackward},
    {Qt::Key_Down, DriveKey::kBackward}, {Qt::Key_A, DriveKey::kLeft},      {Qt::Key_Left, DriveKey::kLeft},
    {Qt::Key_D, DriveKey::kRight},       {Qt::Key_Right, DriveKey::kRight},
};
// How long a key's release waits for a press that would make it an auto-repeat.
constexpr int kReleaseSettleMs = 30;
const char* const kJointKeys[teleop::kNumJoints][2] = {{"E", "Q"}, {"F", "R"}, {"G", "T"}, {"H", "Y"}, {"J", "U"}};
constexpr double kArmSpeedStep = 0.05;  // rad/s per slider unit

QString settingsKey(int view, const char* key)
{
  return QString("cameras/%1/%2").arg(view + 1).arg(key);
}

}  // namespace

QString defaultCameraTopic(int view)
{
  return kCameraTopics[view];
}

QString defaultRtspUrl(int view, const QString& host)
{
  return QString("rtsp://%1:%2/%3").arg(host).arg(kRtspPort).arg(kCameraNames[view]);
}

QString rosMasterHost()
{
  const char* uri = std::getenv("ROS_MASTER_URI");
  const QString host = uri ? QUrl(QString::fromUtf8(uri)).host() : QString();
  return host.isEmpty() ? QString("localhost") : host;
}

QString cameraInfoTopic(const CameraSource& source)
{
  if (source.kind == CameraSource::Kind::kTopic)
  {
    const QString t = source.topic.trimmed();
    if (t.isEmpty())
      return QString();
    return t.left(t.lastIndexOf('/') + 1) + "camera_info";
  }
  QString mount = QUrl(source.url.trimmed()).path();
  while (mount.startsWith('/'))
    mount.remove(0, 1);
  while (mount.endsWith('/'))
    mount.chop(1);
  if (mount.isEmpty())
    return QString();
  if (mount == "stereo_left" || mount == "stereo_right")
    mount.replace('_', '/');
  return "/" + mount + "/camera_info";
}

namespace
{
/// Packed RGB (width * height * 3 bytes) as a QImage of its own.
QImage rgbImage(const std::vector<std::uint8_t>& rgb, int width, int height)
{
  QImage img(width, height, QImage::Format_RGB888);
  for (int y = 0; y < height; ++y)
    std::copy_n(rgb.data() + static_cast<std::size_t>(y) * width * 3, static_cast<std::size_t>(width) * 3,
                img.scanLine(y));
  return img;
}
}  // namespace

QImage imageFromFrame(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                      const std::string& encoding, bool big_endian, QString* error)
{
  std::vector<std::uint8_t> rgb;
  const std::string e = frameToRgb(data, size, width, height, step, encoding, big_endian, &rgb);
  if (!e.empty())
  {
    if (error)
      *error = QString::fromStdString(e);
    return QImage();
  }
  if (error)
    error->clear();
  return rgbImage(rgb, width, height);
}

QImage imageFromFrame(const ImageFrame& frame, FrameConverter* converter, QString* error)
{
  std::vector<std::uint8_t> rgb;
  const std::string e = converter->convert(frame, &rgb);
  if (!e.empty())
  {
    if (error)
      *error = QString("%1 (%2 frames refused)")
                   .arg(QString::fromStdString(e))
                   .arg(static_cast<qulonglong>(converter->refused()));
    return QImage();
  }
  if (error)
    error->clear();
  // (convert checked the sizes: at most kMaxImageSide, so the ints are exact.)
  return rgbImage(rgb, static_cast<int>(frame.width), static_cast<int>(frame.height));
}

MainWindow::MainWindow(QWidget* parent, const QString& rtsp_host, const stream::Credentials& rtsp_credentials)
    : QMainWindow(parent),
      rtsp_host_(rtsp_host.isEmpty() ? rosMasterHost() : rtsp_host),
      rtsp_user_(rtsp_credentials.user),
      rtsp_password_(rtsp_credentials.password)
{
  qRegisterMetaType<MotorRow>();
  qRegisterMetaType<QVector<MotorRow>>();
  clock_.start();
  qRegisterMetaType<QVector<double>>();
  drive_.reset(new DriveInput([this](const Velocity& v) { publish(v); }));
  arm_.reset(new ArmInput([this](const JointVelocities& v) { publishJoints(v); },
                          [this](int d) { emit gripperCommanded(d); }));
  estop_station_.reset(new EStopStation([this] { emit eStopRequested(); },
                                        [this](std::uint64_t generation) { emit releaseRequested(generation); }));
  const teleop::ArmConfig arm_defaults = teleop::defaultArmConfig();
  for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
    joint_ranges_[i] = {teleop::radLo(arm_defaults.joints[i].range), teleop::radHi(arm_defaults.joints[i].range)};
  setWindowTitle(tr("Servosila Engineer teleop"));

  auto* central = new QWidget(this);
  auto* columns = new QHBoxLayout(central);

  auto* driving = buildDrivePanel(central);
  auto* left = new QVBoxLayout();
  left->addWidget(driving, 3);
  left->addWidget(buildArmPanel(central), 2);
  columns->addLayout(left, 0);

  columns->addLayout(buildCamerasAndRobot(central), 1);
  setCentralWidget(central);

  // Settings: limits, camera sources and geometry survive a restart.
  QSettings s;
  linear_->setValue(static_cast<int>(std::lround(s.value("limits/linear", 0.5).toDouble() / kLinearStep)));
  angular_->setValue(static_cast<int>(std::lround(s.value("limits/angular", 1.0).toDouble() / kAngularStep)));
  setUpCameraViews(s);
  if (s.contains("window/geometry"))
    restoreGeometry(s.value("window/geometry").toByteArray());
  else
    resize(1280, 900);

  connectControls();
  // Keys reach the window whichever child has the focus, and the window itself takes
  // the focus (not an editor), so that the keys drive from the start.
  qApp->installEventFilter(this);
  setFocusPolicy(Qt::StrongFocus);
  setFocus(Qt::OtherFocusReason);
  updateEstop();
  link_->setText(tr("link: unknown (no diagnostics from the bridge yet)"));
  link_->setStyleSheet("background: #808080; color: white; padding: 4px;");
  commanded_->setText(QString::asprintf("commanded: %+.2f m/s, %+.2f rad/s", 0.0, 0.0));
}

QGroupBox* MainWindow::buildDrivePanel(QWidget* parent)
{
  auto* driving = new QGroupBox(tr("Drive (W/S/A/D or arrows; Space stops; Esc: e-stop)"), parent);
  auto* dl = new QVBoxLayout(driving);
  joystick_ = new JoystickWidget(driving);
  dl->addWidget(joystick_, 1);
  auto* limits = new QGridLayout();
  linear_ = new QSlider(Qt::Horizontal, driving);
  linear_->setRange(0, 40);
  angular_ = new QSlider(Qt::Horizontal, driving);
  angular_->setRange(0, 60);
  linear_value_ = new QLabel(driving);
  angular_value_ = new QLabel(driving);
  limits->addWidget(new QLabel(tr("max linear"), driving), 0, 0);
  limits->addWidget(linear_, 0, 1);
  limits->addWidget(linear_value_, 0, 2);
  limits->addWidget(new QLabel(tr("max angular"), driving), 1, 0);
  limits->addWidget(angular_, 1, 1);
  limits->addWidget(angular_value_, 1, 2);
  dl->addLayout(limits);
  commanded_ = new QLabel(driving);
  dl->addWidget(commanded_);
  // The E-STOP only ever engages; the re-arm beside it is small, blue and apart, so
  // that a stab at the big button does not land on it. Neither takes the keyboard
  // (Space would click it).
  auto* estop_row = new QHBoxLayout();
  estop_row->setSpacing(24);
  estop_ = new QPushButton(driving);
  estop_->setMinimumHeight(80);
  estop_->setFocusPolicy(Qt::NoFocus);
  estop_->setToolTip(tr("E-STOP (Esc): true on the bridge's e_stop, for every source. It never releases."));
  estop_row->addWidget(estop_, 3);
  rearm_ = new QPushButton(tr("Re-arm (release e-stop)"), driving);
  rearm_->setFocusPolicy(Qt::NoFocus);
  rearm_->setMinimumHeight(36);
  rearm_->setToolTip(
      tr("Calls the bridge's ~release. Nothing moves after it until a new command. Refused within 1 s of this "
         "window's E-STOP."));
  rearm_->setStyleSheet(
      "QPushButton { background: #2060c0; color: white; font-weight: bold; padding: 4px 8px; }"
      "QPushButton:disabled { background: #c8c8c8; color: #707070; }");
  estop_row->addWidget(rearm_, 1, Qt::AlignBottom);
  dl->addLayout(estop_row);
  estop_status_ = new QLabel(driving);
  estop_status_->setWordWrap(true);
  estop_status_->setStyleSheet("color: #d01010; font-weight: bold;");
  dl->addWidget(estop_status_);
  source_ = new QLabel(tr("active source: unknown"), driving);
  source_->setToolTip(
      tr("The command source the bridge obeys (its active_source): the highest priority one that "
         "published within its timeout"));
  dl->addWidget(source_);
  return driving;
}

QVBoxLayout* MainWindow::buildCamerasAndRobot(QWidget* parent)
{
  auto* right = new QVBoxLayout();
  auto* cameras = new QGroupBox(tr("Cameras (a click or 1-4 enlarges a view; again: all four)"), parent);
  auto* grid = new QGridLayout(cameras);
  grid->setContentsMargins(4, 4, 4, 4);
  grid->setSpacing(4);
  for (int i = 0; i < kCameraViews; ++i)
  {
    views_[i] = new CameraView(i, kCameraNames[i], cameras);
    grid->addWidget(views_[i], i / 2, i % 2);
  }
  right->addWidget(cameras, 3);
  auto* robot = new QGroupBox(tr("Robot"), parent);
  auto* rl = new QVBoxLayout(robot);
  link_ = new QLabel(robot);
  link_->setMinimumHeight(28);
  rl->addWidget(link_);
  motors_ = new QTableWidget(0, 9, robot);
  motors_->setHorizontalHeaderLabels({tr("id"), tr("name"), tr("state"), tr("mode"), tr("position"), tr("speed"),
                                      tr("amps"), tr("faults"), tr("angle / speed")});
  motors_->verticalHeader()->setVisible(false);
  motors_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  motors_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  motors_->horizontalHeader()->setSectionResizeMode(1, QHeaderView::ResizeToContents);
  motors_->verticalHeader()->setDefaultSectionSize(22);
  motors_->setMinimumHeight(180);
  rl->addWidget(motors_);
  right->addWidget(robot, 1);
  return right;
}

void MainWindow::setUpCameraViews(const QSettings& s)
{
  for (int i = 0; i < kCameraViews; ++i)
  {
    setUpRectification(i, s);
    CameraSource src;
    // The single camera view of earlier versions kept its topic in topics/image.
    const QVariant old_topic = i == 0 ? s.value("topics/image") : QVariant();
    src.topic = s.value(settingsKey(i, "topic"), old_topic.isValid() ? old_topic : defaultCameraTopic(i)).toString();
    src.url = s.value(settingsKey(i, "url"), defaultRtspUrl(i, rtsp_host_)).toString();
    src.kind = s.value(settingsKey(i, "source"), "topic").toString() == "rtsp" ? CameraSource::Kind::kRtsp
                                                                               : CameraSource::Kind::kTopic;
    // Settings of an earlier version may hold a URL with its password: stored again without.
    applySource(i, src, displayUrl(src.url) != src.url.trimmed());
    CameraView* v = views_[i];
    connect(v, &CameraView::clicked, this,
            [this](int view)
            {
              toggleEnlarged(view);
              takeKeyboard();
            });
    connect(v->kindBox(), QOverload<int>::of(&QComboBox::currentIndexChanged), this,
            [this, i](int kind)
            {
              if (filling_)
                return;
              CameraSource src = sources_[i];
              src.kind = kind == 1 ? CameraSource::Kind::kRtsp : CameraSource::Kind::kTopic;
              applySource(i, src, true);
              takeKeyboard();
            });
    QLineEdit* edit = v->sourceEdit()->lineEdit();
    connect(edit, &QLineEdit::editingFinished, this, [this, i] { commitSourceEditor(i); });
    // Enter, or a pick from the list: the source is taken and the keys drive again.
    connect(edit, &QLineEdit::returnPressed, this,
            [this, i]
            {
              commitSourceEditor(i);
              takeKeyboard();
            });
    connect(v->sourceEdit(), QOverload<int>::of(&QComboBox::activated), this,
            [this, i](int)
            {
              commitSourceEditor(i);
              takeKeyboard();
            });
  }
}

void MainWindow::setUpRectification(int view, const QSettings& s)
{
  rectifiers_[view] = std::make_shared<Rectifier>();
  const bool on = s.value(settingsKey(view, "rectified"), false).toBool();
  rectifiers_[view]->setEnabled(on);
  QCheckBox* box = views_[view]->rectifyBox();
  box->setChecked(on);
  connect(box, &QCheckBox::toggled, this,
          [this, view](bool checked)
          {
            setRectified(view, checked);
            takeKeyboard();
          });
}

void MainWindow::setRectified(int view, bool on)
{
  if (view < 0 || view >= kCameraViews)
    return;
  rectifiers_[view]->setEnabled(on);
  if (views_[view]->rectifyBox()->isChecked() != on)
    views_[view]->rectifyBox()->setChecked(on);  // (toggled comes back here: no change then)
  QSettings().setValue(settingsKey(view, "rectified"), on);
  updateCameraInfoTopic(view);
}

QString MainWindow::cameraInfoTopic(int view) const
{
  return rectifiers_[view]->enabled() ? servosila_engineer::gui::cameraInfoTopic(sources_[view]) : QString();
}

void MainWindow::updateCameraInfoTopic(int view)
{
  const QString topic = cameraInfoTopic(view);
  if (topic == info_topics_[view])
    return;
  info_topics_[view] = topic;
  emit cameraInfoTopicChanged(view, topic);
}

void MainWindow::connectControls()
{
  const auto limits_changed = [this]
  {
    drive_->setLimits(linear_->value() * kLinearStep, angular_->value() * kAngularStep);
    linear_value_->setText(QString::asprintf("%.2f m/s", drive_->maxLinear()));
    angular_value_->setText(QString::asprintf("%.2f rad/s", drive_->maxAngular()));
    if (pad_)
      pad_->setDriveLimits(drive_->maxLinear(), drive_->maxAngular());
  };
  connect(linear_, &QSlider::valueChanged, this, limits_changed);
  connect(angular_, &QSlider::valueChanged, this, limits_changed);
  limits_changed();
  connect(joystick_, &JoystickWidget::moved, this,
          [this](double x, double y, bool held) { drive_->setJoystick(x, y, held, now()); });
  // On the press, not the click: the e-stop engages at once, even if the pointer
  // slips off before the release.
  connect(estop_, &QPushButton::pressed, this, &MainWindow::engageEStop);
  connect(rearm_, &QPushButton::clicked, this, &MainWindow::onRearmClicked);
  connect(&tick_, &QTimer::timeout, this, &MainWindow::tick);
  tick_.start(20);
  // The application inactive (alt-tab to another program): a release would go there.
  connect(qApp, &QGuiApplication::applicationStateChanged, this,
          [this](Qt::ApplicationState state)
          {
            if (state != Qt::ApplicationActive)
              keyboardLost();
          });
  connect(qApp, &QApplication::focusChanged, this,
          [this](QWidget*, QWidget* now)
          {
            if (takesText(now) && isAncestorOf(now))
              releaseHeldKeys();
          });
  connect(&video_timer_, &QTimer::timeout, this,
          [this]
          {
            for (CameraView* v : views_)
              v->updateState();
            // The bridge's diagnostics stopped (not: the bridge says DOWN, which it
            // keeps saying, with its reason, as long as it is so).
            if (last_link_wall_ >= 0.0 && now() - last_link_wall_ > 3.0)
              setLinkLabel(false, tr("no diagnostics from the bridge for 3 s"));
          });
  video_timer_.start(200);
}

MainWindow::~MainWindow()
{
  // No focus or state change of the application reaches a window being destroyed.
  disconnect(qApp, nullptr, this, nullptr);
  qApp->removeEventFilter(this);
  for (auto& f : feeds_)
    f.reset();
  joinRetiredFeeds();
}

QString MainWindow::imageTopic(int view) const
{
  return sources_[view].kind == CameraSource::Kind::kTopic ? sources_[view].topic.trimmed() : QString();
}

void MainWindow::setCameraSource(int view, const CameraSource& source)
{
  applySource(view, source, true);
}

QString MainWindow::setRtspAuthFile(const QString& path)
{
  try
  {
    const stream::Credentials c = stream::clientCredentials(path.toStdString());
    rtsp_user_ = c.user;
    rtsp_password_ = c.password;
  }
  catch (const std::runtime_error& e)
  {
    return QString::fromStdString(e.what());
  }
  for (int i = 0; i < kCameraViews; ++i)
  {
    if (sources_[i].kind != CameraSource::Kind::kRtsp)
      continue;
    feeds_[i].reset();  // reconnects with the credentials
    applySource(i, sources_[i], false);
  }
  return QString();
}

void MainWindow::applySource(int view, const CameraSource& requested, bool save)
{
  // Credentials never live in a URL here: not in QSettings, not on the screen, not in a
  // message (they come from the auth file, setRtspAuthFile).
  CameraSource source = requested;
  source.url = displayUrl(requested.url);
  const bool had_userinfo = source.url != requested.url.trimmed();
  if (had_userinfo)
  {
    save = true;
    std::fprintf(stderr,
                 "teleop_gui: view %d: credentials removed from the RTSP URL %s: give them in the auth file "
                 "(teleop_gui's ~auth_file, a user:password line, chmod 600)\n",
                 view + 1, source.url.toUtf8().constData());
  }
  const bool rtsp = source.kind == CameraSource::Kind::kRtsp;
  const bool same = sources_[view] == source && (!rtsp || feeds_[view]);
  const QString old_topic = imageTopic(view);
  sources_[view] = source;
  if (save)
  {
    QSettings s;
    s.setValue(settingsKey(view, "source"), rtsp ? "rtsp" : "topic");
    s.setValue(settingsKey(view, "topic"), source.topic);
    s.setValue(settingsKey(view, "url"), source.url);
  }
  fillSourceEditor(view);
  if (same)
    return;
  CameraView* v = views_[view];
  feeds_[view].reset();  // an RTSP receiver stops in the background (rtsp_feed.h)
  v->reset(rtsp ? displayUrl(source.url) : source.topic);
  if (rtsp)
  {
    feeds_[view].reset(new RtspFeed(
        source.url, v, [v](const ViewFrame& f) { v->showFrame(f); },
        [v](FeedState st, const QString& why) { v->setFeedState(st, why); }, rectifiers_[view], rtsp_user_,
        rtsp_password_));
    v->setFeedState(
        FeedState::kConnecting,
        had_userinfo ? tr("credentials removed from the URL: they belong in the auth file (~auth_file)") : QString());
    feeds_[view]->start();
  }
  if (imageTopic(view) != old_topic)
    emit imageTopicChanged(view, imageTopic(view));
  updateCameraInfoTopic(view);
}

void MainWindow::fillSourceEditor(int view)
{
  CameraView* v = views_[view];
  const CameraSource& src = sources_[view];
  const bool rtsp = src.kind == CameraSource::Kind::kRtsp;
  filling_ = true;
  v->kindBox()->setCurrentIndex(rtsp ? 1 : 0);
  QComboBox* edit = v->sourceEdit();
  edit->clear();
  if (rtsp)
    for (int i = 0; i < kCameraViews; ++i)
      edit->addItem(defaultRtspUrl(i, rtsp_host_));
  else
    for (const char* t : kCameraTopics)
      edit->addItem(t);
  edit->setCurrentText(rtsp ? src.url : src.topic);
  edit->lineEdit()->setCursorPosition(0);  // the start of a long URL shows
  edit->setToolTip(rtsp ? tr("RTSP URL (over the wireless link), e.g. %1").arg(defaultRtspUrl(view, rtsp_host_))
                        : tr("sensor_msgs/Image topic (same machine or wired)"));
  filling_ = false;
}

void MainWindow::commitSourceEditor(int view)
{
  if (filling_)
    return;
  CameraSource src = sources_[view];
  const QString text = views_[view]->sourceEdit()->currentText().trimmed();
  QString& field = src.kind == CameraSource::Kind::kRtsp ? src.url : src.topic;
  if (text == field)
    return;
  field = text;
  applySource(view, src, true);
}

void MainWindow::toggleEnlarged(int view)
{
  if (view < 0 || view >= kCameraViews)
    return;
  enlarged_ = enlarged_ == view ? -1 : view;
  for (int i = 0; i < kCameraViews; ++i)
    views_[i]->setVisible(enlarged_ < 0 || enlarged_ == i);
}

void MainWindow::takeKeyboard()
{
  QWidget* f = QApplication::focusWidget();
  if (!f || f == this || isAncestorOf(f))
    setFocus(Qt::OtherFocusReason);
}

void MainWindow::showEvent(QShowEvent* event)
{
  QMainWindow::showEvent(event);
  // No click needed before the keys drive: the window asks to be the active one
  // and keeps the keyboard for itself, whatever child would take it first.
  activateWindow();
  takeKeyboard();
  QTimer::singleShot(0, this,
                     [this]
                     {
                       if (takesText(QApplication::focusWidget()) || !QApplication::focusWidget())
                         setFocus(Qt::OtherFocusReason);
                     });
}

double MainWindow::now() const
{
  return static_cast<double>(clock_.nsecsElapsed()) * 1e-9;
}

void MainWindow::publish(const Velocity& v)
{
  commanded_->setText(QString::asprintf("commanded: %+.2f m/s, %+.2f rad/s", v.linear, v.angular));
  emit velocityCommanded(v.linear, v.angular);
}

void MainWindow::showBridgeEStop(bool engaged)
{
  estop_station_->bridgeState(engaged);
  estop_hint_.clear();
  syncLatch();
  updateEstop();
}

void MainWindow::showReleaseResult(quint64 generation, bool ok, const QString& message)
{
  estop_station_->releaseDone(generation, ok, message.toStdString());
  estop_hint_.clear();
  syncLatch();
  updateEstop();
}

void MainWindow::showActiveSource(const QString& source)
{
  source_->setText(tr("active source: %1").arg(source));
}

void MainWindow::engageEStop()
{
  // In every state (also latched, or while a release is on its way): the zeros first
  // (this GUI's own commands), then the bridge's e-stop for all. It never releases.
  drive_->emergencyStop(now());
  arm_->emergencyStop(now());
  if (pad_)
    pad_->requireNewDeadmanPress();
  estop_station_->engage(now());
  estop_hint_.clear();
  updateEstop();
}

void MainWindow::onRearmClicked()
{
  // Only while latched, one release at a time (the button is disabled otherwise), and
  // refused within a second of this station's engage: E-STOP then a reflex click
  // here does not undo it.
  if (!estop_station_->canRequestRelease())
    return;
  estop_hint_ =
      estop_station_->requestRelease(now()) ? QString() : tr("just engaged: re-arm again in a moment to release");
  updateEstop();
}

void MainWindow::syncLatch()
{
  const bool latched = estop_station_->latched();
  if (latched && !drive_->emergencyStopped())
  {
    // Engaged at the bridge by another source: this GUI's controls let go too, so
    // that a release finds nothing held.
    drive_->emergencyStop(now());
    arm_->emergencyStop(now());
    if (pad_)
      pad_->requireNewDeadmanPress();
  }
  else if (!latched && drive_->emergencyStopped())
  {
    // Released: nothing is sent, and only a new press moves: the keys, the arm panel,
    // and the pad (its dead-man let go and pressed again, its sticks centred).
    drive_->rearm();
    arm_->rearm();
    if (pad_)
      pad_->requireNewDeadmanPress();
    forgetPendingReleases();
  }
}

void MainWindow::tick()
{
  const double t = now();
  drive_->tick(t);
  arm_->tick(t);
  const EStopStation::State before = estop_station_->state();
  estop_station_->tick(t);
  if (estop_station_->state() != before)
  {
    estop_hint_.clear();
    updateEstop();
  }
  // By this thread's clock: if the window freezes, the heartbeat stops with it.
  if (heartbeat_period_ > 0.0 && t - last_heartbeat_ >= heartbeat_period_ - 1e-9)
  {
    last_heartbeat_ = t;
    emit heartbeat();
  }
}

void MainWindow::updateEstop()
{
  const char* const latched_style = "background: #ffd000; color: black; font-size: 16pt; font-weight: bold;";
  QString text, style = latched_style, status;
  const EStopStation& st = *estop_station_;
  switch (st.state())
  {
    case EStopStation::State::kReady:
      text = tr("E-STOP");
      style = "background: #d01010; color: white; font-size: 22pt; font-weight: bold;";
      break;
    case EStopStation::State::kEngaging:
      text = tr("E-STOP LATCHED\nwaiting for the bridge");
      break;
    case EStopStation::State::kNotConfirmed:
      text = tr("E-STOP NOT CONFIRMED");
      style = "background: #ffd000; color: #d01010; font-size: 16pt; font-weight: bold;";
      status = tr("the bridge has not confirmed the e-stop: the robot may still move (re-sending)");
      break;
    case EStopStation::State::kLatched:
      text = st.engagedHere() ? tr("E-STOP LATCHED") : tr("E-STOP LATCHED\n(at the bridge, by another source)");
      break;
    case EStopStation::State::kReleasing:
      text = tr("E-STOP LATCHED\nreleasing...");
      break;
  }
  if (!st.error().empty())
    status = tr("release failed: %1").arg(QString::fromStdString(st.error()));
  if (text + style != estop_shown_)
  {
    estop_shown_ = text + style;
    estop_->setText(text);
    estop_->setStyleSheet(style);
  }
  if (status.isEmpty())
    status = estop_hint_;
  if (status != estop_status_->text())
    estop_status_->setText(status);
  rearm_->setEnabled(st.canRequestRelease());
  joystick_->setEnabled(!drive_->emergencyStopped());
  for (auto& pair : joint_buttons_)
    for (QPushButton* b : pair)
      b->setEnabled(!arm_->emergencyStopped());
  grip_open_->setEnabled(!arm_->emergencyStopped());
  grip_close_->setEnabled(!arm_->emergencyStopped());
}

bool MainWindow::handleKey(QKeyEvent* e, bool down)
{
  const int key = e->key();
  if (key == Qt::Key_Escape)
  {
    if (down && !e->isAutoRepeat())
      engageEStop();
    return true;
  }
  const bool typing = takesText(QApplication::focusWidget());
  if (!down && isHoldKey(key))
  {
    // A held key's release lets go even while typing (the click into the editor
    // came while it was held); the editor still gets it.
    if (!e->isAutoRepeat())
      holdKeyReleased(key);
    return !typing;
  }
  // While typing a topic or a URL, letters, digits and arrows are text.
  if (typing)
    return false;
  if (isHoldKey(key))
  {
    if (e->isAutoRepeat())
      return true;
    PendingRelease& p = pending_release_[key];
    if (p.pending)
      p.pending = false;  // released and pressed again at once: still held
    else
    {
      keyboard_lost_ = false;
      applyHoldKey(key, true);
    }
    return true;
  }
  if (key == Qt::Key_L)
  {
    if (down && !e->isAutoRepeat())
      emit headlightRequested(!headlight_on_);
    return true;
  }
  if (key == Qt::Key_Space)
  {
    if (down && !e->isAutoRepeat())
      drive_->stop(now());
    return true;
  }
  if (key >= Qt::Key_1 && key <= Qt::Key_4)
  {
    if (down && !e->isAutoRepeat())
      toggleEnlarged(key - Qt::Key_1);
    return true;
  }
  return false;
}

void MainWindow::holdKeyReleased(int key)
{
  // X's key auto-repeat can come as a real release and press (when Qt misses the
  // pair under load): a release counts only if no press of the key follows within
  // kReleaseSettleMs, so a held key never stops the robot for an instant.
  PendingRelease& p = pending_release_[key];
  if (!p.held || p.pending)
    return;  // not held (typed text), or the same release seen again as it propagates
  p.pending = true;
  const std::uint64_t generation = ++p.generation;
  QTimer::singleShot(kReleaseSettleMs, this,
                     [this, key, generation]
                     {
                       PendingRelease& q = pending_release_[key];
                       if (!q.pending || q.generation != generation)
                         return;
                       q.pending = false;
                       applyHoldKey(key, false);
                     });
}

bool MainWindow::eventFilter(QObject* watched, QEvent* event)
{
  if (event->type() == QEvent::KeyPress || event->type() == QEvent::KeyRelease)
  {
    auto* e = static_cast<QKeyEvent*>(event);
    auto* w = qobject_cast<QWidget*>(watched);
    if (w && (w == this || isAncestorOf(w)))
      return handleKey(e, event->type() == QEvent::KeyPress) || QMainWindow::eventFilter(watched, event);
    // Outside this window (a popup list, a dialog): a held key's release still counts.
    if (w && event->type() == QEvent::KeyRelease && !e->isAutoRepeat() && isHoldKey(e->key()))
      holdKeyReleased(e->key());
  }
  return QMainWindow::eventFilter(watched, event);
}

bool MainWindow::event(QEvent* event)
{
  // Another window, or a modal dialog (which blocks this one without always
  // deactivating it), has the keyboard: the releases go there.
  if (event->type() == QEvent::WindowDeactivate || event->type() == QEvent::WindowBlocked)
    keyboardLost();
  else if (event->type() == QEvent::WindowActivate)
    keyboard_lost_ = false;
  return QMainWindow::event(event);
}

void MainWindow::changeEvent(QEvent* event)
{
  if (event->type() == QEvent::WindowStateChange && isMinimized())
    keyboardLost();
  QMainWindow::changeEvent(event);
}

void MainWindow::hideEvent(QHideEvent* event)
{
  keyboardLost();
  QMainWindow::hideEvent(event);
}

void MainWindow::keyboardLost()
{
  // One loss comes as several events (the window deactivated, the application
  // inactive): the zeros go out once, and again only if a control was taken since.
  const bool held = drive_->active() || arm_->jointsActive() || arm_->gripperCommand() != 0;
  if (keyboard_lost_ && !held)
    return;
  keyboard_lost_ = true;
  forgetPendingReleases();
  joystick_->recentre();
  releaseButtons();
  drive_->focusLost(now());
  arm_->focusLost(now());
}

void MainWindow::releaseHeldKeys()
{
  std::vector<int> held;
  for (const auto& p : pending_release_)
    if (p.second.held)
      held.push_back(p.first);
  forgetPendingReleases();
  for (const int key : held)
    applyHoldKey(key, false);
}

void MainWindow::forgetPendingReleases()
{
  // A release still waiting to count must not fire later (its generation moves on),
  // nor swallow the next real press as an auto-repeat (not pending any more).
  for (auto& p : pending_release_)
  {
    p.second.held = p.second.pending = false;
    ++p.second.generation;
  }
}

void MainWindow::releaseButtons()
{
  // Down, and also pressed but dragged off: a button whose mouse button is still held
  // would press again when the pointer comes back over it. Let go of it, then a
  // release with nothing down ends its press without emitting anything.
  std::vector<QPushButton*> buttons{grip_open_, grip_close_};
  for (auto& pair : joint_buttons_)
    buttons.insert(buttons.end(), pair.begin(), pair.end());
  for (QPushButton* b : buttons)
  {
    b->setDown(false);
    QMouseEvent release(QEvent::MouseButtonRelease, QPointF(-1.0, -1.0), Qt::LeftButton, Qt::NoButton, Qt::NoModifier);
    QApplication::sendEvent(b, &release);
  }
}

void MainWindow::closeEvent(QCloseEvent* event)
{
  keyboardLost();  // everything let go, one zero of everything

  QSettings s;
  s.setValue("limits/linear", drive_->maxLinear());
  s.setValue("limits/angular", drive_->maxAngular());
  s.setValue("limits/arm", arm_->speed());
  for (int i = 0; i < kCameraViews; ++i)
  {
    s.setValue(settingsKey(i, "source"), sources_[i].kind == CameraSource::Kind::kRtsp ? "rtsp" : "topic");
    s.setValue(settingsKey(i, "topic"), sources_[i].topic);
    s.setValue(settingsKey(i, "url"), sources_[i].url);
    s.setValue(settingsKey(i, "rectified"), rectified(i));
  }
  s.setValue("window/geometry", saveGeometry());
  QMainWindow::closeEvent(event);
}

void MainWindow::showTopicFrame(int view, const ViewFrame& frame)
{
  // A frame of a topic this view has left (converted before the switch reached the
  // ROS side, and queued behind it) is not shown.
  if (view < 0 || view >= kCameraViews || sources_[view].kind != CameraSource::Kind::kTopic ||
      frame.topic != imageTopic(view))
    return;
  views_[view]->showFrame(frame);
}

void MainWindow::showTelemetry(const QVector<MotorRow>& rows)
{
  motors_->setRowCount(rows.size());
  for (int r = 0; r < rows.size(); ++r)
  {
    const MotorRow& m = rows[r];
    const QString cells[9] = {QString::number(m.device_id),
                              m.name,
                              QString::number(m.state),
                              QString::number(m.mode),
                              QString::number(m.position),
                              QString::number(m.speed),
                              QString::number(m.amps),
                              m.fault ? tr("FAULT (%1)").arg(m.faults) : QString::number(m.faults),
                              m.si};
    for (int c = 0; c < 9; ++c)
    {
      auto* item = motors_->item(r, c);
      if (!item)
      {
        item = new QTableWidgetItem();
        motors_->setItem(r, c, item);
      }
      item->setText(cells[c]);
      item->setBackground(m.fault ? QColor(255, 180, 180) : QColor(Qt::transparent));
    }
  }
}

QWidget* MainWindow::buildArmPanel(QWidget* parent)
{
  auto* box = new QGroupBox(tr("Arm (hold a button or its key)"), parent);
  auto* g = new QGridLayout(box);
  g->setVerticalSpacing(2);
  for (std::size_t i = 0; i < teleop::kNumJoints; ++i)
  {
    const auto j = static_cast<teleop::Joint>(i);
    const int row = static_cast<int>(i);
    g->addWidget(new QLabel(QString::fromUtf8(teleop::jointName(j)), box), row, 0);
    for (int d = 0; d < 2; ++d)
    {
      const int direction = d == 0 ? -1 : 1;
      auto* b = new QPushButton(QString("%1 %2").arg(d == 0 ? "-" : "+").arg(kJointKeys[i][d]), box);
      b->setFocusPolicy(Qt::NoFocus);
      b->setAutoRepeat(false);
      b->setToolTip(tr("hold: %1 %2 (key %3)")
                        .arg(teleop::jointName(j))
                        .arg(direction > 0 ? tr("up / left (+)") : tr("down / right (-)"))
                        .arg(kJointKeys[i][d]));
      connect(b, &QPushButton::pressed, this, [this, j, direction] { arm_->setHold(j, direction, now()); });
      connect(b, &QPushButton::released, this, [this, j] { arm_->setHold(j, 0, now()); });
      joint_buttons_[i][static_cast<std::size_t>(d)] = b;
      g->addWidget(b, row, 1 + d);
    }
    auto* bar = new QProgressBar(box);
    bar->setRange(0, 1000);
    bar->setValue(0);
    bar->setTextVisible(false);
    bar->setMaximumHeight(14);
    bar->setEnabled(false);  // grey until joint_states says where the joint is
    joint_bars_[i] = bar;
    g->addWidget(bar, row, 3);
    joint_angles_[i] = new QLabel(tr("? deg"), box);
    joint_angles_[i]->setMinimumWidth(70);
    g->addWidget(joint_angles_[i], row, 4);
  }
  const int r = static_cast<int>(teleop::kNumJoints);
  g->addWidget(new QLabel(tr("gripper"), box), r, 0);
  grip_open_ = new QPushButton(tr("open O"), box);
  grip_close_ = new QPushButton(tr("close P"), box);
  for (QPushButton* b : {grip_open_, grip_close_})
  {
    b->setFocusPolicy(Qt::NoFocus);
    const int direction = b == grip_open_ ? 1 : -1;
    connect(b, &QPushButton::pressed, this, [this, direction] { arm_->setGripperHold(direction, now()); });
    connect(b, &QPushButton::released, this, [this] { arm_->setGripperHold(0, now()); });
  }
  g->addWidget(grip_open_, r, 1);
  g->addWidget(grip_close_, r, 2);
  headlight_ = new QPushButton(tr("headlight L: off"), box);
  headlight_->setFocusPolicy(Qt::NoFocus);
  headlight_->setCheckable(true);
  connect(headlight_, &QPushButton::clicked, this,
          [this]
          {
            headlight_->setChecked(headlight_on_);  // the bridge's state shows, not the click's
            emit headlightRequested(!headlight_on_);
          });
  g->addWidget(headlight_, r, 3, 1, 2);
  arm_speed_ = new QSlider(Qt::Horizontal, box);
  arm_speed_->setRange(1, 20);
  arm_speed_value_ = new QLabel(box);
  g->addWidget(new QLabel(tr("speed"), box), r + 1, 0);
  g->addWidget(arm_speed_, r + 1, 1, 1, 3);
  g->addWidget(arm_speed_value_, r + 1, 4);
  connect(arm_speed_, &QSlider::valueChanged, this,
          [this](int v)
          {
            arm_->setSpeed(v * kArmSpeedStep);
            arm_speed_value_->setText(QString::asprintf("%.2f rad/s", arm_->speed()));
          });
  arm_speed_->setValue(static_cast<int>(std::lround(QSettings().value("limits/arm", 0.3).toDouble() / kArmSpeedStep)));
  arm_->setSpeed(arm_speed_->value() * kArmSpeedStep);  // also when setValue changed nothing (the minimum)
  arm_speed_value_->setText(QString::asprintf("%.2f rad/s", arm_->speed()));
  pad_label_ = new QLabel(tr("pad: off"), box);
  pad_label_->setWordWrap(true);
  g->addWidget(pad_label_, r + 2, 0, 1, 5);
  return box;
}

QPushButton* MainWindow::jointButton(teleop::Joint j, int direction) const
{
  return joint_buttons_[static_cast<std::size_t>(j)][direction > 0 ? 1 : 0];
}

bool MainWindow::isHoldKey(int key)
{
  for (const ArmKey& k : kArmKeys)
    if (k.key == key)
      return true;
  for (const DriveKeyMap& k : kDriveKeys)
    if (k.key == key)
      return true;
  return false;
}

void MainWindow::applyHoldKey(int key, bool down)
{
  pending_release_[key].held = down;
  for (const DriveKeyMap& k : kDriveKeys)
    if (k.key == key)
      drive_->setKey(k.drive, down, now());
  for (const ArmKey& k : kArmKeys)
  {
    if (k.key != key)
      continue;
    const int d = down ? k.direction : 0;
    if (k.joint < 0)
      arm_->setGripperHold(d, now());
    else
      arm_->setHold(static_cast<teleop::Joint>(k.joint), d, now());
  }
}

void MainWindow::publishJoints(const JointVelocities& v)
{
  emit jointVelocitiesCommanded(QVector<double>(v.begin(), v.end()));
}

void MainWindow::setJointRanges(const std::array<std::pair<double, double>, teleop::kNumJoints>& ranges)
{
  joint_ranges_ = ranges;
}

void MainWindow::showJoints(const QVector<double>& rad)
{
  for (int i = 0; i < rad.size() && i < static_cast<int>(teleop::kNumJoints); ++i)
  {
    const double a = rad[i];
    QProgressBar* bar = joint_bars_[static_cast<std::size_t>(i)];
    if (!std::isfinite(a))
    {
      bar->setEnabled(false);
      joint_angles_[static_cast<std::size_t>(i)]->setText(tr("? deg"));
      continue;
    }
    const auto& range = joint_ranges_[static_cast<std::size_t>(i)];
    const double f = (a - range.first) / (range.second - range.first);
    bar->setEnabled(true);
    bar->setValue(static_cast<int>(std::lround(1000.0 * std::max(0.0, std::min(1.0, f)))));
    bar->setToolTip(QString::asprintf("%.1f .. %.1f deg", range.first * 180.0 / M_PI, range.second * 180.0 / M_PI));
    joint_angles_[static_cast<std::size_t>(i)]->setText(QString::asprintf("%+.1f deg", a * 180.0 / M_PI));
  }
}

void MainWindow::showHeadlight(bool on)
{
  headlight_on_ = on;
  headlight_->setChecked(on);
  headlight_->setText(on ? tr("headlight L: ON") : tr("headlight L: off"));
}

void MainWindow::startGamepad(const QString& device, const teleop::PadTeleopConfig& config)
{
  if (pad_)
    return;
  pad_ = new GamepadFeed(device, config, this);
  pad_->setDriveLimits(drive_->maxLinear(), drive_->maxAngular());
  // The pad is the bridge's `gamepad` source (the joy_* topics, gamepad_teleop's too:
  // run one of the two), arbitrated against the window's keys; it reads evdev, so the
  // window's focus does not matter.
  // The GUI's e-stop latch holds the pad too (the bridge's holds every source).
  connect(pad_, &GamepadFeed::velocityCommanded, this,
          [this](double linear, double angular)
          {
            if (drive_->emergencyStopped())
              return;
            commanded_->setText(QString::asprintf("commanded: %+.2f m/s, %+.2f rad/s (pad)", linear, angular));
            emit padVelocityCommanded(linear, angular);
          });
  connect(pad_, &GamepadFeed::jointsCommanded, this,
          [this](const QVector<double>& v)
          {
            if (!arm_->emergencyStopped())
              emit padJointVelocitiesCommanded(v);
          });
  connect(pad_, &GamepadFeed::gripperCommanded, this,
          [this](int d)
          {
            if (!arm_->emergencyStopped())
              emit padGripperCommanded(d);
          });
  connect(pad_, &GamepadFeed::headlightToggled, this, [this] { emit headlightRequested(!headlight_on_); });
  connect(pad_, &GamepadFeed::statusChanged, pad_label_, &QLabel::setText);
  pad_->start();
}

void MainWindow::showLink(bool up, const QString& message)
{
  last_link_wall_ = now();  // a report from the bridge, whatever it says
  setLinkLabel(up, message);
}

void MainWindow::setLinkLabel(bool up, const QString& message)
{
  link_up_ = up;
  link_->setText(up ? tr("link: UP  (%1)").arg(message) : tr("link: DOWN  (%1)").arg(message));
  link_->setStyleSheet(up ? "background: #20a040; color: white; padding: 4px; font-weight: bold;"
                          : "background: #d01010; color: white; padding: 4px; font-weight: bold;");
}

}  // namespace gui
}  // namespace servosila_engineer
