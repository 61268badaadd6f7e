#include "main_window.h"

#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSettings>
#include <QSlider>
#include <QTableWidget>
#include <QVBoxLayout>

#include <cmath>

#include "joystick_widget.h"
#include "servosila_engineer/gui/frame_image.h"

namespace servosila_engineer
{
namespace gui
{
namespace
{
constexpr double kLinearStep = 0.05, kAngularStep = 0.05;  // slider units
constexpr double kNoVideoAfter = 2.0;                      // s

const char* const kCameraTopics[] = {"/front_zoom/image_raw", "/stereo/left/image_raw", "/stereo/right/image_raw",
                                     "/rear/image_raw", "/grasp/image_raw"};

}  // namespace

QImage imageFromFrame(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                      const std::string& encoding, QString* error)
{
  std::vector<std::uint8_t> rgb;
  const std::string e = frameToRgb(data, size, width, height, step, encoding, &rgb);
  if (!e.empty())
  {
    if (error)
      *error = QString::fromStdString(e);
    return QImage();
  }
  QImage img(width, height, QImage::Format_RGB888);
  for (int y = 0; y < height; ++y)
    std::copy_n(rgb.data() + static_cast<std::size_t>(y) * width * 3, static_cast<std::size_t>(width) * 3,
                img.scanLine(y));
  if (error)
    error->clear();
  return img;
}

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent)
{
  qRegisterMetaType<MotorRow>();
  qRegisterMetaType<QVector<MotorRow>>();
  clock_.start();
  drive_.reset(new DriveInput([this](const Velocity& v) { publish(v); }));
  setWindowTitle(tr("Servosila Engineer teleop"));

  auto* central = new QWidget(this);
  auto* columns = new QHBoxLayout(central);

  // Driving.
  auto* driving = new QGroupBox(tr("Drive (W/S/A/D or arrows; Space stops; Esc: e-stop)"), central);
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
  estop_ = new QPushButton(driving);
  estop_->setMinimumHeight(80);
  estop_->setFocusPolicy(Qt::NoFocus);
  dl->addWidget(estop_);
  columns->addWidget(driving, 0);

  // Camera and robot state.
  auto* right = new QVBoxLayout();
  auto* camera = new QGroupBox(tr("Camera"), central);
  auto* cl = new QVBoxLayout(camera);
  topic_ = new QComboBox(camera);
  topic_->setEditable(true);
  for (const char* t : kCameraTopics)
    topic_->addItem(t);
  cl->addWidget(topic_);
  video_ = new QLabel(camera);
  video_->setMinimumSize(480, 320);
  video_->setAlignment(Qt::AlignCenter);
  video_->setStyleSheet("background: #202020; color: #e04040; font-size: 20pt;");
  cl->addWidget(video_, 1);
  video_info_ = new QLabel(camera);
  cl->addWidget(video_info_);
  right->addWidget(camera, 2);
  auto* robot = new QGroupBox(tr("Robot"), central);
  auto* rl = new QVBoxLayout(robot);
  link_ = new QLabel(robot);
  link_->setMinimumHeight(28);
  rl->addWidget(link_);
  motors_ = new QTableWidget(0, 8, robot);
  motors_->setHorizontalHeaderLabels(
      {tr("id"), tr("name"), tr("state"), tr("mode"), tr("position"), tr("speed"), tr("amps"), tr("faults")});
  motors_->verticalHeader()->setVisible(false);
  motors_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  motors_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  motors_->horizontalHeader()->setSectionResizeMode(1, QHeaderView::ResizeToContents);
  motors_->verticalHeader()->setDefaultSectionSize(22);
  motors_->setMinimumHeight(260);
  rl->addWidget(motors_);
  right->addWidget(robot, 1);
  columns->addLayout(right, 1);
  setCentralWidget(central);

  // Settings: limits, topic and geometry survive a restart.
  QSettings s;
  linear_->setValue(static_cast<int>(std::lround(s.value("limits/linear", 0.5).toDouble() / kLinearStep)));
  angular_->setValue(static_cast<int>(std::lround(s.value("limits/angular", 1.0).toDouble() / kAngularStep)));
  topic_->setCurrentText(s.value("topics/image", kCameraTopics[0]).toString());
  if (s.contains("window/geometry"))
    restoreGeometry(s.value("window/geometry").toByteArray());
  else
    resize(1180, 860);

  const auto limits_changed = [this]
  {
    drive_->setLimits(linear_->value() * kLinearStep, angular_->value() * kAngularStep);
    linear_value_->setText(QString::asprintf("%.2f m/s", drive_->maxLinear()));
    angular_value_->setText(QString::asprintf("%.2f rad/s", drive_->maxAngular()));
  };
  connect(linear_, &QSlider::valueChanged, this, limits_changed);
  connect(angular_, &QSlider::valueChanged, this, limits_changed);
  limits_changed();
  connect(joystick_, &JoystickWidget::moved, this,
          [this](double x, double y, bool held) { drive_->setJoystick(x, y, held, now()); });
  connect(estop_, &QPushButton::clicked, this,
          [this]
          {
            if (drive_->emergencyStopped())
              drive_->rearm();
            else
              drive_->emergencyStop(now());
            updateEstop();
          });
  connect(topic_, &QComboBox::currentTextChanged, this,
          [this](const QString& t)
          {
            last_frame_wall_ = -1.0;
            emit imageTopicChanged(t);
            updateVideoState();
          });
  connect(&tick_, &QTimer::timeout, this, [this] { drive_->tick(now()); });
  tick_.start(20);
  connect(&video_timer_, &QTimer::timeout, this,
          [this]
          {
            updateVideoState();
            if (last_link_wall_ >= 0.0 && now() - last_link_wall_ > 3.0)
              showLink(false, tr("no diagnostics from the bridge for 3 s"));
          });
  video_timer_.start(200);
  // Keys reach the window whichever child has the focus.
  qApp->installEventFilter(this);
  updateEstop();
  updateVideoState();
  link_->setText(tr("link: unknown (no diagnostics from the bridge yet)"));
  link_->setStyleSheet("background: #808080; color: white; padding: 4px;");
  commanded_->setText(QString::asprintf("commanded: %+.2f m/s, %+.2f rad/s", 0.0, 0.0));
}

MainWindow::~MainWindow()
{
  qApp->removeEventFilter(this);
}

QString MainWindow::imageTopic() const
{
  return topic_->currentText();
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

void MainWindow::updateEstop()
{
  if (drive_->emergencyStopped())
  {
    estop_->setText(tr("E-STOP LATCHED\nclick to re-arm"));
    estop_->setStyleSheet("background: #ffd000; color: black; font-size: 16pt; font-weight: bold;");
  }
  else
  {
    estop_->setText(tr("E-STOP"));
    estop_->setStyleSheet("background: #d01010; color: white; font-size: 22pt; font-weight: bold;");
  }
  joystick_->setEnabled(!drive_->emergencyStopped());
}

bool MainWindow::handleKey(QKeyEvent* e, bool down)
{
  if (e->key() == Qt::Key_Escape)
  {
    if (down && !e->isAutoRepeat())
    {
      drive_->emergencyStop(now());
      updateEstop();
    }
    return true;
  }
  // While typing a topic, letters and arrows are text.
  if (qobject_cast<QLineEdit*>(QApplication::focusWidget()))
    return false;
  if (e->isAutoRepeat())
    return e->key() == Qt::Key_W || e->key() == Qt::Key_S || e->key() == Qt::Key_A || e->key() == Qt::Key_D ||
           e->key() == Qt::Key_Up || e->key() == Qt::Key_Down || e->key() == Qt::Key_Left ||
           e->key() == Qt::Key_Right || e->key() == Qt::Key_Space;
  DriveKey k;
  switch (e->key())
  {
    case Qt::Key_W:
    case Qt::Key_Up:
      k = DriveKey::kForward;
      break;
    case Qt::Key_S:
    case Qt::Key_Down:
      k = DriveKey::kBackward;
      break;
    case Qt::Key_A:
    case Qt::Key_Left:
      k = DriveKey::kLeft;
      break;
    case Qt::Key_D:
    case Qt::Key_Right:
      k = DriveKey::kRight;
      break;
    case Qt::Key_Space:
      if (down)
        drive_->stop(now());
      return true;
    default:
      return false;
  }
  drive_->setKey(k, down, now());
  return true;
}

bool MainWindow::eventFilter(QObject* watched, QEvent* event)
{
  if (event->type() == QEvent::KeyPress || event->type() == QEvent::KeyRelease)
  {
    auto* w = qobject_cast<QWidget*>(watched);
    if (w && (w == this || isAncestorOf(w)) &&
        handleKey(static_cast<QKeyEvent*>(event), event->type() == QEvent::KeyPress))
      return true;
  }
  return QMainWindow::eventFilter(watched, event);
}

void MainWindow::closeEvent(QCloseEvent* event)
{
  drive_->stop(now());
  QSettings s;
  s.setValue("limits/linear", drive_->maxLinear());
  s.setValue("limits/angular", drive_->maxAngular());
  s.setValue("topics/image", topic_->currentText());
  s.setValue("window/geometry", saveGeometry());
  QMainWindow::closeEvent(event);
}

void MainWindow::showFrame(const QImage& image, double stamp, double ros_now, const QString& encoding,
                           const QString& error)
{
  const double t = now();
  if (!error.isEmpty())
  {
    video_->setText(tr("cannot show: %1").arg(error));
    return;
  }
  if (last_frame_wall_ >= 0.0 && t > last_frame_wall_)
    fps_ = fps_ > 0.0 ? 0.8 * fps_ + 0.2 / (t - last_frame_wall_) : 1.0 / (t - last_frame_wall_);
  last_frame_wall_ = t;
  last_frame_age_ = stamp > 0.0 ? ros_now - stamp : 0.0;
  last_encoding_ = encoding;
  video_->setPixmap(QPixmap::fromImage(image).scaled(video_->size(), Qt::KeepAspectRatio, Qt::FastTransformation));
  updateVideoState();
}

void MainWindow::updateVideoState()
{
  const double t = now();
  if (last_frame_wall_ < 0.0 || t - last_frame_wall_ > kNoVideoAfter)
  {
    video_->setPixmap(QPixmap());
    video_->setText(tr("no video"));
    video_info_->setText(last_frame_wall_ < 0.0 ? tr("no frame yet on %1").arg(topic_->currentText())
                                                : tr("no frame for %1 s").arg(t - last_frame_wall_, 0, 'f', 1));
    fps_ = 0.0;
    return;
  }
  video_info_->setText(QString::asprintf("%.1f fps, frame age %.0f ms, %s", fps_,
                                         1e3 * (last_frame_age_ + (t - last_frame_wall_)),
                                         last_encoding_.toUtf8().constData()));
}

void MainWindow::showTelemetry(const QVector<MotorRow>& rows)
{
  motors_->setRowCount(rows.size());
  for (int r = 0; r < rows.size(); ++r)
  {
    const MotorRow& m = rows[r];
    const QString cells[8] = {
        QString::number(m.device_id), m.name,
        QString::number(m.state),     QString::number(m.mode),
        QString::number(m.position),  QString::number(m.speed),
        QString::number(m.amps),      m.fault ? tr("FAULT (%1)").arg(m.faults) : QString::number(m.faults)};
    for (int c = 0; c < 8; ++c)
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

void MainWindow::showLink(bool up, const QString& message)
{
  if (up)
    last_link_wall_ = now();
  link_up_ = up;
  link_->setText(up ? tr("link: UP  (%1)").arg(message) : tr("link: DOWN  (%1)").arg(message));
  link_->setStyleSheet(up ? "background: #20a040; color: white; padding: 4px; font-weight: bold;"
                          : "background: #d01010; color: white; padding: 4px; font-weight: bold;");
}

}  // namespace gui
}  // namespace servosila_engineer
