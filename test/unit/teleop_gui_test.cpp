// The operator's window, headless (Qt's offscreen platform), without ROS: QTest drives
// the keys, the joystick, the sliders and the e-stop, and the test records the Twists
// the window asks to publish, with their times. Also: every camera encoding shown
// correctly (a pixel check), "no video" after 2 s, and the motor table; the four
// camera views (the grid, enlarging by key and click, their sources in QSettings),
// a view fed by a real RTSP mount on loopback (the streaming core's server) and one
// whose server is absent; and the keys driving right after start-up, without a click.
// The views' rectification: straight lines a plumb_bob, a rational_polynomial and an
// equidistant camera bend (cv::projectPoints), straight again within 0.5 px, with the
// maps built once per calibration and size; a 960x540 stream of a 1280x720 calibration
// as rectifying at 1280x720 then resizing; an uncalibrated camera's frames as they are,
// and said so; the toggle in QSettings, and the camera_info topic each source asks for.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <QApplication>
#include <QCheckBox>
#include <QComboBox>
#include <QDialog>
#include <QElapsedTimer>
#include <QFile>
#include <QLabel>
#include <QLineEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QSettings>
#include <QSlider>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QTest>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "servosila_engineer/gui/camera_view.h"
#include "servosila_engineer/gui/joystick_widget.h"
#include "servosila_engineer/gui/main_window.h"
#include "servosila_engineer/gui/rectifier.h"
#include "servosila_engineer/gui/rtsp_feed.h"
#include "servosila_engineer/stream/rtsp_streamer.h"
#include "servosila_engineer/stream/stream_receiver.h"
#include "servosila_test/free_port.h"
#include "servosila_test/wait_qt.h"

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

// A key's release, and the time the window waits before it counts (a press within
// it would make the pair an auto-repeat).
template <typename W>
void releaseKey(W* w, Qt::Key key)
{
  QTest::keyRelease(w, key);
  QTest::qWait(80);
}

using servosila_test::waitQt;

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
  // 10 Hz republishing on a real 20 ms QTimer: never faster than the period, and
  // never a gap a stop would need; a stall of the GUI thread on a busy machine may
  // delay some (drive_input_test checks the exact cadence on a simulated clock).
  EXPECT_GE(n, 5u);
  EXPECT_LE(n, 12u);
  for (std::size_t i = 1; i < n; ++i)
  {
    EXPECT_GE(rec->sent[i].t - rec->sent[i - 1].t, 0.079);
    EXPECT_LT(rec->sent[i].t - rec->sent[i - 1].t, 0.5);
    EXPECT_DOUBLE_EQ(rec->sent[i].linear, 0.4);
  }
  releaseKey(window.get(), Qt::Key_W);
  // The release counts 30 ms later (an auto-repeat's press may follow): one republish
  // may fall in between, then the zero.
  EXPECT_LE(rec->sent.size(), n + 2);
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 0.0);
  const std::size_t stopped = rec->sent.size();
  QTest::qWait(500);
  EXPECT_EQ(rec->sent.size(), stopped) << "one zero, then silence";
  EXPECT_GT(rec->sent.back().t - t0, 0.9);
  // Arrows and the other keys: left turns counter-clockwise, right clockwise.
  QTest::keyPress(window.get(), Qt::Key_Left);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 1.0);
  QTest::keyPress(window.get(), Qt::Key_D);
  EXPECT_DOUBLE_EQ(rec->sent.back().angular, 0.0) << "left and right cancel";
  releaseKey(window.get(), Qt::Key_Left);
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
  // Outside the 0.1 deadzone, rescaled: (0.5 - 0.1) / 0.9 of the default 0.5 m/s.
  EXPECT_NEAR(rec->sent.back().linear, 0.222, 0.02) << "half way up";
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
  // A click a few pixels off the centre: exactly zero, not a residue the bridge would
  // raise to 0.2 m/s and 0.2 rad/s.
  QTest::mousePress(js, Qt::LeftButton, Qt::NoModifier, c + QPoint(r / 20 + 1, -r / 20 - 1));
  ASSERT_GT(rec->sent.size(), n);
  EXPECT_EQ(rec->sent.back().linear, 0.0);
  EXPECT_EQ(rec->sent.back().angular, 0.0);
  QTest::mouseRelease(js, Qt::LeftButton, Qt::NoModifier, c);
}

TEST_F(TeleopGui, EmergencyStopIsConfirmedByTheBridgeAndOnlyItsReleaseRearms)
{
  std::vector<double> engages;
  quint64 asked = 0;  // the generation of the last release asked for: 1, 2, ...
  QObject::connect(window.get(), &MainWindow::eStopRequested,
                   [&] { engages.push_back(rec->clock.nsecsElapsed() * 1e-9); });
  QObject::connect(window.get(), &MainWindow::releaseRequested, [&](quint64 generation) { asked = generation; });
  QPushButton* rearm = window->rearmButton();
  QTest::keyPress(window.get(), Qt::Key_W);
  QTest::qWait(250);
  const std::size_t before = rec->sent.size();
  QTest::keyPress(window.get(), Qt::Key_Escape);
  ASSERT_EQ(rec->sent.size(), before + 1);
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  ASSERT_EQ(engages.size(), 1u) << "true on e_stop at once";
  EXPECT_TRUE(window->estopButton()->text().contains("LATCHED"));
  EXPECT_FALSE(rearm->isEnabled()) << "not before the bridge confirms";
  // Nothing while latched: the held key, new keys, the joystick.
  QTest::keyPress(window.get(), Qt::Key_A);
  JoystickWidget* js = window->joystick();
  QTest::mousePress(js, Qt::LeftButton, Qt::NoModifier, QPoint(js->width() / 2, 5));
  QTest::mouseRelease(js, Qt::LeftButton, Qt::NoModifier, QPoint(js->width() / 2, 5));
  // No bridge confirms: re-sent every 0.1 s, and after 0.5 s the button says so.
  QTest::qWait(700);
  EXPECT_EQ(rec->sent.size(), before + 1);
  EXPECT_EQ(window->estopButton()->text(), "E-STOP NOT CONFIRMED");
  EXPECT_TRUE(window->estopButton()->styleSheet().contains("color: #d01010")) << "in red";
  EXPECT_FALSE(window->estopStatus()->text().isEmpty());
  EXPECT_FALSE(rearm->isEnabled());
  EXPECT_GE(engages.size(), 5u);
  for (std::size_t i = 1; i < engages.size(); ++i)
    EXPECT_LT(engages[i] - engages[i - 1], 0.3);
  // A click now engages again; it never releases an unconfirmed e-stop.
  QTest::mouseClick(window->estopButton(), Qt::LeftButton);
  EXPECT_EQ(asked, 0u);
  // The bridge confirms: latched, no more re-sending, the re-arm on offer.
  window->showBridgeEStop(true);
  EXPECT_EQ(window->estopButton()->text(), "E-STOP LATCHED");
  EXPECT_TRUE(rearm->isEnabled());
  const std::size_t n = engages.size();
  QTest::qWait(300);
  EXPECT_EQ(engages.size(), n);
  releaseKey(window.get(), Qt::Key_W);
  releaseKey(window.get(), Qt::Key_A);
  // Re-arm: the bridge's ~release. Refused: still latched, with its reason.
  QTest::qWait(800);  // a second after the last engage (E-STOP then Re-arm does not undo it)
  QTest::mouseClick(rearm, Qt::LeftButton);
  ASSERT_EQ(asked, 1u);
  EXPECT_TRUE(window->estopButton()->text().contains("releasing"));
  EXPECT_FALSE(rearm->isEnabled()) << "one release at a time";
  window->showReleaseResult(asked, false, "refused by the bridge");
  EXPECT_TRUE(window->estopButton()->text().contains("LATCHED"));
  EXPECT_TRUE(window->estopStatus()->text().contains("refused by the bridge"))
      << window->estopStatus()->text().toStdString();
  EXPECT_TRUE(window->drive().emergencyStopped());
  EXPECT_TRUE(rearm->isEnabled());
  QTest::keyPress(window.get(), Qt::Key_S);
  releaseKey(window.get(), Qt::Key_S);
  EXPECT_EQ(rec->sent.size(), before + 1) << "still latched";
  // Granted: released, and nothing moves until a new press.
  QTest::mouseClick(rearm, Qt::LeftButton);
  ASSERT_EQ(asked, 2u);
  window->showReleaseResult(asked, true, "e-stop released");
  window->showBridgeEStop(false);
  EXPECT_EQ(window->estopButton()->text(), "E-STOP");
  EXPECT_TRUE(window->estopStatus()->text().isEmpty()) << window->estopStatus()->text().toStdString();
  EXPECT_FALSE(window->drive().emergencyStopped());
  EXPECT_FALSE(rearm->isEnabled());
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), before + 1) << "re-arming does not move the robot";
  QTest::keyPress(window.get(), Qt::Key_S);
  ASSERT_EQ(rec->sent.size(), before + 2);
  EXPECT_LT(rec->sent.back().linear, 0.0);
  // The button engages too.
  QTest::mouseClick(window->estopButton(), Qt::LeftButton);
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  EXPECT_TRUE(window->drive().emergencyStopped());
  releaseKey(window.get(), Qt::Key_S);
}

TEST_F(TeleopGui, TheBridgeEngagedElsewhereLatchesTheControlsUntilItsRelease)
{
  int releases = 0;
  QObject::connect(window.get(), &MainWindow::releaseRequested, [&] { ++releases; });
  QTest::keyPress(window.get(), Qt::Key_W);
  ASSERT_EQ(rec->sent.size(), 1u);
  window->showBridgeEStop(true);  // move_base's operator, or the heartbeat's silence
  EXPECT_TRUE(window->estopButton()->text().contains("at the bridge"));
  EXPECT_TRUE(window->drive().emergencyStopped()) << "the held W let go";
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.0);
  const std::size_t n = rec->sent.size();
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), n);
  // Released by another station: unlatched, W (still down) moves nothing.
  window->showBridgeEStop(false);
  EXPECT_EQ(window->estopButton()->text(), "E-STOP");
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), n);
  releaseKey(window.get(), Qt::Key_W);
  EXPECT_EQ(rec->sent.size(), n);
  // Engaged elsewhere again: the re-arm releases at once (no guard: not engaged here).
  window->showBridgeEStop(true);
  ASSERT_TRUE(window->rearmButton()->isEnabled());
  QTest::mouseClick(window->rearmButton(), Qt::LeftButton);
  EXPECT_EQ(releases, 1);
}

