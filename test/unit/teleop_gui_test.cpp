// The operator's window, headless (Qt's offscreen platform), without ROS: QTest drives
// the keys, the joystick, the sliders and the e-stop, and the test records the Twists
// the window asks to publish, with their times. Also: every camera encoding shown
// correctly (a pixel check), "no video" after 2 s, and the motor table.
#include <gtest/gtest.h>

#include <QApplication>
#include <QElapsedTimer>
#include <QLabel>
#include <QPushButton>
#include <QSettings>
#include <QSlider>
#include <QTableWidget>
#include <QTest>

#include <cstdlib>
#include <vector>

#include "joystick_widget.h"
#include "main_window.h"

using namespace servosila_engineer::gui;

namespace
{
struct Twist
{
  double t, linear, angular;
};

struct Recorder
{
  QElapsedTimer clock;
  std::vector<Twist> sent;
  explicit Recorder(MainWindow* w)
  {
    clock.start();
    QObject::connect(w, &MainWindow::velocityCommanded,
                     [this](double l, double a) {
                       sent.push_back({clock.nsecsElapsed() * 1e-9, l, a});
                     });
  }
  std::size_t countSince(double t) const
  {
    std::size_t n = 0;
    for (const auto& s : sent)
      n += s.t >= t;
    return n;
  }
};

class TeleopGui : public ::testing::Test
{
protected:
  void SetUp() override
  {
    QSettings().clear();  // each test starts from the defaults (a private config dir)
    window.reset(new MainWindow());
    window->show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(window.get()));
    rec.reset(new Recorder(window.get()));
  }
  std::unique_ptr<MainWindow> window;
  std::unique_ptr<Recorder> rec;
};

}  // namespace

TEST_F(TeleopGui, HeldKeyDrivesAt10HzAndReleaseStops)
{
  window->linearSlider()->setValue(8);  // 0.40 m/s
  EXPECT_TRUE(rec->sent.empty()) << "changing a limit never moves the robot";
  QTest::keyPress(window.get(), Qt::Key_W);
  ASSERT_EQ(rec->sent.size(), 1u);
  EXPECT_DOUBLE_EQ(rec->sent[0].linear, 0.4);
  const double t0 = rec->sent[0].t;
  QTest::qWait(1000);
  const std::size_t n = rec->sent.size();
  // 10 Hz republishing: about 10 more in the second (the timer ticks every 20 ms).
  EXPECT_GE(n, 9u);
  EXPECT_LE(n, 12u);
  for (std::size_t i = 1; i < n; ++i)
  {
    EXPECT_NEAR(rec->sent[i].t - rec->sent[i - 1].t, 0.1, 0.05);
    EXPECT_DOUBLE_EQ(rec->sent[i].linear, 0.4);
  }
  QTest::keyRelease(window.get(), Qt::Key_W);
  ASSERT_EQ(rec->sent.size(), n + 1);
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 0.0);
  QTest::qWait(500);
  EXPECT_EQ(rec->sent.size(), n + 1) << "one zero, then silence";
  EXPECT_GT(rec->sent.back().t - t0, 0.9);
  // Arrows and the other keys: left turns counter-clockwise, right clockwise.
  QTest::keyPress(window.get(), Qt::Key_Left);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 1.0);
  QTest::keyPress(window.get(), Qt::Key_D);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 0.0) << "left and right cancel";
  QTest::keyRelease(window.get(), Qt::Key_Left);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, -1.0);
  QTest::keyPress(window.get(), Qt::Key_Space);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 0.0) << "Space stops";
  const std::size_t after_space = rec->sent.size();
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), after_space);
}