// A panic click on an E-STOP that is already latched (here, long enough ago for the
// re-arm's guard to be over; or elsewhere) keeps it engaged: it never calls ~release.
TEST_F(TeleopGui, AClickOnTheLatchedEStopKeepsItEngagedAndNeverReleases)
{
  int engages = 0, releases = 0;
  QObject::connect(window.get(), &MainWindow::eStopRequested, [&] { ++engages; });
  QObject::connect(window.get(), &MainWindow::releaseRequested, [&] { ++releases; });
  QPushButton* estop = window->estopButton();
  EXPECT_FALSE(window->rearmButton()->isEnabled()) << "nothing to re-arm";
  EXPECT_FALSE(window->rearmButton()->styleSheet().contains("#d01010")) << "the re-arm is not red";
  // Engaged here and confirmed, then (past the guard) a click, and a double click.
  QTest::mouseClick(estop, Qt::LeftButton);
  window->showBridgeEStop(true);
  ASSERT_EQ(window->estop().state(), EStopStation::State::kLatched);
  QTest::qWait(1200);
  engages = 0;
  QTest::mouseClick(estop, Qt::LeftButton);
  QTest::mouseDClick(estop, Qt::LeftButton);
  QTest::qWait(100);
  EXPECT_EQ(releases, 0) << "a click on the latched E-STOP released it";
  EXPECT_GE(engages, 1) << "it engages again";
  EXPECT_EQ(window->estop().state(), EStopStation::State::kLatched);
  EXPECT_TRUE(window->estop().engagedHere());
  EXPECT_TRUE(window->drive().emergencyStopped());
  // Engaged at the bridge by another source: a click engages here too, never releases.
  window->showBridgeEStop(false);
  ASSERT_EQ(window->estop().state(), EStopStation::State::kReady);
  window->showBridgeEStop(true);
  ASSERT_FALSE(window->estop().engagedHere());
  engages = 0;
  QTest::mouseClick(estop, Qt::LeftButton);
  EXPECT_EQ(releases, 0) << "a click on the E-STOP engaged elsewhere released it";
  EXPECT_EQ(engages, 1) << "true on e_stop at once";
  EXPECT_TRUE(window->estop().latched());
  EXPECT_TRUE(window->estop().engagedHere());
  EXPECT_TRUE(window->drive().emergencyStopped());
  QTest::keyPress(window.get(), Qt::Key_Escape);
  EXPECT_EQ(releases, 0);
  EXPECT_TRUE(window->estop().latched());
}

// E-STOP (the button, or Escape) while a release is on its way engages at once: true
// on e_stop goes out, and the granted release's answer does not unlatch.
TEST_F(TeleopGui, EStopWhileAReleaseIsOnItsWayEngagesAtOnce)
{
  int engages = 0;
  quint64 asked = 0;
  QObject::connect(window.get(), &MainWindow::eStopRequested, [&] { ++engages; });
  QObject::connect(window.get(), &MainWindow::releaseRequested, [&](quint64 generation) { asked = generation; });
  window->showBridgeEStop(true);  // engaged elsewhere: no guard on the re-arm
  QTest::mouseClick(window->rearmButton(), Qt::LeftButton);
  ASSERT_NE(asked, 0u);
  ASSERT_EQ(window->estop().state(), EStopStation::State::kReleasing);
  QTest::mouseClick(window->estopButton(), Qt::LeftButton);
  EXPECT_EQ(engages, 1) << "the E-STOP click during a release did not engage";
  EXPECT_NE(window->estop().state(), EStopStation::State::kReleasing);
  EXPECT_TRUE(window->estop().engagedHere());
  EXPECT_FALSE(window->estopButton()->text().contains("releasing")) << window->estopButton()->text().toStdString();
  // The release is granted, and the bridge says released: the re-sending engages it again.
  window->showReleaseResult(asked, true, "e-stop released");
  window->showBridgeEStop(false);
  EXPECT_TRUE(window->estop().latched());
  EXPECT_TRUE(window->drive().emergencyStopped());
  QTest::qWait(250);
  EXPECT_GE(engages, 2) << "re-sent until the bridge confirms";
  // Escape during a release too.
  window->showBridgeEStop(true);
  QTest::qWait(1100);  // the re-arm's guard after this station's engage
  QTest::mouseClick(window->rearmButton(), Qt::LeftButton);
  ASSERT_EQ(window->estop().state(), EStopStation::State::kReleasing);
  const int n = engages;
  QTest::keyPress(window.get(), Qt::Key_Escape);
  EXPECT_EQ(engages, n + 1);
  EXPECT_NE(window->estop().state(), EStopStation::State::kReleasing);
}

TEST_F(TeleopGui, TheHeartbeatRunsOnTheWindowsClock)
{
  std::vector<double> beats;
  QObject::connect(window.get(), &MainWindow::heartbeat, [&] { beats.push_back(rec->clock.nsecsElapsed() * 1e-9); });
  QTest::qWait(300);
  EXPECT_TRUE(beats.empty()) << "off until the bridge asks for it";
  window->setHeartbeatPeriod(0.1);
  QTest::qWait(1000);
  EXPECT_GE(beats.size(), 7u);
  EXPECT_LE(beats.size(), 11u);
  // The window frozen for 0.6 s: no heartbeat meanwhile (the gap is the freeze).
  const std::size_t n = beats.size();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(beats.size(), n);
  QTest::qWait(300);
  ASSERT_GT(beats.size(), n + 1);
  EXPECT_GE(beats[n] - beats[n - 1], 0.55);
  window->setHeartbeatPeriod(0.0);
  const std::size_t off = beats.size();
  QTest::qWait(300);
  EXPECT_EQ(beats.size(), off);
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
    const auto y = static_cast<std::uint8_t>(std::lround(16 + 0.257 * r + 0.504 * g + 0.098 * b));
    const auto u = static_cast<std::uint8_t>(std::lround(128 - 0.148 * r - 0.291 * g + 0.439 * b));
    const auto v = static_cast<std::uint8_t>(std::lround(128 + 0.439 * r - 0.368 * g - 0.071 * b));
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
    const QImage img = imageFromFrame(f.data(), f.size(), kW, kH, step, enc, false, &error);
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
  EXPECT_TRUE(imageFromFrame(junk, 8, 4, 2, 4, "32FC1", false, &error).isNull());
  EXPECT_TRUE(error.contains("32FC1")) << error.toStdString();

  // mono16 in either byte order (is_bigendian): the sample 0x9A10 shows its high byte,
  // 0x9A, whichever order it came in. Our driver's Y16 is little-endian.
  const std::uint8_t le[4] = {0x10, 0x9A, 0x10, 0x9A}, be[4] = {0x9A, 0x10, 0x9A, 0x10};
  const QImage from_le = imageFromFrame(le, 4, 2, 1, 4, "mono16", false, &error);
  ASSERT_FALSE(from_le.isNull()) << error.toStdString();
  EXPECT_EQ(from_le.pixelColor(0, 0), QColor(0x9A, 0x9A, 0x9A)) << "little-endian mono16";
  const QImage from_be = imageFromFrame(be, 4, 2, 1, 4, "mono16", true, &error);
  EXPECT_EQ(from_be.pixelColor(1, 0), QColor(0x9A, 0x9A, 0x9A)) << "big-endian mono16";

  // A view shows a frame with its rate and latency, and "no video" 2 s after the last.
  QImage red(64, 48, QImage::Format_RGB888);
  red.fill(QColor(220, 10, 10));
  for (int i = 0; i < 5; ++i)
  {
    ViewFrame f;
    f.image = red;
    f.has_stamp = true;
    f.age_at_convert = 0.05;
    f.converted_ns = steadyNs();
    f.bytes = 64 * 48 * 3;
    f.encoding = "rgb8";
    f.topic = window->imageTopic(0);
    window->showTopicFrame(0, f);
    QTest::qWait(100);
  }
  CameraView* view = window->cameraView(0);
  const QPixmap pm = view->pictureLabel()->pixmap(Qt::ReturnByValue);
  ASSERT_FALSE(pm.isNull());
  const QImage shown = pm.toImage();
  EXPECT_EQ(shown.pixelColor(shown.width() / 2, shown.height() / 2), QColor(220, 10, 10));
  EXPECT_TRUE(view->statusText().isEmpty()) << view->statusText().toStdString();
  EXPECT_GE(view->latencyMs(), 50.0);
  EXPECT_GT(view->fps(), 0.0);
  EXPECT_GT(view->kbps(), 0.0) << "bytes of the messages";
  EXPECT_TRUE(view->infoLabel()->text().contains("fps")) << view->infoLabel()->text().toStdString();
  EXPECT_TRUE(view->infoLabel()->text().contains("kbit/s")) << view->infoLabel()->text().toStdString();
  EXPECT_TRUE(waitQt([&] { return view->pictureLabel()->text() == "no video"; }, 5.0));
  EXPECT_EQ(view->statusText(), "no video");
  EXPECT_TRUE(view->pictureLabel()->pixmap(Qt::ReturnByValue).isNull());
  // Frames that cannot be shown say why.
  ViewFrame bad;
  bad.error = "32FC1: unsupported";
  bad.topic = window->imageTopic(1);
  window->showTopicFrame(1, bad);
  EXPECT_TRUE(window->cameraView(1)->statusText().contains("32FC1"))
      << window->cameraView(1)->statusText().toStdString();

  // A frame of the topic a view just left (converted before the switch reached the ROS
  // side, queued behind it) is not shown; one of the new topic is.
  CameraSource src = window->cameraSource(2);
  const QString old_topic = src.topic;
  src.topic = "/new/image_raw";
  window->setCameraSource(2, src);
  ViewFrame stale;
  stale.image = red;
  stale.topic = old_topic;
  window->showTopicFrame(2, stale);
  EXPECT_TRUE(window->cameraView(2)->pictureLabel()->pixmap(Qt::ReturnByValue).isNull())
      << "a frame of " << old_topic.toStdString() << " shown after the switch";
  stale.topic = "/new/image_raw";
  window->showTopicFrame(2, stale);
  EXPECT_FALSE(window->cameraView(2)->pictureLabel()->pixmap(Qt::ReturnByValue).isNull());
}

TEST_F(TeleopGui, MotorTableAndLinkIndicator)
{
  QVector<MotorRow> rows(2);
  rows[0].device_id = 8;
  rows[0].name = "right_track";
  rows[0].speed = 21607;
  rows[0].si = "+0.300 m/s";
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
  EXPECT_EQ(t->item(0, 8)->text(), "+0.300 m/s");
  EXPECT_EQ(t->item(1, 8)->text(), "") << "unknown: empty";
  window->showLink(true, "link up");
  EXPECT_TRUE(window->linkLabel()->text().startsWith("link: UP"));
  window->showLink(false, "link down: no telemetry for 1.2 s");
  EXPECT_TRUE(window->linkLabel()->text().startsWith("link: DOWN"));
  // The bridge keeps reporting DOWN for more than 3 s: its reason stays on the label
  // (it used to alternate with "no diagnostics", as if the bridge had gone quiet).
  for (int i = 0; i < 9; ++i)
  {
    window->showLink(false, "link down: no telemetry for 2 s");
    QTest::qWait(450);
    EXPECT_TRUE(window->linkLabel()->text().contains("no telemetry"))
        << i << ": " << window->linkLabel()->text().toStdString();
  }
  // Silence from the bridge for 3 s: that is said.
  EXPECT_TRUE(waitQt([&] { return window->linkLabel()->text().contains("no diagnostics"); }, 6.0))
      << window->linkLabel()->text().toStdString();
}

TEST_F(TeleopGui, ArmPanelHoldsKeysBarsAndHeadlight)
{
  namespace tj = servosila_engineer::teleop;
  std::vector<QVector<double>> joints;
  std::vector<int> gripper;
  std::vector<bool> light;
  QObject::connect(window.get(), &MainWindow::jointVelocitiesCommanded,
                   [&](const QVector<double>& v) { joints.push_back(v); });
  QObject::connect(window.get(), &MainWindow::gripperCommanded, [&](int d) { gripper.push_back(d); });
  QObject::connect(window.get(), &MainWindow::headlightRequested, [&](bool on) { light.push_back(on); });
  const double speed = window->arm().speed();

  // A held button: its joint at the panel's speed; let go: one zero.
  QTest::mousePress(window->jointButton(tj::Joint::kElbow, 1), Qt::LeftButton);
  ASSERT_EQ(joints.size(), 1u);
  ASSERT_EQ(joints[0].size(), 5);
  EXPECT_DOUBLE_EQ(joints[0][2], speed);
  EXPECT_EQ(joints[0][0], 0.0);
  QTest::mouseRelease(window->jointButton(tj::Joint::kElbow, 1), Qt::LeftButton);
  ASSERT_EQ(joints.size(), 2u);
  EXPECT_EQ(joints[1][2], 0.0);

  // Keys: Q turns the waist left (+), E right; J lowers the flippers; O opens.
  QTest::keyPress(window.get(), Qt::Key_Q);
  EXPECT_DOUBLE_EQ(joints.back()[0], speed);
  releaseKey(window.get(), Qt::Key_Q);
  EXPECT_EQ(joints.back()[0], 0.0);
  QTest::keyPress(window.get(), Qt::Key_J);
  EXPECT_DOUBLE_EQ(joints.back()[4], -speed);
  releaseKey(window.get(), Qt::Key_J);
  QTest::keyPress(window.get(), Qt::Key_O);
  ASSERT_FALSE(gripper.empty());
  EXPECT_EQ(gripper.back(), 1);
  releaseKey(window.get(), Qt::Key_O);
  EXPECT_EQ(gripper.back(), 0);
  EXPECT_TRUE(rec->sent.empty()) << "the arm keys never drive the tracks";

  // The bars: where each joint sits in its range; unknown stays grey.
  window->setJointRanges({{{-1.0, 1.0}, {0.0, 2.0}, {-3.0, 0.0}, {0.0, 3.0}, {-1.0, 4.0}}});
  window->showJoints(QVector<double>{0.0, 0.5, std::nan(""), 3.0, -1.0});
  EXPECT_EQ(window->jointBar(tj::Joint::kWaist)->value(), 500);
  EXPECT_EQ(window->jointBar(tj::Joint::kShoulder)->value(), 250);
  EXPECT_FALSE(window->jointBar(tj::Joint::kElbow)->isEnabled());
  EXPECT_EQ(window->jointBar(tj::Joint::kNeck)->value(), 1000);
  EXPECT_EQ(window->jointBar(tj::Joint::kFlippers)->value(), 0);
  EXPECT_EQ(window->jointAngle(tj::Joint::kShoulder)->text(), "+28.6 deg");

  // The headlight asks for the opposite of the bridge's state, by button or L.
  QTest::mouseClick(window->headlightButton(), Qt::LeftButton);
  ASSERT_EQ(light.size(), 1u);
  EXPECT_TRUE(light[0]);
  window->showHeadlight(true);
  EXPECT_TRUE(window->headlightButton()->text().contains("ON"));
  QTest::keyPress(window.get(), Qt::Key_L);
  ASSERT_EQ(light.size(), 2u);
  EXPECT_FALSE(light[1]);

  // The e-stop: a held joint gets its zero, and the panel moves nothing until re-armed.
  QTest::keyPress(window.get(), Qt::Key_R);
  QTest::keyPress(window.get(), Qt::Key_Escape);
  EXPECT_EQ(joints.back()[1], 0.0);
  const std::size_t n = joints.size();
  releaseKey(window.get(), Qt::Key_R);
  QTest::keyPress(window.get(), Qt::Key_T);
  QTest::qWait(300);
  EXPECT_EQ(joints.size(), n);
  EXPECT_FALSE(window->jointButton(tj::Joint::kWaist, 1)->isEnabled());
  releaseKey(window.get(), Qt::Key_T);
}

TEST_F(TeleopGui, AHeldKeyThroughXAutoRepeatUnderLoadNeverStops)
{
  // What X sends for a held key when Qt does not pair the auto-repeat (it happened
  // under Xvfb in 2 of 7 runs): a real release and a real press, about 30 times a
  // second. With both cores busy, W is held for 2 s this way: no zero may go out
  // until the last release, and then one must.
  std::atomic<bool> burn{true};
  std::vector<std::thread> burners;
  for (int i = 0; i < 2; ++i)
    burners.emplace_back(
        [&burn]
        {
          volatile double x = 0.0;
          while (burn)
            x = x + 1.0;
        });
  QTest::keyPress(window.get(), Qt::Key_W);
  ASSERT_FALSE(rec->sent.empty());
  QElapsedTimer held;
  held.start();
  while (held.elapsed() < 2000)
  {
    QTest::qWait(33);
    QTest::keyRelease(window.get(), Qt::Key_W);
    QTest::keyPress(window.get(), Qt::Key_W);
  }
  burn = false;
  for (auto& t : burners)
    t.join();
  for (const auto& s : rec->sent)
    EXPECT_DOUBLE_EQ(s.linear, 0.5) << "a stop at " << s.t << " while W was held";
  QTest::keyRelease(window.get(), Qt::Key_W);
  EXPECT_TRUE(waitQt([&] { return rec->sent.back().linear == 0.0; }, 2.0)) << "the real release did not stop";
}

namespace
{
// What the window asks the arm to do, with the Twists of the Recorder.
struct ArmRecorder
{
  std::vector<QVector<double>> joints;
  std::vector<int> gripper;
  explicit ArmRecorder(MainWindow* w)
  {
    QObject::connect(w, &MainWindow::jointVelocitiesCommanded,
                     [this](const QVector<double>& v) { joints.push_back(v); });
    QObject::connect(w, &MainWindow::gripperCommanded, [this](int d) { gripper.push_back(d); });
  }
};
bool allZero(const QVector<double>& v)
{
  return v.size() == 5 && std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0; });
}
// Another top-level window takes the keyboard (as alt-tab to another program would).
bool focusElsewhere(QWidget* other)
{
  other->resize(200, 100);
  other->show();
  other->activateWindow();
  return QTest::qWaitForWindowActive(other);
}
bool activate(QWidget* w)
{
  w->activateWindow();
  return QTest::qWaitForWindowActive(w);
}
}  // namespace

TEST_F(TeleopGui, FocusLostReleasesEveryKeyButtonAndTheJoystickWithOneZeroOfEach)
{
  ArmRecorder arm(window.get());
  ASSERT_TRUE(activate(window.get()));
  // W held, R held (shoulder), the gripper's open button held with the mouse, and
  // the joystick held too.
  QTest::keyPress(window.get(), Qt::Key_W);
  QTest::keyPress(window.get(), Qt::Key_R);
  QPushButton* open = window->gripperButton(1);
  QTest::mousePress(open, Qt::LeftButton);
  JoystickWidget* js = window->joystick();
  QTest::mousePress(js, Qt::LeftButton, Qt::NoModifier, QPoint(js->width() / 2, 5));
  QTest::qWait(250);
  ASSERT_GT(rec->sent.size(), 1u);
  ASSERT_DOUBLE_EQ(rec->sent.back().linear, 0.5);
  ASSERT_FALSE(arm.joints.empty());
  ASSERT_EQ(arm.gripper.back(), 1);
  const std::size_t twists = rec->sent.size(), joints = arm.joints.size(), grips = arm.gripper.size();
  QWidget other;
  ASSERT_TRUE(focusElsewhere(&other));
  ASSERT_EQ(rec->sent.size(), twists + 1) << "exactly one zero Twist";
  EXPECT_EQ(rec->sent.back().linear, 0.0);
  EXPECT_EQ(rec->sent.back().angular, 0.0);
  ASSERT_EQ(arm.joints.size(), joints + 1) << "exactly one zero of the joints";
  EXPECT_TRUE(allZero(arm.joints.back()));
  ASSERT_EQ(arm.gripper.size(), grips + 1);
  EXPECT_EQ(arm.gripper.back(), 0);
  EXPECT_FALSE(open->isDown());
  EXPECT_FALSE(js->held());
  EXPECT_EQ(js->position(), QPointF(0, 0)) << "re-centred";
  QTest::qWait(400);
  EXPECT_EQ(rec->sent.size(), twists + 1) << "silence after the zero";
  EXPECT_EQ(arm.joints.size(), joints + 1);
  // What comes late changes nothing: the releases (here: delivered to this window
  // anyway), the mouse dragged back over the button it still holds, its release,
  // the joystick dragged with its button still down.
  releaseKey(window.get(), Qt::Key_W);
  releaseKey(window.get(), Qt::Key_R);
  QMouseEvent back(QEvent::MouseMove, QPointF(open->rect().center()), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(open, &back);
  QTest::mouseRelease(open, Qt::LeftButton);
  QMouseEvent drag(QEvent::MouseMove, QPointF(js->width() / 2.0, 5.0), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(js, &drag);
  QTest::mouseRelease(js, Qt::LeftButton, Qt::NoModifier, QPoint(js->width() / 2, 5));
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), twists + 1);
  EXPECT_EQ(arm.joints.size(), joints + 1);
  EXPECT_EQ(arm.gripper.size(), grips + 1);
  // Back in the window: a new press drives.
  ASSERT_TRUE(activate(window.get()));
  QTest::keyPress(window.get(), Qt::Key_S);
  EXPECT_LT(rec->sent.back().linear, 0.0);
  releaseKey(window.get(), Qt::Key_S);
}