TEST_F(TeleopGui, JoystickDragDrivesAndReleaseRecentres)
{
  JoystickWidget* js = window->joystick();
  const QPoint c(js->width() / 2, js->height() / 2);
  const int r = std::min(js->width(), js->height()) / 2 - 12;
  QTest::mousePress(js, Qt::LeftButton, Qt::NoModifier, c - QPoint(0, r / 2));
  ASSERT_FALSE(rec->sent.empty());
  EXPECT_NEAR(rec->sent.back().linear, 0.25, 0.02) << "half way up at the default 0.5 m/s";
  EXPECT_NEAR(rec->sent.back().angular, 0.0, 0.02);
  QMouseEvent move(QEvent::MouseMove, QPointF(c + QPoint(r, 0)), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(js, &move);  // QTest::mouseMove sends no buttons
  EXPECT_NEAR(rec->sent.back().linear, 0.0, 0.02);
  EXPECT_NEAR(rec->sent.back().angular, -1.0, 0.02) << "full right turns clockwise at 1 rad/s";
  QTest::qWait(350);
  EXPECT_NEAR(rec->sent.back().angular, -1.0, 0.02) << "held: republished";
  QTest::mouseRelease(js, Qt::LeftButton, Qt::NoModifier, c + QPoint(r, 0));
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 0.0);
  EXPECT_EQ(js->position(), QPointF(0, 0)) << "re-centred";
  const std::size_t n = rec->sent.size();
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), n);
}

TEST_F(TeleopGui, EmergencyStopLatchesUntilAClickRearms)
{
  QTest::keyPress(window.get(), Qt::Key_W);
  QTest::qWait(250);
  const std::size_t before = rec->sent.size();
  QTest::keyPress(window.get(), Qt::Key_Escape);
  ASSERT_EQ(rec->sent.size(), before + 1);
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  EXPECT_TRUE(window->estopButton()->text().contains("LATCHED"));
  // Nothing while latched: the held key, new keys, the joystick.
  QTest::keyPress(window.get(), Qt::Key_A);
  JoystickWidget* js = window->joystick();
  QTest::mousePress(js, Qt::LeftButton, Qt::NoModifier, QPoint(js->width() / 2, 5));
  QTest::mouseRelease(js, Qt::LeftButton, Qt::NoModifier, QPoint(js->width() / 2, 5));
  QTest::qWait(400);
  EXPECT_EQ(rec->sent.size(), before + 1);
  QTest::keyRelease(window.get(), Qt::Key_W);
  QTest::keyRelease(window.get(), Qt::Key_A);
  QTest::mouseClick(window->estopButton(), Qt::LeftButton);  // re-arm
  EXPECT_FALSE(window->estopButton()->text().contains("LATCHED"));
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), before + 1) << "re-arming does not move the robot";
  QTest::keyPress(window.get(), Qt::Key_S);
  ASSERT_EQ(rec->sent.size(), before + 2);
  EXPECT_LT(rec->sent.back().linear, 0.0);
  // The button latches too.
  QTest::mouseClick(window->estopButton(), Qt::LeftButton);
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  EXPECT_TRUE(window->drive().emergencyStopped());
}

namespace
{
// An 8 x 8 frame of one colour in each encoding, as a camera would send it.
constexpr int kW = 8, kH = 8;
std::vector<std::uint8_t> solidFrame(const std::string& enc, std::uint8_t r, std::uint8_t g, std::uint8_t b,
                                     std::size_t* step)
{
  const int w = kW, h = kH;
  std::vector<std::uint8_t> d;
  if (enc == "rgb8" || enc == "bgr8")
  {
    for (int i = 0; i < w * h; ++i)
      d.insert(d.end(), enc == "rgb8" ? std::initializer_list<std::uint8_t>{r, g, b}
                                      : std::initializer_list<std::uint8_t>{b, g, r});
    *step = 3 * w;
  }
  else if (enc == "mono8")
  {
    d.assign(w * h, g);
    *step = w;
  }
  else if (enc == "yuv422" || enc == "yuv422_yuy2")
  {
    // BT.601 limited range.
    const auto y = static_cast<std::uint8_t>(16 + 0.257 * r + 0.504 * g + 0.098 * b + 0.5);
    const auto u = static_cast<std::uint8_t>(128 - 0.148 * r - 0.291 * g + 0.439 * b + 0.5);
    const auto v = static_cast<std::uint8_t>(128 + 0.439 * r - 0.368 * g - 0.071 * b + 0.5);
    for (int i = 0; i < w * h / 2; ++i)
      d.insert(d.end(), enc == "yuv422" ? std::initializer_list<std::uint8_t>{u, y, v, y}
                                        : std::initializer_list<std::uint8_t>{y, u, y, v});
    *step = 2 * w;
  }
  else  // bayer_grbg8: rows G R / B G
  {
    for (int row = 0; row < h; ++row)
      for (int col = 0; col < w; ++col)
        d.push_back(row % 2 == 0 ? (col % 2 == 0 ? g : r) : (col % 2 == 0 ? b : g));
    *step = w;
  }
  return d;
}

}  // namespace