TEST_F(TeleopGui, FocusLostSendsItsZerosOnceEvenWhenNothingMoved)
{
  ArmRecorder arm(window.get());
  ASSERT_TRUE(activate(window.get()));
  ASSERT_TRUE(rec->sent.empty());
  // Deactivated and the application inactive (one loss, several events): one of each.
  QWidget other;
  ASSERT_TRUE(focusElsewhere(&other));
  QEvent deactivate(QEvent::WindowDeactivate);
  QApplication::sendEvent(window.get(), &deactivate);
  ASSERT_EQ(rec->sent.size(), 1u);
  EXPECT_EQ(rec->sent[0].linear, 0.0);
  ASSERT_EQ(arm.joints.size(), 1u);
  EXPECT_TRUE(allZero(arm.joints[0]));
  ASSERT_EQ(arm.gripper.size(), 1u);
  // Back, and lost again: one more of each.
  ASSERT_TRUE(activate(window.get()));
  ASSERT_TRUE(activate(&other));
  EXPECT_EQ(rec->sent.size(), 2u);
  EXPECT_EQ(arm.joints.size(), 2u);
  EXPECT_EQ(arm.gripper.size(), 2u);
  // E-stopped: the latch's zeros went out; focus loss adds nothing.
  ASSERT_TRUE(activate(window.get()));
  QTest::keyPress(window.get(), Qt::Key_Escape);
  const std::size_t n = rec->sent.size();
  ASSERT_TRUE(activate(&other));
  EXPECT_EQ(rec->sent.size(), n);
}

TEST_F(TeleopGui, AModalDialogOrMinimisingReleasesTheHeldKeys)
{
  ASSERT_TRUE(activate(window.get()));
  QTest::keyPress(window.get(), Qt::Key_W);
  QDialog dialog(window.get());
  dialog.setModal(true);
  dialog.show();
  ASSERT_TRUE(QTest::qWaitForWindowActive(&dialog));
  EXPECT_EQ(rec->sent.back().linear, 0.0) << "the dialog has the keyboard";
  const std::size_t n = rec->sent.size();
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), n);
  dialog.close();
  releaseKey(window.get(), Qt::Key_W);
  // Minimised while A is held.
  ASSERT_TRUE(activate(window.get()));
  QTest::keyPress(window.get(), Qt::Key_A);
  ASSERT_DOUBLE_EQ(rec->sent.back().angular, 1.0);
  window->showMinimized();
  EXPECT_TRUE(waitQt([&] { return rec->sent.back().angular == 0.0; }, 2.0));
  const std::size_t m = rec->sent.size();
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), m);
}

TEST_F(TeleopGui, AReleaseWaitingToCountIsForgottenOnFocusLoss)
{
  ASSERT_TRUE(activate(window.get()));
  // W pressed and released, and the focus lost before the release counted (30 ms).
  QTest::keyPress(window.get(), Qt::Key_W);
  QTest::keyRelease(window.get(), Qt::Key_W);
  QEvent deactivate(QEvent::WindowDeactivate);
  QApplication::sendEvent(window.get(), &deactivate);
  ASSERT_EQ(rec->sent.back().linear, 0.0);
  QEvent activated(QEvent::WindowActivate);
  QApplication::sendEvent(window.get(), &activated);
  // A real press right after: it drives (not taken for the pending release's repeat),
  // and the old release's timer does not stop it.
  QTest::keyPress(window.get(), Qt::Key_W);
  EXPECT_DOUBLE_EQ(rec->sent.back().linear, 0.5);
  const std::size_t pressed = rec->sent.size();
  QTest::qWait(150);
  for (std::size_t i = pressed - 1; i < rec->sent.size(); ++i)
    EXPECT_DOUBLE_EQ(rec->sent[i].linear, 0.5) << "still driving";
  releaseKey(window.get(), Qt::Key_W);
  EXPECT_EQ(rec->sent.back().linear, 0.0);
}

TEST_F(TeleopGui, AHeldKeyLetsGoWhenAnEditorTakesTheKeyboard)
{
  ASSERT_TRUE(activate(window.get()));
  QTest::keyPress(window.get(), Qt::Key_W);
  ASSERT_DOUBLE_EQ(rec->sent.back().linear, 0.5);
  QLineEdit* edit = window->cameraView(0)->sourceEdit()->lineEdit();
  QTest::mouseClick(edit, Qt::LeftButton);
  ASSERT_TRUE(edit->hasFocus());
  EXPECT_EQ(rec->sent.back().linear, 0.0) << "the release would have gone to the editor";
  const std::size_t n = rec->sent.size();
  QTest::keyRelease(edit, Qt::Key_W);
  QTest::qWait(300);
  EXPECT_EQ(rec->sent.size(), n);
}

TEST_F(TeleopGui, TheArmSpeedComesFromTheSettingsEvenAtTheSlidersMinimum)
{
  // 0.05 rad/s is the slider's minimum, where setValue changes nothing and emits no
  // signal: the arm must still move at 0.05, not at the default 0.3.
  QSettings().setValue("limits/arm", 0.05);
  MainWindow w;
  EXPECT_DOUBLE_EQ(w.arm().speed(), 0.05);
  QSettings().setValue("limits/arm", 0.6);
  MainWindow w2;
  EXPECT_DOUBLE_EQ(w2.arm().speed(), 0.6);
}

TEST_F(TeleopGui, SettingsPersist)
{
  window->linearSlider()->setValue(12);  // 0.60 m/s
  window->close();
  MainWindow again;
  EXPECT_DOUBLE_EQ(again.drive().maxLinear(), 0.6);
}

namespace
{

using servosila_test::freePort;

// A camera behind a real RTSP mount on loopback: while a client watches (the mount's
// ActiveFn), it pushes rgb8 frames, left half red and right half blue, stamped with
// the wall clock as a camera on the robot would.
class LoopbackCamera
{
public:
  /// auth_file: the server's (digest authentication), "" for none.
  explicit LoopbackCamera(const std::string& path, const std::string& auth_file = std::string()) : port_(freePort())
  {
    namespace st = servosila_engineer::stream;
    st::ServerConfig sc;
    sc.address = "127.0.0.1";
    sc.port = port_;
    sc.auth_file = auth_file;
    server_ = st::acquireServer(sc);
    mount_.reset(new st::RtspMount(server_, path, st::EncoderConfig{}, 4, [this](bool on) { active_ = on; }, {}));
    url_ = "rtsp://127.0.0.1:" + std::to_string(port_) + path;
    thread_ = std::thread([this] { loop(); });
  }
  ~LoopbackCamera()
  {
    running_ = false;
    thread_.join();
  }
  QString url() const { return QString::fromStdString(url_); }
  std::atomic<int> pushed_{0};

private:
  void loop()
  {
    constexpr std::uint32_t w = 160, h = 120;
    while (running_)
    {
      std::this_thread::sleep_for(std::chrono::milliseconds(33));
      if (!active_)
        continue;
      auto data = std::make_shared<std::vector<std::uint8_t>>(static_cast<std::size_t>(w) * h * 3);
      for (std::uint32_t y = 0; y < h; ++y)
        for (std::uint32_t x = 0; x < w; ++x)
        {
          std::uint8_t* p = data->data() + (static_cast<std::size_t>(y) * w + x) * 3;
          const bool left = x < w / 2;
          p[0] = left ? 210 : 30;
          p[1] = 30;
          p[2] = left ? 30 : 210;
        }
      servosila_engineer::stream::RawFrame f;
      f.data = data->data();
      f.size = data->size();
      f.width = w;
      f.height = h;
      f.step = w * 3;
      f.encoding = "rgb8";
      f.stamp_ns = static_cast<std::uint64_t>(
          std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
              .count());
      f.owner = data;
      mount_->push(f);
      ++pushed_;
    }
  }
  int port_;
  std::string url_;
  std::shared_ptr<servosila_engineer::stream::RtspServer> server_;
  std::unique_ptr<servosila_engineer::stream::RtspMount> mount_;
  std::atomic<bool> active_{false}, running_{true};
  std::thread thread_;
};

CameraSource rtspSource(const QString& url)
{
  CameraSource s;
  s.kind = CameraSource::Kind::kRtsp;
  s.url = url;
  return s;
}

}  // namespace

TEST_F(TeleopGui, GridShowsFourCameraViews)
{
  EXPECT_EQ(window->enlargedView(), -1);
  const char* topics[] = {"/front_zoom/image_raw", "/stereo/left/image_raw", "/stereo/right/image_raw",
                          "/rear/image_raw"};
  QPoint pos[kCameraViews];
  for (int i = 0; i < kCameraViews; ++i)
  {
    CameraView* v = window->cameraView(i);
    ASSERT_NE(v, nullptr);
    EXPECT_TRUE(v->isVisible()) << i;
    EXPECT_GT(v->width(), 200) << i;
    EXPECT_EQ(window->imageTopic(i), topics[i]) << "the default topics";
    EXPECT_EQ(v->sourceEdit()->currentText(), topics[i]);
    EXPECT_EQ(v->kindBox()->currentIndex(), 0) << "topics by default";
    EXPECT_EQ(v->statusText(), "no video");
    pos[i] = v->mapTo(window.get(), QPoint(0, 0));
  }
  // 2 x 2: 1 | 2 over 3 | 4.
  EXPECT_EQ(pos[0].y(), pos[1].y());
  EXPECT_EQ(pos[2].y(), pos[3].y());
  EXPECT_LT(pos[0].y(), pos[2].y());
  EXPECT_EQ(pos[0].x(), pos[2].x());
  EXPECT_EQ(pos[1].x(), pos[3].x());
  EXPECT_LT(pos[0].x(), pos[1].x());
  EXPECT_EQ(defaultRtspUrl(0, "robot"), "rtsp://robot:8554/front_zoom");
  EXPECT_EQ(defaultRtspUrl(1, "robot"), "rtsp://robot:8554/stereo/left");
  EXPECT_EQ(defaultRtspUrl(2, "robot"), "rtsp://robot:8554/stereo/right");
  EXPECT_EQ(defaultRtspUrl(3, "robot"), "rtsp://robot:8554/rear");
}

TEST_F(TeleopGui, KeysAndClicksEnlargeAViewAndRestoreTheGrid)
{
  const int grid_width = window->cameraView(1)->width();
  QTest::keyPress(window.get(), Qt::Key_2);
  releaseKey(window.get(), Qt::Key_2);
  QApplication::processEvents();
  EXPECT_EQ(window->enlargedView(), 1);
  for (int i = 0; i < kCameraViews; ++i)
    EXPECT_EQ(window->cameraView(i)->isVisible(), i == 1) << i;
  EXPECT_GT(window->cameraView(1)->width(), grid_width * 3 / 2) << "the view takes the whole grid";
  // The same key again: the grid.
  QTest::keyPress(window.get(), Qt::Key_2);
  releaseKey(window.get(), Qt::Key_2);
  QApplication::processEvents();
  EXPECT_EQ(window->enlargedView(), -1);
  for (int i = 0; i < kCameraViews; ++i)
    EXPECT_TRUE(window->cameraView(i)->isVisible()) << i;
  // Another key while one is enlarged shows that one.
  QTest::keyClick(window.get(), Qt::Key_3);
  EXPECT_EQ(window->enlargedView(), 2);
  QTest::keyClick(window.get(), Qt::Key_1);
  EXPECT_EQ(window->enlargedView(), 0);
  // Escape keeps meaning E-STOP, and leaves the views as they are.
  QTest::keyPress(window.get(), Qt::Key_Escape);
  EXPECT_TRUE(window->drive().emergencyStopped());
  EXPECT_EQ(window->enlargedView(), 0);
  QTest::keyClick(window.get(), Qt::Key_1);
  EXPECT_EQ(window->enlargedView(), -1);
  EXPECT_TRUE(rec->sent.size() <= 1u) << "the view keys do not drive (one zero from the e-stop)";
  // A click on a view, then a second click.
  QTest::mouseClick(window->cameraView(3)->pictureLabel(), Qt::LeftButton);
  QApplication::processEvents();
  EXPECT_EQ(window->enlargedView(), 3);
  EXPECT_FALSE(window->cameraView(0)->isVisible());
  EXPECT_TRUE(window->cameraView(3)->isVisible());
  QTest::mouseClick(window->cameraView(3)->pictureLabel(), Qt::LeftButton);
  QApplication::processEvents();
  EXPECT_EQ(window->enlargedView(), -1);
  for (int i = 0; i < kCameraViews; ++i)
    EXPECT_TRUE(window->cameraView(i)->isVisible()) << i;
}

TEST_F(TeleopGui, CameraSourcesPersistInQSettings)
{
  std::vector<std::pair<int, QString>> topics;
  QObject::connect(window.get(), &MainWindow::imageTopicChanged,
                   [&](int view, const QString& t) { topics.emplace_back(view, t); });
  // View 2 to RTSP through its selector: the default URL, on the ROS master's host.
  CameraView* v2 = window->cameraView(1);
  v2->kindBox()->setCurrentIndex(1);
  ASSERT_EQ(window->cameraSource(1).kind, CameraSource::Kind::kRtsp);
  EXPECT_EQ(window->cameraSource(1).url, defaultRtspUrl(1, rosMasterHost()));
  EXPECT_EQ(v2->sourceEdit()->currentText(), defaultRtspUrl(1, "127.0.0.2"));
  EXPECT_TRUE(window->imageTopic(1).isEmpty());
  ASSERT_FALSE(topics.empty());
  EXPECT_EQ(topics.back(), std::make_pair(1, QString())) << "the view's topic is unsubscribed";
  // ... and a URL typed in.
  const int port = freePort();  // nobody there
  const QString url = QString("rtsp://127.0.0.1:%1/stereo/left").arg(port);
  v2->sourceEdit()->setCurrentText(url);
  QTest::keyClick(v2->sourceEdit()->lineEdit(), Qt::Key_Return);
  EXPECT_EQ(window->cameraSource(1).url, url);
  // View 4: a topic typed in.
  CameraView* v4 = window->cameraView(3);
  v4->sourceEdit()->setCurrentText("/rear/image_color");
  QTest::keyClick(v4->sourceEdit()->lineEdit(), Qt::Key_Return);
  EXPECT_EQ(window->imageTopic(3), "/rear/image_color");
  EXPECT_EQ(topics.back(), std::make_pair(3, QString("/rear/image_color")));
  EXPECT_EQ(QSettings().value("cameras/2/source").toString(), "rtsp");
  EXPECT_EQ(QSettings().value("cameras/2/url").toString(), url);
  EXPECT_EQ(QSettings().value("cameras/4/topic").toString(), "/rear/image_color");
  window->close();
  window.reset();
  MainWindow again;
  EXPECT_EQ(again.cameraSource(1).kind, CameraSource::Kind::kRtsp);
  EXPECT_EQ(again.cameraSource(1).url, url);
  EXPECT_EQ(again.cameraView(1)->kindBox()->currentIndex(), 1);
  EXPECT_EQ(again.cameraView(1)->sourceEdit()->currentText(), url);
  EXPECT_TRUE(again.imageTopic(1).isEmpty());
  EXPECT_EQ(again.cameraSource(3).kind, CameraSource::Kind::kTopic);
  EXPECT_EQ(again.imageTopic(3), "/rear/image_color");
  EXPECT_EQ(again.cameraView(3)->sourceEdit()->currentText(), "/rear/image_color");
  EXPECT_EQ(again.imageTopic(0), "/front_zoom/image_raw") << "the others keep their defaults";
  // Back to its topic: the RTSP URL is kept for next time.
  again.cameraView(1)->kindBox()->setCurrentIndex(0);
  EXPECT_EQ(again.imageTopic(1), "/stereo/left/image_raw");
  EXPECT_EQ(QSettings().value("cameras/2/source").toString(), "topic");
  EXPECT_EQ(QSettings().value("cameras/2/url").toString(), url);
}

TEST_F(TeleopGui, RtspViewShowsTheStreamedPictureWithItsFigures)
{
  LoopbackCamera camera("/front_zoom");
  window->setCameraSource(0, rtspSource(camera.url()));
  CameraView* v = window->cameraView(0);
  EXPECT_TRUE(window->imageTopic(0).isEmpty());
  ASSERT_TRUE(waitQt([&] { return !v->pictureLabel()->pixmap(Qt::ReturnByValue).isNull() && v->fps() > 0.0; }, 30.0))
      << v->statusText().toStdString() << " / " << v->infoLabel()->text().toStdString();
  QTest::qWait(500);  // a few more frames for the figures
  const auto checkPicture = [&](const char* where)
  {
    const QImage shown = v->pictureLabel()->pixmap(Qt::ReturnByValue).toImage();
    ASSERT_FALSE(shown.isNull()) << where;
    const QColor l = shown.pixelColor(shown.width() / 4, shown.height() / 2);
    const QColor r = shown.pixelColor(shown.width() * 3 / 4, shown.height() / 2);
    EXPECT_GT(l.red(), 150) << where;
    EXPECT_LT(l.blue(), 90) << where;
    EXPECT_GT(r.blue(), 150) << where;
    EXPECT_LT(r.red(), 90) << where;
    EXPECT_LT(l.green(), 90) << where;
  };
  checkPicture("grid");
  EXPECT_TRUE(v->statusText().isEmpty()) << v->statusText().toStdString();
  EXPECT_EQ(v->feedState(), FeedState::kPlaying);
  EXPECT_GT(v->fps(), 0.0);
  EXPECT_GT(v->kbps(), 0.0) << "from the access units' bytes";
  EXPECT_GE(v->latencyMs(), 0.0) << "the capture stamp crossed the stream";
  const QString info = v->infoLabel()->text();
  EXPECT_TRUE(info.contains("fps")) << info.toStdString();
  EXPECT_TRUE(info.contains("latency")) << info.toStdString();
  EXPECT_TRUE(info.contains(" ms")) << info.toStdString();
  EXPECT_TRUE(info.contains("kbit/s")) << info.toStdString();
  // Enlarged, the picture is drawn again at the new size.
  const int small = v->pictureLabel()->pixmap(Qt::ReturnByValue).width();
  QTest::keyClick(window.get(), Qt::Key_1);
  EXPECT_TRUE(waitQt([&] { return v->pictureLabel()->pixmap(Qt::ReturnByValue).width() > small * 3 / 2; }, 5.0));
  checkPicture("enlarged");
  EXPECT_TRUE(rec->sent.empty()) << "a camera never drives";
  // The client goes before its server.
  CameraSource topic = window->cameraSource(0);
  topic.kind = CameraSource::Kind::kTopic;
  window->setCameraSource(0, topic);
  joinRetiredFeeds();
}