TEST_F(TeleopGui, CameraViewShowsEveryEncodingRightAndSaysNoVideo)
{
  for (const std::string enc : {"rgb8", "bgr8", "mono8", "yuv422", "yuv422_yuy2", "bayer_grbg8"})
  {
    std::size_t step = 0;
    const std::vector<std::uint8_t> f = solidFrame(enc, 200, 120, 40, &step);
    QString error;
    const QImage img = imageFromFrame(f.data(), f.size(), kW, kH, step, enc, &error);
    ASSERT_TRUE(error.isEmpty()) << enc << ": " << error.toStdString();
    const QColor c = img.pixelColor(3, 3);  // inside: demosaicing is not defined at the edge
    if (enc == "mono8")
    {
      EXPECT_EQ(c, QColor(120, 120, 120)) << enc;
      continue;
    }
    // A wrong channel order or Bayer pattern swaps red (200) and blue (40).
    EXPECT_NEAR(c.red(), 200, 4) << enc;
    EXPECT_NEAR(c.green(), 120, 4) << enc;
    EXPECT_NEAR(c.blue(), 40, 4) << enc;
  }
  QString error;
  const std::uint8_t junk[8] = {};
  EXPECT_TRUE(imageFromFrame(junk, 8, 4, 2, 4, "32FC1", &error).isNull());
  EXPECT_TRUE(error.contains("32FC1")) << error.toStdString();

  // The window shows a frame with its rate and age, and "no video" 2 s after the last.
  QImage red(64, 48, QImage::Format_RGB888);
  red.fill(QColor(220, 10, 10));
  for (int i = 0; i < 5; ++i)
  {
    window->showFrame(red, 100.0, 100.05, "rgb8", "");
    QTest::qWait(100);
  }
  const QPixmap pm = window->videoLabel()->pixmap(Qt::ReturnByValue);
  ASSERT_FALSE(pm.isNull());
  const QImage shown = pm.toImage();
  EXPECT_EQ(shown.pixelColor(shown.width() / 2, shown.height() / 2), QColor(220, 10, 10));
  QTest::qWait(2300);
  EXPECT_EQ(window->videoLabel()->text(), "no video");
}

TEST_F(TeleopGui, MotorTableAndLinkIndicator)
{
  QVector<MotorRow> rows(2);
  rows[0].device_id = 8;
  rows[0].name = "right_track";
  rows[0].speed = 21607;
  rows[1].device_id = 9;
  rows[1].name = "left_track";
  rows[1].fault = 1;
  rows[1].faults = 3;
  window->showTelemetry(rows);
  QTableWidget* t = window->motorTable();
  ASSERT_EQ(t->rowCount(), 2);
  EXPECT_EQ(t->item(0, 1)->text(), "right_track");
  EXPECT_EQ(t->item(0, 5)->text(), "21607");
  EXPECT_EQ(t->item(1, 7)->text(), "FAULT (3)");
  window->showLink(true, "link up");
  EXPECT_TRUE(window->linkLabel()->text().startsWith("link: UP"));
  window->showLink(false, "link down: no telemetry for 1.2 s");
  EXPECT_TRUE(window->linkLabel()->text().startsWith("link: DOWN"));
}

TEST_F(TeleopGui, SettingsPersist)
{
  window->linearSlider()->setValue(12);  // 0.60 m/s
  window->close();
  MainWindow again;
  EXPECT_DOUBLE_EQ(again.drive().maxLinear(), 0.6);
}

int main(int argc, char** argv)
{
  // Headless, and a configuration of its own.
  setenv("QT_QPA_PLATFORM", "offscreen", 0);
  const char* tmp = std::getenv("TMPDIR");
  setenv("XDG_CONFIG_HOME", (std::string(tmp ? tmp : "/tmp") + "/servosila_gui_test_config").c_str(), 1);
  QApplication app(argc, argv);
  QApplication::setOrganizationName("servosila_engineer");
  QApplication::setApplicationName("teleop_gui_test");
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