TEST_F(TeleopGui, RtspViewWithoutItsServerSaysReconnecting)
{
  const QString url = QString("rtsp://127.0.0.1:%1/stereo/right").arg(freePort());
  window->setCameraSource(2, rtspSource(url));
  CameraView* v = window->cameraView(2);
  EXPECT_EQ(v->statusText(), "connecting");
  EXPECT_TRUE(waitQt([&] { return v->statusText() == "reconnecting"; }, 20.0)) << v->statusText().toStdString();
  EXPECT_EQ(v->pictureLabel()->text(), "reconnecting");
  EXPECT_TRUE(v->pictureLabel()->pixmap(Qt::ReturnByValue).isNull());
  EXPECT_EQ(window->cameraView(3)->statusText(), "no video") << "a topic without frames";
  // Back to a topic: the receiver goes (in the background), the view says no video.
  CameraSource topic = window->cameraSource(2);
  topic.kind = CameraSource::Kind::kTopic;
  window->setCameraSource(2, topic);
  EXPECT_EQ(v->statusText(), "no video");
  QTest::qWait(1500);
  EXPECT_EQ(v->statusText(), "no video") << "nothing of the old receiver reaches the view";
}

namespace
{
// A file of one line, chmod mode.
std::string writeFile(const QTemporaryDir& dir, const char* name, const std::string& text, int mode)
{
  std::string path = dir.filePath(name).toStdString();
  FILE* f = std::fopen(path.c_str(), "w");
  EXPECT_NE(f, nullptr) << path;
  if (f)
  {
    std::fputs(text.c_str(), f);
    std::fclose(f);
  }
  EXPECT_EQ(::chmod(path.c_str(), static_cast<mode_t>(mode)), 0) << path;
  return path;
}

// Every value in the settings, and the settings file's bytes.
std::string allSettings()
{
  QSettings s;
  s.sync();
  std::string all;
  for (const QString& k : s.allKeys())
    all += k.toStdString() + "=" + s.value(k).toString().toStdString() + "\n";
  QFile file(s.fileName());
  if (file.open(QIODevice::ReadOnly))
    all += file.readAll().toStdString();
  return all;
}
}  // namespace

TEST_F(TeleopGui, RtspCredentialsComeFromTheAuthFileNeverFromTheUrlOrTheSettings)
{
  QTemporaryDir dir;
  ASSERT_TRUE(dir.isValid());
  const std::string password = "s3cret-Pw";
  const std::string server_auth = writeFile(dir, "server.auth", "op:" + password + "\n", 0600);
  LoopbackCamera camera("/front_zoom", server_auth);
  // The one shared parser's refusals come back with the file named.
  const std::string open_file = writeFile(dir, "open.auth", "op:" + password + "\n", 0644);
  const QString refused = window->setRtspAuthFile(QString::fromStdString(open_file));
  EXPECT_TRUE(refused.contains(QString::fromStdString(open_file))) << refused.toStdString();
  EXPECT_FALSE(refused.contains(QString::fromStdString(password))) << refused.toStdString();
  const QString missing = window->setRtspAuthFile(dir.filePath("missing.auth"));
  EXPECT_TRUE(missing.contains("missing.auth")) << missing.toStdString();
  const std::string client_auth = writeFile(dir, "client.auth", "# the operator\nop:" + password + "\n", 0600);
  EXPECT_EQ(window->setRtspAuthFile(QString::fromStdString(client_auth)), QString());

  // Credentials typed into the URL: removed, never stored; the view says where they belong.
  const QString with_password = QString("rtsp://op:%1@127.0.0.1:%2/front_zoom")
                                    .arg(QString::fromStdString(password))
                                    .arg(camera.url().section(':', 2).section('/', 0, 0));
  window->setCameraSource(0, rtspSource(with_password));
  CameraView* v = window->cameraView(0);
  EXPECT_EQ(window->cameraSource(0).url, camera.url());
  EXPECT_EQ(v->sourceEdit()->currentText(), camera.url());
  EXPECT_TRUE(v->infoLabel()->text().contains("auth file")) << v->infoLabel()->text().toStdString();
  // The server asks for digest authentication: a picture means the auth file's
  // credentials went to it (the URL no longer has any).
  ASSERT_TRUE(waitQt([&] { return !v->pictureLabel()->pixmap(Qt::ReturnByValue).isNull(); }, 30.0))
      << v->statusText().toStdString() << " / " << v->infoLabel()->text().toStdString();
  EXPECT_EQ(v->feedState(), FeedState::kPlaying);
  EXPECT_EQ(v->infoLabel()->text().toStdString().find(password), std::string::npos);

  const std::string settings = allSettings();
  EXPECT_NE(settings.find(camera.url().toStdString()), std::string::npos) << settings;
  EXPECT_EQ(settings.find(password), std::string::npos) << "the password reached QSettings:\n" << settings;
  EXPECT_EQ(settings.find("op@"), std::string::npos) << settings;
  window->close();  // saves every source again
  EXPECT_EQ(allSettings().find(password), std::string::npos);

  // Settings of an earlier version with a password in the URL: read, then stored without it.
  QSettings().setValue("cameras/2/source", "rtsp");
  QSettings().setValue("cameras/2/url", "rtsp://op:" + QString::fromStdString(password) + "@robot:8554/stereo/left");
  {
    MainWindow again;
    EXPECT_EQ(again.cameraSource(1).url, "rtsp://robot:8554/stereo/left");
  }
  EXPECT_EQ(allSettings().find(password), std::string::npos);
  CameraSource topic = window->cameraSource(0);
  topic.kind = CameraSource::Kind::kTopic;
  window->setCameraSource(0, topic);
  joinRetiredFeeds();
}

TEST(FeedMailbox, HoldsOneFrameTheNewestWithTheCountsOfTheDropped)
{
  FeedMailbox box;
  std::atomic<int> notified{0};
  QObject::connect(&box, &FeedMailbox::frameWaiting, [&] { ++notified; });
  // GStreamer's thread: five frames while the widget thread is busy elsewhere.
  std::thread decoder(
      [&box]
      {
        std::vector<std::uint8_t> rgb(4 * 2 * 3);
        for (int i = 1; i <= 5; ++i)
        {
          std::fill(rgb.begin(), rgb.end(), static_cast<std::uint8_t>(40 * i));
          servosila_engineer::stream::DecodedFrame f;
          f.rgb = rgb.data();
          f.width = 4;
          f.height = 2;
          f.step = 12;
          f.access_unit_bytes = static_cast<std::size_t>(100 * i);
          box.put(f);
        }
      });
  decoder.join();
  EXPECT_EQ(notified, 1) << "one signal for the frame waiting, however many replaced it";
  ViewFrame f;
  ASSERT_TRUE(box.take(&f));
  EXPECT_EQ(f.image.pixelColor(1, 1), QColor(200, 200, 200)) << "the newest frame";
  EXPECT_EQ(f.frames, 5);
  EXPECT_EQ(f.bytes, 1500) << "the dropped frames' bytes count for the bitrate";
  EXPECT_FALSE(box.take(&f)) << "at most one frame waits";
  box.close();
  servosila_engineer::stream::DecodedFrame late;
  std::vector<std::uint8_t> rgb(12, 0);
  late.rgb = rgb.data();
  late.width = 4;
  late.height = 1;
  late.step = 12;
  box.put(late);
  EXPECT_FALSE(box.take(&f)) << "nothing after close";
}

// Right after start-up, with no click: W drives, also when a child that takes text
// (a source editor) would have the keyboard.
TEST(TeleopGuiStartUp, KeysDriveWithoutAClick)
{
  for (const bool editor_first : {false, true})
  {
    QSettings().clear();
    MainWindow w;
    std::vector<double> sent;
    QObject::connect(&w, &MainWindow::velocityCommanded, [&](double l, double) { sent.push_back(l); });
    QLineEdit* edit = w.cameraView(0)->sourceEdit()->lineEdit();
    if (editor_first)
      edit->setFocus();
    const QString text = edit->text();
    w.show();
    ASSERT_TRUE(QTest::qWaitForWindowActive(&w));
    QTest::qWait(50);
    // Through the window system, to whichever widget has the keyboard.
    QTest::keyPress(w.windowHandle(), Qt::Key_W);
    ASSERT_FALSE(sent.empty()) << "editor first: " << editor_first << ", focus: "
                               << (QApplication::focusWidget() ? QApplication::focusWidget()->metaObject()->className()
                                                               : "none");
    EXPECT_DOUBLE_EQ(sent.back(), 0.5);
    releaseKey(w.windowHandle(), Qt::Key_W);
    EXPECT_DOUBLE_EQ(sent.back(), 0.0);
    EXPECT_EQ(edit->text(), text) << "no W typed into the topic";
    QTest::keyClick(w.windowHandle(), Qt::Key_2);
    EXPECT_EQ(w.enlargedView(), 1);
    QTest::keyClick(w.windowHandle(), Qt::Key_2);
    // A click in an editor: the keys are text there (and never drive) ...
    const std::size_t n = sent.size();
    QTest::mouseClick(edit, Qt::LeftButton);
    edit->selectAll();
    for (const char c : std::string("/sw2"))
      QTest::keyClick(w.windowHandle(), c);
    EXPECT_EQ(edit->text(), "/sw2");
    EXPECT_EQ(sent.size(), n) << "typing does not drive";
    EXPECT_EQ(w.enlargedView(), -1) << "nor enlarge";
    // ... until Enter takes the topic and gives the keys back to driving.
    QTest::keyClick(w.windowHandle(), Qt::Key_Return);
    EXPECT_EQ(w.imageTopic(0), "/sw2");
    QTest::keyPress(w.windowHandle(), Qt::Key_W);
    EXPECT_EQ(sent.size(), n + 1);
    releaseKey(w.windowHandle(), Qt::Key_W);
    w.close();
  }
}

// --- The views' rectification (rectifier.h) ---------------------------------------------
namespace
{
using servosila_engineer::gui::CameraCalibration;

// A camera of w x h: focal f (fy 1 % more), the principal point a little off centre,
// R = I, P = K.
CameraCalibration calibration(const std::string& model, int w, int h, double f, const std::vector<double>& D)
{
  CameraCalibration c;
  c.width = w;
  c.height = h;
  c.distortion_model = model;
  c.D = D;
  const double cx = (w - 1) / 2.0 + 3.0, cy = (h - 1) / 2.0 - 2.0;
  c.K = {f, 0, cx, 0, f * 1.01, cy, 0, 0, 1};
  c.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  c.P = {f, 0, cx, 0, 0, f * 1.01, cy, 0, 0, 0, 1, 0};
  return c;
}

CameraCalibration plumbBob(int w = 640, int h = 480)
{
  return calibration("plumb_bob", w, h, 420.0 * w / 640, {-0.28, 0.08, 0.0008, -0.0006, -0.01});
}

// Where ideal (rectified) pixels are in the distorted image: their rays through P
// (R = I), projected with K and D (cv::projectPoints, or cv::fisheye's).
std::vector<cv::Point2d> distort(const CameraCalibration& c, const std::vector<cv::Point2d>& ideal)
{
  std::vector<cv::Point3d> rays;
  for (const auto& p : ideal)
    rays.emplace_back((p.x - c.P[2]) / c.P[0], (p.y - c.P[6]) / c.P[5], 1.0);
  const cv::Matx33d K(c.K.data());
  const cv::Vec3d zero(0, 0, 0);
  std::vector<cv::Point2d> out;
  if (c.distortion_model == "equidistant")
    cv::fisheye::projectPoints(rays, out, zero, zero, K, c.D);
  else
    cv::projectPoints(rays, zero, zero, K, c.D, out);
  return out;
}

// The ideal lines' places across them: y of the horizontal ones, x of the vertical.
std::vector<double> linePlaces(int extent)
{
  std::vector<double> at;
  for (const double f : {0.2, 0.35, 0.5, 0.65, 0.8})
    at.push_back(f * extent + 0.3);
  return at;
}

// How far a polyline bows from the chord of its ends.
double bow(const std::vector<cv::Point2d>& p)
{
  const cv::Point2d a = p.front(), d = p.back() - p.front();
  double most = 0.0;
  for (const auto& q : p)
    most = std::max(most, std::abs(d.x * (q.y - a.y) - d.y * (q.x - a.x)) / std::hypot(d.x, d.y));
  return most;
}

// The camera's picture of straight lines (horizontal or vertical ones), drawn where
// its distortion puts them; *bowed: how far the most curved of them bows.
cv::Mat distortedLines(const CameraCalibration& c, bool horizontal, double* bowed)
{
  cv::Mat img(c.height, c.width, CV_8UC3, cv::Scalar::all(0));
  *bowed = 0.0;
  const int along = horizontal ? c.width : c.height;
  for (const double at : linePlaces(horizontal ? c.height : c.width))
  {
    std::vector<cv::Point2d> ideal;
    for (double s = 0.05 * along; s <= 0.95 * along; s += 1.0)
      ideal.push_back(horizontal ? cv::Point2d(s, at) : cv::Point2d(at, s));
    const std::vector<cv::Point2d> d = distort(c, ideal);
    *bowed = std::max(*bowed, bow(d));
    std::vector<cv::Point> fixed;  // 4 bits of sub-pixel
    for (const auto& p : d)
      fixed.emplace_back(static_cast<int>(std::lround(p.x * 16)), static_cast<int>(std::lround(p.y * 16)));
    cv::polylines(img, fixed, false, cv::Scalar::all(255), 2, cv::LINE_AA, 4);
  }
  return img;
}

QImage toQImage(const cv::Mat& rgb)
{
  return QImage(rgb.data, rgb.cols, rgb.rows, static_cast<int>(rgb.step), QImage::Format_RGB888).copy();
}

cv::Mat toMat(const QImage& img)
{
  const QImage rgb = img.convertToFormat(QImage::Format_RGB888);
  return cv::Mat(rgb.height(), rgb.width(), CV_8UC3, const_cast<uchar*>(rgb.constBits()),
                 static_cast<std::size_t>(rgb.bytesPerLine()))
      .clone();
}

// Each line's centre across it (the centroid within 6 px of `at`), every 4th pixel
// along its middle 70 %: (along, across).
std::vector<std::vector<cv::Point2d>> lineCentres(const cv::Mat& img, bool horizontal, const std::vector<double>& at)
{
  std::vector<std::vector<cv::Point2d>> lines;
  const int along = horizontal ? img.cols : img.rows;
  for (const double a : at)
  {
    std::vector<cv::Point2d> centres;
    for (int s = static_cast<int>(0.15 * along); s <= static_cast<int>(0.85 * along); s += 4)
    {
      double mass = 0.0, moment = 0.0;
      for (int k = static_cast<int>(std::lround(a)) - 6; k <= static_cast<int>(std::lround(a)) + 6; ++k)
      {
        const double v = horizontal ? img.at<cv::Vec3b>(k, s)[0] : img.at<cv::Vec3b>(s, k)[0];
        mass += v;
        moment += v * k;
      }
      if (mass > 100.0)
        centres.emplace_back(s, moment / mass);
    }
    lines.push_back(centres);
  }
  return lines;
}

struct Straightness
{
  double residual = 0.0;  // largest, from each line's own straight fit (px)
  double offset = 0.0;    // largest, from where the line should be (px)
  std::size_t samples = 0;
};

Straightness straightness(const std::vector<std::vector<cv::Point2d>>& lines, const std::vector<double>& at)
{
  Straightness r;
  for (std::size_t i = 0; i < lines.size(); ++i)
  {
    const auto& c = lines[i];
    r.samples += c.size();
    if (c.size() < 2)
      continue;
    // across = a + b along, least squares
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const auto& p : c)
    {
      n += 1;
      sx += p.x;
      sy += p.y;
      sxx += p.x * p.x;
      sxy += p.x * p.y;
    }
    const double b = (n * sxy - sx * sy) / (n * sxx - sx * sx), a = (sy - b * sx) / n;
    for (const auto& p : c)
    {
      r.residual = std::max(r.residual, std::abs(p.y - (a + b * p.x)));
      r.offset = std::max(r.offset, std::abs(p.y - at[i]));
    }
  }
  return r;
}

}  // namespace

TEST(Rectifier, StraightensTheLinesOfPlumbBobRationalAndEquidistantCameras)
{
  const CameraCalibration cameras[] = {
      plumbBob(),
      calibration("rational_polynomial", 640, 480, 420.0, {-0.25, 0.05, 0.0005, -0.0004, 0.0, 0.02, 0.01, 0.0}),
      calibration("equidistant", 640, 480, 300.0, {0.03, -0.01, 0.004, -0.001}),
  };
  for (const CameraCalibration& c : cameras)
  {
    Rectifier r;
    r.setEnabled(true);
    r.setCalibration(c);
    for (const bool horizontal : {true, false})
    {
      double bowed = 0.0;
      const cv::Mat raw = distortedLines(c, horizontal, &bowed);
      EXPECT_GT(bowed, 3.0) << c.distortion_model << ": the camera's lines bow";
      QString note;
      const QImage rect = r.apply(toQImage(raw), &note);
      EXPECT_EQ(note, "rectified");
      const std::vector<double> at = linePlaces(horizontal ? c.height : c.width);
      const Straightness s = straightness(lineCentres(toMat(rect), horizontal, at), at);
      EXPECT_GT(s.samples, 5u * 60u) << c.distortion_model;
      EXPECT_LT(s.residual, 0.5) << c.distortion_model << (horizontal ? " horizontal" : " vertical");
      EXPECT_LT(s.offset, 0.5) << c.distortion_model << (horizontal ? " horizontal" : " vertical");
      std::printf("%-19s %-10s: raw bow %5.1f px; rectified: residual %.3f px, offset %.3f px (%zu samples)\n",
                  c.distortion_model.c_str(), horizontal ? "horizontal" : "vertical", bowed, s.residual, s.offset,
                  s.samples);
    }
    EXPECT_EQ(r.mapBuilds(), 1) << "the maps of one calibration and size are built once";
    r.setCalibration(c);  // each camera_info again
    QString note;
    r.apply(toQImage(cv::Mat(c.height, c.width, CV_8UC3, cv::Scalar::all(9))), &note);
    EXPECT_EQ(r.mapBuilds(), 1) << "the same calibration again keeps them";
    r.apply(toQImage(cv::Mat(c.height / 2, c.width / 2, CV_8UC3, cv::Scalar::all(9))), &note);
    EXPECT_EQ(r.mapBuilds(), 2) << "another frame size builds its own";
    CameraCalibration other = c;
    other.K[2] += 1.0;
    r.setCalibration(other);
    r.apply(toQImage(cv::Mat(c.height / 2, c.width / 2, CV_8UC3, cv::Scalar::all(9))), &note);
    EXPECT_EQ(r.mapBuilds(), 3) << "another calibration too";
  }
}

TEST(Rectifier, ADownscaledStreamIsRectifiedWithTheCalibrationScaled)
{
  // front_zoom: calibrated at 1280x720, streamed at 960x540.
  const CameraCalibration c = plumbBob(1280, 720);
  const CameraCalibration s = scaledCalibration(c, 960, 540);
  EXPECT_DOUBLE_EQ(s.K[0], 0.75 * c.K[0]);
  EXPECT_DOUBLE_EQ(s.K[2], (c.K[2] + 0.5) * 0.75 - 0.5);
  EXPECT_DOUBLE_EQ(s.P[6], (c.P[6] + 0.5) * 0.75 - 0.5);
  EXPECT_EQ(s.D, c.D);
  EXPECT_EQ(s.width, 960);
  for (const bool horizontal : {true, false})
  {
    double bowed = 0.0;
    const cv::Mat big = distortedLines(c, horizontal, &bowed);
    cv::Mat small, rect_big, expected;
    cv::resize(big, small, cv::Size(960, 540), 0, 0, cv::INTER_AREA);
    Rectifier streamed, full;
    for (Rectifier* r : {&streamed, &full})
    {
      r->setEnabled(true);
      r->setCalibration(c);
    }
    QString note;
    const cv::Mat rect_small = toMat(streamed.apply(toQImage(small), &note));
    EXPECT_EQ(note, "rectified (calibrated at 1280x720)");
    rect_big = toMat(full.apply(toQImage(big), &note));
    cv::resize(rect_big, expected, cv::Size(960, 540), 0, 0, cv::INTER_AREA);
    std::vector<double> at;
    for (const double a : linePlaces(horizontal ? 720 : 1280))
      at.push_back((a + 0.5) * 0.75 - 0.5);
    const auto got = lineCentres(rect_small, horizontal, at), want = lineCentres(expected, horizontal, at);
    ASSERT_EQ(got.size(), want.size());
    double most = 0.0;
    std::size_t compared = 0;
    for (std::size_t i = 0; i < got.size(); ++i)
      for (const auto& g : got[i])
        for (const auto& w : want[i])
          if (w.x == g.x)
          {
            most = std::max(most, std::abs(g.y - w.y));
            ++compared;
          }
    EXPECT_GT(compared, 5u * 80u);
    EXPECT_LT(most, 1.0) << "rectified at 960x540 vs at 1280x720 then resized";
    const Straightness st = straightness(got, at);
    EXPECT_LT(st.residual, 0.5);
    EXPECT_LT(st.offset, 1.0);
    std::printf(
        "960x540 of 1280x720 %-10s: raw bow %5.1f px; vs rectify-then-resize %.3f px; residual %.3f px, "
        "offset %.3f px\n",
        horizontal ? "horizontal" : "vertical", 0.75 * bowed, most, st.residual, st.offset);
  }
}

TEST(Rectifier, AnUncalibratedCameraPassesItsFramesThroughAndSaysSo)
{
  double bowed = 0.0;
  const QImage frame = toQImage(distortedLines(plumbBob(), true, &bowed));
  Rectifier r;
  QString note = "x";
  EXPECT_EQ(r.apply(frame, &note), frame) << "off";
  EXPECT_TRUE(note.isEmpty());
  r.setEnabled(true);
  EXPECT_EQ(r.apply(frame, &note), frame);
  EXPECT_EQ(note, "no camera_info yet");
  CameraCalibration uncalibrated;  // K zero: what an uncalibrated driver publishes
  uncalibrated.width = 640;
  uncalibrated.height = 480;
  uncalibrated.distortion_model = "plumb_bob";
  r.setCalibration(uncalibrated);
  EXPECT_EQ(r.apply(frame, &note), frame);
  EXPECT_EQ(note, "uncalibrated: not rectified");
  CameraCalibration odd = plumbBob();
  odd.distortion_model = "kannala_brandt";
  r.setCalibration(odd);
  EXPECT_EQ(r.apply(frame, &note), frame);
  EXPECT_EQ(note, "distortion model 'kannala_brandt': not rectified");
  r.setCalibration(plumbBob());
  EXPECT_NE(r.apply(frame, &note), frame);
  EXPECT_EQ(note, "rectified");
  r.clearCalibration();  // another camera
  EXPECT_EQ(r.apply(frame, &note), frame);
  EXPECT_EQ(note, "no camera_info yet");

  // The view shows the frame as it is, never black, and says why.
  CameraView v(0, "front_zoom");
  v.resize(400, 320);
  v.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&v));
  ViewFrame f;
  f.image = frame;
  f.converted_ns = steadyNs();
  f.encoding = "rgb8";
  f.rectification = "uncalibrated: not rectified";
  v.showFrame(f);
  EXPECT_TRUE(v.infoLabel()->text().endsWith("rgb8, uncalibrated: not rectified"))
      << v.infoLabel()->text().toStdString();
  EXPECT_EQ(v.shownImage(), frame);
  EXPECT_FALSE(v.pictureLabel()->pixmap(Qt::ReturnByValue).isNull());
  EXPECT_GT(cv::sum(toMat(v.pictureLabel()->pixmap(Qt::ReturnByValue).toImage()))[0], 0.0) << "not black";
  f.rectification.clear();  // the toggle off
  v.showFrame(f);
  EXPECT_FALSE(v.infoLabel()->text().contains("rectified")) << v.infoLabel()->text().toStdString();
}

TEST(FeedMailbox, RectifiesInTheDecodersThread)
{
  const CameraCalibration c = plumbBob();
  double bowed = 0.0;
  const cv::Mat raw = distortedLines(c, true, &bowed);
  auto rectifier = std::make_shared<Rectifier>();
  rectifier->setEnabled(true);
  FeedMailbox box;
  box.setRectifier(rectifier);
  const auto decode = [&]
  {
    std::thread decoder(
        [&]
        {
          servosila_engineer::stream::DecodedFrame f;
          f.rgb = raw.data;
          f.width = static_cast<std::uint32_t>(raw.cols);
          f.height = static_cast<std::uint32_t>(raw.rows);
          f.step = static_cast<std::uint32_t>(raw.step);
          box.put(f);
        });
    decoder.join();
    ViewFrame f;
    EXPECT_TRUE(box.take(&f));
    return f;
  };
  ViewFrame f = decode();
  EXPECT_EQ(f.rectification, "no camera_info yet");
  EXPECT_EQ(f.image, toQImage(raw)) << "as decoded";
  EXPECT_NE(f.image.constBits(), raw.data) << "a copy, not the decoder's buffer";
  rectifier->setCalibration(c);
  f = decode();
  EXPECT_EQ(f.rectification, "rectified");
  const std::vector<double> at = linePlaces(c.height);
  const Straightness s = straightness(lineCentres(toMat(f.image), true, at), at);
  EXPECT_LT(s.residual, 0.5);
  EXPECT_LT(s.offset, 0.5);
  rectifier->setEnabled(false);
  f = decode();
  EXPECT_TRUE(f.rectification.isEmpty());
  EXPECT_EQ(f.image, toQImage(raw));
}

TEST_F(TeleopGui, TheRectifiedTogglePersistsAndAsksForTheCamerasCameraInfo)
{
  std::vector<std::pair<int, QString>> infos;
  QObject::connect(window.get(), &MainWindow::cameraInfoTopicChanged,
                   [&](int view, const QString& t) { infos.emplace_back(view, t); });
  for (int i = 0; i < kCameraViews; ++i)
  {
    EXPECT_FALSE(window->rectified(i)) << "off by default";
    EXPECT_FALSE(window->cameraView(i)->rectifyBox()->isChecked());
    EXPECT_TRUE(window->cameraInfoTopic(i).isEmpty());
  }
  QCheckBox* box = window->cameraView(0)->rectifyBox();
  QTest::mouseClick(box, Qt::LeftButton, {}, QPoint(4, box->height() / 2));
  EXPECT_TRUE(window->rectified(0));
  EXPECT_TRUE(window->rectifier(0)->enabled());
  ASSERT_EQ(infos.size(), 1u);
  EXPECT_EQ(infos.back(), std::make_pair(0, QString("/front_zoom/camera_info")));
  EXPECT_EQ(QSettings().value("cameras/1/rectified").toBool(), true);
  // The same camera over RTSP: the same camera_info (its mount is its namespace).
  window->cameraView(0)->kindBox()->setCurrentIndex(1);
  EXPECT_EQ(window->cameraInfoTopic(0), "/front_zoom/camera_info");
  EXPECT_EQ(infos.size(), 1u) << "nothing to resubscribe";
  // A stereo camera over RTSP, rectified.
  window->cameraView(1)->kindBox()->setCurrentIndex(1);
  window->setRectified(1, true);
  EXPECT_TRUE(window->cameraView(1)->rectifyBox()->isChecked());
  EXPECT_EQ(infos.back(), std::make_pair(1, QString("/stereo/left/camera_info")));
  // Another topic for view 1: its camera_info.
  window->cameraView(0)->kindBox()->setCurrentIndex(0);
  CameraSource grasp = window->cameraSource(0);
  grasp.topic = "/grasp/image_raw";
  window->setCameraSource(0, grasp);
  EXPECT_EQ(infos.back(), std::make_pair(0, QString("/grasp/camera_info")));
  QTest::mouseClick(box, Qt::LeftButton, {}, QPoint(4, box->height() / 2));
  EXPECT_EQ(infos.back(), std::make_pair(0, QString())) << "off: unsubscribed";
  EXPECT_FALSE(window->rectifier(0)->enabled());
  window->close();
  window.reset();
  MainWindow again;
  EXPECT_FALSE(again.rectified(0));
  EXPECT_TRUE(again.rectified(1));
  EXPECT_TRUE(again.cameraView(1)->rectifyBox()->isChecked());
  EXPECT_EQ(again.cameraInfoTopic(1), "/stereo/left/camera_info");
}

TEST(CameraInfoTopic, BesideTheTopicOrByTheMountsCamera)
{
  auto topic = [](const QString& t)
  {
    CameraSource s;
    s.topic = t;
    return cameraInfoTopic(s);
  };
  auto rtsp = [](const QString& url)
  {
    CameraSource s;
    s.kind = CameraSource::Kind::kRtsp;
    s.url = url;
    return cameraInfoTopic(s);
  };
  EXPECT_EQ(topic("/front_zoom/image_raw"), "/front_zoom/camera_info");
  EXPECT_EQ(topic(" /operator/stereo/left/image_raw "), "/operator/stereo/left/camera_info");
  EXPECT_EQ(topic("image_raw"), "camera_info");
  EXPECT_EQ(topic(""), "");
  for (int i = 0; i < kCameraViews; ++i)
    EXPECT_EQ(rtsp(defaultRtspUrl(i, "robot")), topic(defaultCameraTopic(i)));
  EXPECT_EQ(rtsp("rtsp://robot:8554/front_zoom"), "/front_zoom/camera_info");
  EXPECT_EQ(rtsp("rtsp://robot:8554/stereo_left"), "/stereo/left/camera_info");
  EXPECT_EQ(rtsp("rtsp://robot:8554/stereo_right"), "/stereo/right/camera_info");
  EXPECT_EQ(rtsp("rtsp://robot:8554/rear/"), "/rear/camera_info");
  EXPECT_EQ(rtsp("rtsp://user:pw@robot:8554/stereo/right"), "/stereo/right/camera_info");
  EXPECT_EQ(rtsp("rtsp://robot:8554"), "");
}

int main(int argc, char** argv)
{
  // Headless, and a configuration of its own.
  setenv("QT_QPA_PLATFORM", "offscreen", 0);
  const char* tmp = std::getenv("TMPDIR");
  setenv("XDG_CONFIG_HOME", (std::string(tmp ? tmp : "/tmp") + "/servosila_gui_test_config").c_str(), 1);
  // The default RTSP URLs' host (nobody serves there: loopback, connection refused).
  setenv("ROS_MASTER_URI", "http://127.0.0.2:11311", 1);
  QApplication app(argc, argv);
  QApplication::setOrganizationName("servosila_engineer");
  QApplication::setApplicationName("teleop_gui_test");
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
