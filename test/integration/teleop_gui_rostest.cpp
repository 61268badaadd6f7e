// rostest: the GUI's window with its ROS side (RosLink in its own thread), on Qt's
// offscreen platform, against the real teleop bridge and mock robot over UDP and
// sim_camera's images (test/integration/teleop_gui.test). QTest presses the keys; the
// test reads what arrives on the GUI's cmd_vel topic, and what the window shows of
// telemetry, link and cameras (sim_camera's topic in two of the four views). Also:
// the E-STOP against no bridge ("E-STOP NOT CONFIRMED") and against a bridge of the
// test's own (its ~release), the heartbeat, and the teleop_gui executable in a real
// X server (Xvfb): W held, another window takes the focus, the mock's tracks stop.
// The views' rectification: a topic of the test's own with its camera_info shown as it
// is, then rectified (the toggle on) as image_geometry rectifies it; the GUI's scaling
// the same as scaledCameraInfo, its rectification as image_geometry's.
// The GUI's topics are its defaults (gui_vel ...: the bridge's "gui" source), unless
// the test node's ~cmd_vel_topic, ~joint_topic or ~gripper_topic say otherwise.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <QApplication>
#include <QComboBox>
#include <QLabel>
#include <QLineEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QTableWidget>
#include <QTest>
#include <QThread>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

#include <fcntl.h>
#include <poll.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <limits>
#include <thread>

#include <geometry_msgs/Twist.h>
#include <image_geometry/pinhole_camera_model.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int8.h>
#include <std_srvs/Trigger.h>
#include <opencv2/imgproc.hpp>

#include "servosila_engineer/Telemetry.h"

#include "servosila_engineer/gui/main_window.h"
#include "servosila_engineer/gui/rectifier.h"
#include "servosila_engineer/gui/ros_link.h"
#include "servosila_engineer/ros/camera_info_scaling.h"
#include "servosila_test/wait_for.h"
#include "servosila_test/wait_qt.h"

extern char** environ;

using namespace servosila_engineer::gui;

namespace
{
struct Received
{
  double t;
  double linear, angular;
};

// The GUI's topics in these tests: LinkTopics' defaults, or the test node's parameters.
LinkTopics testTopics()
{
  ros::NodeHandle pnh("~");
  LinkTopics t;
  t.cmd_vel = pnh.param<std::string>("cmd_vel_topic", "/gui_vel");
  t.joint = pnh.param<std::string>("joint_topic", "");
  t.gripper = pnh.param<std::string>("gripper_topic", "");
  t.telemetry = "/telemetry";
  return resolved(t);
}

// Where the counter process writes what it receives on the GUI's cmd_vel.
std::string counterFile()
{
  const char* tmp = std::getenv("TMPDIR");
  return std::string(tmp ? tmp : "/tmp") + "/servosila_gui_cmd_vel_" + std::to_string(getpid()) + ".csv";
}

class TeleopGuiRos : public ::testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    window_ = new MainWindow();
    link_ = new RosLink(testTopics());
    thread_ = new QThread();
    link_->moveToThread(thread_);
    // Deleted in its thread as it ends (its timers are that thread's).
    QObject::connect(thread_, &QThread::finished, link_, &QObject::deleteLater);
    thread_->start();
    connectWindow(window_, link_);
    window_->show();
    // What reaches /cmd_vel is counted by a subscriber in a process of its own (this
    // binary again, --count-cmd-vel): in this process roscpp could connect the GUI's
    // publisher to a subscriber both intra-process and over TCP, and deliver each
    // message twice.
    file_ = counterFile();
    std::remove(file_.c_str());
    std::vector<std::string> args{"/proc/self/exe", "--count-cmd-vel", file_, link_->topics().cmd_vel,
                                  "__name:=gui_cmd_vel_counter"};
    std::vector<char*> argv;
    for (auto& a : args)
      argv.push_back(&a[0]);
    argv.push_back(nullptr);
    posix_spawn(&counter_, "/proc/self/exe", nullptr, nullptr, argv.data(), environ);
  }
  static void TearDownTestSuite()
  {
    if (counter_ > 0)
    {
      kill(counter_, SIGINT);
      waitpid(counter_, nullptr, 0);
    }
    std::remove(file_.c_str());
    window_->close();
    thread_->quit();
    thread_->wait();
    link_ = nullptr;
    delete thread_;
    delete window_;
  }
  void SetUp() override
  {
    ASSERT_GT(counter_, 0) << "the counter process did not start";
    // The counter writes "ready" once the GUI's publisher is connected to it.
    ASSERT_TRUE(waitQt([&] { return readCounter(true).ready; }, 30.0)) << "the counter never connected";
    skip_ = readCounter(true).rows.size();  // what earlier tests sent
  }

  template <typename F>
  static bool waitQt(F cond, double seconds)
  {
    return servosila_test::waitQt(cond, seconds);
  }
  struct Counted
  {
    bool ready = false;
    std::vector<Received> rows;
  };
  static Counted readCounter(bool all = false)
  {
    Counted c;
    std::ifstream f(file_);
    std::string line;
    while (std::getline(f, line))
    {
      if (f.eof())
        break;  // a line still being written
      if (line == "ready")
      {
        c.ready = true;
        continue;
      }
      Received r{};
      if (std::sscanf(line.c_str(), "%lf,%lf,%lf", &r.t, &r.linear, &r.angular) == 3)
        c.rows.push_back(r);
    }
    (void)all;
    return c;
  }
  // Every Twist the counter received since this test began, none merged.
  std::vector<Received> received()
  {
    std::vector<Received> rows = readCounter().rows;
    rows.erase(rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>(std::min(skip_, rows.size())));
    return rows;
  }
  static MainWindow* window_;
  static RosLink* link_;
  static QThread* thread_;
  static pid_t counter_;
  static std::string file_;
  std::size_t skip_ = 0;
};

pid_t TeleopGuiRos::counter_ = -1;
std::string TeleopGuiRos::file_;
MainWindow* TeleopGuiRos::window_ = nullptr;
RosLink* TeleopGuiRos::link_ = nullptr;
QThread* TeleopGuiRos::thread_ = nullptr;

}  // namespace

TEST_F(TeleopGuiRos, KeysReachCmdVelAt10HzThenOneZero)
{
  // Three counts that must agree: what the window asked for, what RosLink published,
  // and what a subscriber in another process received.
  std::size_t asked = 0;
  const auto c = QObject::connect(window_, &MainWindow::velocityCommanded, [&](double, double) { ++asked; });
  const std::uint64_t published0 = link_->velocityPublished();
  QTest::keyPress(window_, Qt::Key_W);
  ASSERT_TRUE(waitQt([&] { return !received().empty(); }, 2.0)) << "no Twist on " << link_->topics().cmd_vel;
  EXPECT_DOUBLE_EQ(received().front().linear, 0.5);
  // The bridge's active_source, shown under the E-STOP: the GUI's keys own the robot.
  if (link_->topics().cmd_vel == "gui_vel")
  {
    EXPECT_TRUE(waitQt([&] { return window_->sourceLabel()->text() == "active source: gui"; }, 1.0))
        << window_->sourceLabel()->text().toStdString();
  }
  QTest::qWait(1000);
  QTest::keyRelease(window_, Qt::Key_W);
  ASSERT_TRUE(waitQt([&] { return received().back().linear == 0.0; }, 2.0));
  const auto during = received();
  // 1 s of holding: the press and about 10 republished, then the zero.
  EXPECT_GE(during.size(), 10u);
  EXPECT_LE(during.size(), 14u);
  QTest::qWait(600);
  EXPECT_EQ(received().size(), during.size()) << "one zero, then silence";
  QObject::disconnect(c);
  EXPECT_EQ(link_->velocityPublished() - published0, asked) << "RosLink published what the window asked, once each";
  EXPECT_EQ(received().size(), asked) << "each Twist arrived once";
}

TEST_F(TeleopGuiRos, EmergencyStopSendsOneZeroAndThenNothing)
{
  QTest::keyPress(window_, Qt::Key_A);
  ASSERT_TRUE(waitQt([&] { return !received().empty(); }, 2.0));
  EXPECT_DOUBLE_EQ(received().back().angular, 1.0);
  QTest::keyPress(window_, Qt::Key_Escape);
  ASSERT_TRUE(waitQt([&] { return received().back().angular == 0.0; }, 2.0));
  const std::size_t n = received().size();
  QTest::keyPress(window_, Qt::Key_W);
  QTest::qWait(800);
  EXPECT_EQ(received().size(), n) << "latched";
  QTest::keyRelease(window_, Qt::Key_W);
  QTest::keyRelease(window_, Qt::Key_A);
  // Re-armed through the bridge's ~release (after the guard's second since the engage).
  QTest::qWait(400);
  QTest::mouseClick(window_->rearmButton(), Qt::LeftButton);
  EXPECT_TRUE(waitQt([&] { return !window_->drive().emergencyStopped(); }, 5.0))
      << window_->estopButton()->text().toStdString() << " / " << window_->estopStatus()->text().toStdString();
  QTest::qWait(300);
  EXPECT_EQ(received().size(), n) << "a release moves nothing";
}

// The E-STOP is the bridge's: Escape engages it for every source (the bridge's
// latched e_stop_state says so, and the window shows it confirmed), a click on the
// latched E-STOP keeps it engaged, and the Re-arm button calls the bridge's ~release.
TEST_F(TeleopGuiRos, EmergencyStopIsTheBridges)
{
  ros::NodeHandle nh;
  std::mutex m;
  int state = -1;
  ros::Subscriber s = nh.subscribe<std_msgs::Bool>(siblingTopic(link_->topics().cmd_vel, "e_stop_state"), 10,
                                                   [&](const std_msgs::Bool::ConstPtr& b)
                                                   {
                                                     std::lock_guard<std::mutex> l(m);
                                                     state = b->data ? 1 : 0;
                                                   });
  auto bridge = [&]
  {
    std::lock_guard<std::mutex> l(m);
    return state;
  };
  ASSERT_TRUE(waitQt([&] { return bridge() == 0; }, 10.0)) << "no e_stop_state from the bridge";
  QTest::keyPress(window_, Qt::Key_Escape);
  EXPECT_TRUE(window_->estopButton()->text().contains("LATCHED"));  // the window's own latch, at once
  EXPECT_TRUE(waitQt([&] { return bridge() == 1; }, 5.0)) << "Escape did not engage the bridge's e-stop";
  EXPECT_TRUE(waitQt([&] { return window_->estopButton()->text() == "E-STOP LATCHED"; }, 5.0))
      << "not confirmed: " << window_->estopButton()->text().toStdString();
  const std::uint64_t calls = link_->releaseCalls();
  QTest::qWait(1100);  // a re-arm within a second of the engage does not release
  QTest::mouseClick(window_->estopButton(), Qt::LeftButton);
  QTest::qWait(300);
  EXPECT_EQ(link_->releaseCalls(), calls) << "a click on the latched E-STOP called ~release";
  EXPECT_EQ(bridge(), 1);
  QTest::qWait(1100);
  QTest::mouseClick(window_->rearmButton(), Qt::LeftButton);
  // (counted in the link's thread, which the click reaches queued)
  EXPECT_TRUE(waitQt([&] { return link_->releaseCalls() == calls + 1; }, 2.0)) << link_->releaseCalls() - calls;
  EXPECT_TRUE(waitQt([&] { return bridge() == 0; }, 5.0)) << "the click did not release the bridge's e-stop";
  EXPECT_TRUE(waitQt([&] { return window_->estopButton()->text() == "E-STOP"; }, 5.0))
      << window_->estopButton()->text().toStdString() << " / " << window_->estopStatus()->text().toStdString();
  EXPECT_FALSE(window_->drive().emergencyStopped());
  // Engaged elsewhere (here: this test, as move_base's operator would), the window
  // shows it latched, and its Re-arm releases it through ~release too.
  ros::Publisher p = nh.advertise<std_msgs::Bool>(siblingTopic(link_->topics().cmd_vel, "e_stop"), 1, true);
  std_msgs::Bool on;
  on.data = true;
  p.publish(on);
  EXPECT_TRUE(waitQt([&] { return window_->estopButton()->text().contains("at the bridge"); }, 5.0))
      << window_->estopButton()->text().toStdString();
  EXPECT_TRUE(window_->drive().emergencyStopped()) << "the bridge's e-stop latches the window's controls";
  QTest::mouseClick(window_->rearmButton(), Qt::LeftButton);
  EXPECT_TRUE(waitQt([&] { return bridge() == 0; }, 5.0));
  EXPECT_TRUE(waitQt([&] { return !window_->drive().emergencyStopped(); }, 5.0));
  // The bridge holds, after a release, a source heard within its timeout (0.5 s; here
  // the window's zeros as the e-stop engaged elsewhere) until it sends a stop or goes
  // quiet: the next test's held R would be held back all along.
  QTest::qWait(600);
}

TEST_F(TeleopGuiRos, TelemetryLinkAndCameraReachTheWindow)
{
  // The mock robot's 10 motors through the bridge's telemetry topic.
  ASSERT_TRUE(waitQt([&] { return window_->motorTable()->rowCount() > 0; }, 10.0));
  QTableWidget* t = window_->motorTable();
  bool right_track = false;
  for (int r = 0; r < t->rowCount(); ++r)
    right_track = right_track || (t->item(r, 1) && t->item(r, 1)->text() == "right_track");
  EXPECT_TRUE(right_track);
  // Degrees beside the raw counts, from the bridge's joint_states: the mock's elbow
  // starts at 63000 counts, 0 deg in the lab's range; the tracks in m/s.
  auto cell = [&](const char* name, int column)
  {
    for (int r = 0; r < t->rowCount(); ++r)
      if (t->item(r, 1) && t->item(r, 1)->text() == name && t->item(r, column))
        return t->item(r, column)->text();
    return QString();
  };
  EXPECT_TRUE(waitQt([&] { return cell("elbow", 8).endsWith("deg"); }, 10.0)) << cell("elbow", 8).toStdString();
  EXPECT_EQ(cell("elbow", 4), "63000") << "nothing moves the elbow in this test";
  EXPECT_EQ(cell("elbow", 8), "0.0 deg");
  EXPECT_TRUE(cell("right_track", 8).endsWith("m/s")) << cell("right_track", 8).toStdString();
  // The bridge's diagnostics: link up.
  EXPECT_TRUE(waitQt([&] { return window_->linkLabel()->text().startsWith("link: UP"); }, 10.0))
      << window_->linkLabel()->text().toStdString();
  // A camera topic typed into view 1, and the same topic chosen for view 4: both
  // show sim_camera's image, with their figures (the bytes of the messages).
  CameraView* v = window_->cameraView(0);
  v->sourceEdit()->setCurrentText("/grasp/image_raw");
  QTest::keyClick(v->sourceEdit()->lineEdit(), Qt::Key_Return);
  EXPECT_EQ(window_->imageTopic(0), "/grasp/image_raw");
  CameraSource rear = window_->cameraSource(3);
  rear.topic = "/grasp/image_raw";
  window_->setCameraSource(3, rear);
  for (CameraView* view : {v, window_->cameraView(3)})
  {
    EXPECT_TRUE(
        waitQt([&] { return !view->pictureLabel()->pixmap(Qt::ReturnByValue).isNull() && view->fps() > 0.0; }, 15.0))
        << view->index() << ": " << view->statusText().toStdString();
    EXPECT_GT(view->kbps(), 0.0);
    EXPECT_TRUE(view->infoLabel()->text().contains("fps")) << view->infoLabel()->text().toStdString();
  }
  EXPECT_EQ(window_->cameraView(1)->statusText(), "no video") << "no stereo camera in this test";
}

TEST_F(TeleopGuiRos, ArmPanelMovesTheMocksShoulderAndTheHeadlight)
{
  namespace tj = servosila_engineer::teleop;
  // The shoulder's angle comes from the bridge's joint_states (the mock's encoder).
  QLabel* angle = window_->jointAngle(tj::Joint::kShoulder);
  ASSERT_TRUE(waitQt([&] { return angle->text().endsWith(" deg") && !angle->text().startsWith("?"); }, 10.0))
      << angle->text().toStdString();
  EXPECT_TRUE(window_->jointBar(tj::Joint::kShoulder)->isEnabled());
  const double before = angle->text().split(' ')[0].toDouble();
  // R held: shoulder up (+) through joint_velocity_cmd, the bridge, the mock and back.
  QTest::keyPress(window_, Qt::Key_R);
  EXPECT_TRUE(waitQt([&] { return angle->text().split(' ')[0].toDouble() > before + 2.0; }, 10.0))
      << before << " -> " << angle->text().toStdString();
  QTest::keyRelease(window_, Qt::Key_R);
  // Let go: it stops (two readings 0.5 s apart agree once the zero has arrived).
  QString last;
  EXPECT_TRUE(waitQt(
      [&]
      {
        const QString now = angle->text();
        QTest::qWait(500);
        const bool still = angle->text() == now;
        last = now;
        return still;
      },
      10.0))
      << "the shoulder kept moving: " << last.toStdString();
  // The headlight: the button asks the bridge, which pulses it; the button shows the
  // bridge's headlight_state.
  ASSERT_FALSE(window_->headlightButton()->text().contains("ON"));
  QTest::mouseClick(window_->headlightButton(), Qt::LeftButton);
  EXPECT_TRUE(waitQt([&] { return window_->headlightButton()->text().contains("ON"); }, 10.0))
      << window_->headlightButton()->text().toStdString();
  QTest::keyClick(window_, Qt::Key_L);
  EXPECT_TRUE(waitQt([&] { return window_->headlightButton()->text().contains("off"); }, 10.0))
      << window_->headlightButton()->text().toStdString();
}

namespace
{
// A window and its link, for a namespace of their own ("/ns" -> /ns/gui_vel, its
// bridge /ns/teleop_bridge), as teleop_gui's main puts them together.
struct Station
{
  MainWindow window;
  RosLink* link;
  QThread thread;
  explicit Station(const std::string& ns)
  {
    LinkTopics t;
    t.cmd_vel = ns + "/gui_vel";
    t.telemetry = ns + "/telemetry";
    link = new RosLink(t);
    link->moveToThread(&thread);
    QObject::connect(&thread, &QThread::finished, link, &QObject::deleteLater);
    thread.start();
    connectWindow(&window, link);
    window.show();
  }
  ~Station()
  {
    window.close();
    thread.quit();
    thread.wait();
  }
};

// Wall times of a topic's messages, kept by the spinner's threads.
struct Stamps
{
  std::mutex mutex;
  std::vector<double> t;
  void add()
  {
    std::lock_guard<std::mutex> l(mutex);
    t.push_back(ros::WallTime::now().toSec());
  }
  std::vector<double> get()
  {
    std::lock_guard<std::mutex> l(mutex);
    return t;
  }
  std::size_t countIn(double from, double to)
  {
    std::size_t n = 0;
    for (double x : get())
      n += x >= from && x <= to;
    return n;
  }
};

double wallNow()
{
  return ros::WallTime::now().toSec();
}

}  // namespace

namespace
{
// A bridge's e-stop side for a namespace: its latched e_stop_state, and a ~release
// that takes a second to answer, refusing until `grant` (then it says false). While
// `hang`, it takes the call and answers only once hang is cleared (or after 30 s).
struct TestBridge
{
  std::atomic<int> calls{0};
  std::atomic<bool> grant{false};
  std::mutex hang_mutex;
  std::condition_variable hang_cv;
  bool hang = false;  // under hang_mutex
  ros::Publisher state;
  ros::ServiceServer release;
  explicit TestBridge(const std::string& ns)
  {
    ros::NodeHandle nh;
    state = nh.advertise<std_msgs::Bool>(ns + "/e_stop_state", 1, true);
    release = nh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
        ns + "/teleop_bridge/release",
        [this](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
        {
          ++calls;
          {
            std::unique_lock<std::mutex> l(hang_mutex);
            hang_cv.wait_for(l, std::chrono::seconds(30), [this] { return !hang; });
          }
          std::this_thread::sleep_for(std::chrono::seconds(1));
          res.success = grant;
          res.message = grant ? "e-stop released" : "refused by the test's bridge";
          if (grant)
            publishState(false);
          return true;
        });
  }
  void publishState(bool engaged)
  {
    std_msgs::Bool b;
    b.data = engaged;
    state.publish(b);
  }
  ~TestBridge() { setHang(false); }  // a test that failed early leaves none hanging
  void setHang(bool h)
  {
    {
      std::lock_guard<std::mutex> l(hang_mutex);
      hang = h;
    }
    hang_cv.notify_all();
  }
};

}  // namespace

// No bridge in the GUI's namespace: the E-STOP is re-sent every 0.1 s and the button
// says "E-STOP NOT CONFIRMED" in red. Then a bridge of the test's own confirms, and
// the re-arm calls its ~release off the widget thread: refused (latched, with the
// reason shown), then granted (released, nothing moves).
TEST(TeleopGuiStation, EStopNotConfirmedWithoutABridgeAndItsReArmCallsRelease)
{
  ros::NodeHandle nh;
  Station st("/no_bridge");
  std::atomic<int> trues{0};
  ros::Subscriber e_stop = nh.subscribe<std_msgs::Bool>("/no_bridge/e_stop", 100,
                                                        [&](const std_msgs::Bool::ConstPtr& m)
                                                        {
                                                          if (m->data)
                                                            ++trues;
                                                        });
  Stamps twists;
  ros::Subscriber cmd = nh.subscribe<geometry_msgs::Twist>(
      "/no_bridge/gui_vel", 100, [&](const geometry_msgs::Twist::ConstPtr&) { twists.add(); });
  ASSERT_TRUE(
      servosila_test::waitQt([&] { return e_stop.getNumPublishers() > 0 && cmd.getNumPublishers() > 0; }, 15.0));
  QPushButton* button = st.window.estopButton();
  QTest::mouseClick(button, Qt::LeftButton);
  EXPECT_TRUE(button->text().contains("LATCHED")) << "at once: " << button->text().toStdString();
  ASSERT_TRUE(servosila_test::waitQt([&] { return button->text() == "E-STOP NOT CONFIRMED"; }, 3.0))
      << button->text().toStdString();
  EXPECT_TRUE(button->styleSheet().contains("color: #d01010")) << "in red: " << button->styleSheet().toStdString();
  const int sent = trues;
  QTest::qWait(1000);
  EXPECT_GE(trues - sent, 5) << "re-sent every 0.1 s until confirmed";
  EXPECT_EQ(button->text(), "E-STOP NOT CONFIRMED") << "until confirmed";

  // A bridge of the test's own: its latched e_stop_state, and a ~release that takes
  // a second to answer.
  TestBridge bridge("/no_bridge");
  bridge.publishState(true);
  ASSERT_TRUE(servosila_test::waitQt([&] { return button->text() == "E-STOP LATCHED"; }, 5.0))
      << button->text().toStdString();
  QTest::qWait(200);
  const int confirmed = trues;
  QTest::qWait(500);
  EXPECT_EQ(trues, confirmed) << "confirmed: no more re-sending";
  QTest::qWait(500);  // the re-arm's guard: a second since the last engage
  QPushButton* rearm = st.window.rearmButton();
  QElapsedTimer click;
  click.start();
  QTest::mouseClick(rearm, Qt::LeftButton);
  EXPECT_LT(click.elapsed(), 300) << "the widget thread does not wait for ~release";
  EXPECT_TRUE(button->text().contains("releasing")) << button->text().toStdString();
  ASSERT_TRUE(
      servosila_test::waitQt([&] { return st.window.estopStatus()->text().contains("refused by the test"); }, 10.0))
      << st.window.estopStatus()->text().toStdString();
  EXPECT_EQ(bridge.calls, 1);
  EXPECT_TRUE(button->text().contains("LATCHED")) << "a failed release stays latched";
  EXPECT_TRUE(st.window.drive().emergencyStopped());
  // Granted: released, and a release moves nothing by itself.
  bridge.grant = true;
  const double released_at = wallNow();
  QTest::mouseClick(rearm, Qt::LeftButton);
  ASSERT_TRUE(servosila_test::waitQt([&] { return button->text() == "E-STOP"; }, 10.0))
      << button->text().toStdString() << " / " << st.window.estopStatus()->text().toStdString();
  EXPECT_EQ(bridge.calls, 2);
  EXPECT_FALSE(st.window.drive().emergencyStopped());
  EXPECT_TRUE(st.window.estopStatus()->text().isEmpty()) << st.window.estopStatus()->text().toStdString();
  QTest::qWait(300);
  EXPECT_EQ(twists.countIn(released_at, wallNow()), 0u) << "nothing published by the release";
}

// A bridge that takes the ~release call and never answers: after 3 s the window says
// so ("no answer from <service> within 3 s") and stays latched, its re-arm on offer
// again; a re-arm while that call still hangs is refused at once (at most one call
// waits on the bridge), and the late answer changes nothing. Then a granted release.
TEST(TeleopGuiStation, AReleaseThatNeverAnswersTimesOutAfter3sAndStaysLatched)
{
  Station st("/hung_bridge");
  TestBridge bridge("/hung_bridge");
  bridge.setHang(true);
  bridge.publishState(true);  // engaged by another source: no guard on the re-arm
  QPushButton* button = st.window.estopButton();
  QPushButton* rearm = st.window.rearmButton();
  QLabel* status = st.window.estopStatus();
  ASSERT_TRUE(servosila_test::waitQt([&] { return button->text().contains("at the bridge"); }, 15.0))
      << button->text().toStdString();
  ASSERT_TRUE(rearm->isEnabled());
  QElapsedTimer asked;
  asked.start();
  QTest::mouseClick(rearm, Qt::LeftButton);
  EXPECT_TRUE(button->text().contains("releasing")) << button->text().toStdString();
  ASSERT_TRUE(servosila_test::waitQt([&] { return status->text().contains("no answer from"); }, 8.0))
      << "still " << button->text().toStdString() << " / " << status->text().toStdString();
  EXPECT_GE(asked.elapsed(), 2900);
  EXPECT_LT(asked.elapsed(), 4500);
  EXPECT_EQ(status->text(), "release failed: no answer from /hung_bridge/teleop_bridge/release within 3 s");
  EXPECT_TRUE(button->text().contains("LATCHED")) << button->text().toStdString();
  EXPECT_FALSE(button->text().contains("releasing")) << button->text().toStdString();
  EXPECT_TRUE(st.window.drive().emergencyStopped());
  EXPECT_TRUE(rearm->isEnabled()) << "it may be asked again";
  EXPECT_EQ(bridge.calls, 1) << "the bridge took the call";
  // Again while that call still hangs: refused at once, no second call.
  QTest::mouseClick(rearm, Qt::LeftButton);
  ASSERT_TRUE(servosila_test::waitQt([&] { return status->text().contains("has not returned"); }, 2.0))
      << status->text().toStdString();
  EXPECT_TRUE(button->text().contains("LATCHED")) << button->text().toStdString();
  EXPECT_EQ(bridge.calls, 1);
  EXPECT_EQ(st.link->releaseCalls(), 1u);
  // The bridge answers the first call at last (a refusal, a second later): dropped.
  bridge.setHang(false);
  QTest::qWait(1800);
  EXPECT_FALSE(status->text().contains("refused by the test")) << "the late answer was taken";
  EXPECT_TRUE(button->text().contains("LATCHED")) << button->text().toStdString();
  // A bridge that answers again: granted, released.
  bridge.grant = true;
  QTest::mouseClick(rearm, Qt::LeftButton);
  ASSERT_TRUE(servosila_test::waitQt([&] { return button->text() == "E-STOP"; }, 10.0))
      << button->text().toStdString() << " / " << status->text().toStdString();
  EXPECT_EQ(bridge.calls, 2);
  EXPECT_TRUE(status->text().isEmpty()) << status->text().toStdString();
}

// The heartbeat: off until the bridge's ~e_stop_heartbeat_timeout is set (read again
// every few seconds), then a false on e_stop at least every half timeout, driven by
// the window's clock: the window frozen, the heartbeat stops.
TEST(TeleopGuiStation, HeartbeatFollowsTheBridgesParameterAndStopsWithTheWindow)
{
  const std::string param = "/hb/teleop_bridge/e_stop_heartbeat_timeout";
  ros::param::del(param);
  ros::NodeHandle nh;
  Station st("/hb");
  Stamps beats;
  std::atomic<int> trues{0};
  ros::Subscriber sub = nh.subscribe<std_msgs::Bool>("/hb/e_stop", 100,
                                                     [&](const std_msgs::Bool::ConstPtr& m)
                                                     {
                                                       if (m->data)
                                                         ++trues;
                                                       else
                                                         beats.add();
                                                     });
  ASSERT_TRUE(servosila_test::waitQt([&] { return sub.getNumPublishers() > 0; }, 15.0));
  QTest::qWait(1000);
  EXPECT_TRUE(beats.get().empty()) << "no heartbeat unless the bridge asks for one";
  ros::param::set(param, 0.4);
  ASSERT_TRUE(servosila_test::waitQt([&] { return !beats.get().empty(); }, 8.0)) << "the parameter was not re-read";
  const double from = wallNow();
  QTest::qWait(1500);
  const double to = wallNow();
  std::vector<double> in;
  for (double t : beats.get())
    if (t >= from && t <= to)
      in.push_back(t);
  ASSERT_GE(in.size(), 7u);
  double gap = in.front() - from;
  for (std::size_t i = 1; i < in.size(); ++i)
    gap = std::max(gap, in[i] - in[i - 1]);
  EXPECT_LT(gap, 0.2) << "at least every half timeout";
  // The window frozen for a second (its thread busy): silence on e_stop.
  const double freeze = wallNow();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const double thaw = wallNow();
  QTest::qWait(500);
  EXPECT_EQ(beats.countIn(freeze + 0.15, thaw), 0u) << "a frozen window must go silent";
  EXPECT_GE(beats.countIn(thaw, wallNow()), 2u) << "and it resumes";
  EXPECT_EQ(trues, 0) << "a heartbeat never engages";
  ros::param::set(param, 0.0);
  EXPECT_TRUE(servosila_test::waitQt([&] { return beats.countIn(wallNow() - 0.6, wallNow()) == 0; }, 8.0))
      << "the heartbeat did not stop with the parameter";
  ros::param::del(param);
}

namespace
{
// The environment with some variables replaced ("NAME=value").
std::vector<std::string> environmentWith(const std::vector<std::string>& set)
{
  std::vector<std::string> env = set;
  for (char** e = environ; *e; ++e)
  {
    const std::string v(*e);
    bool replaced = false;
    for (const std::string& s : set)
      replaced = replaced || v.compare(0, s.find('=') + 1, s, 0, s.find('=') + 1) == 0;
    if (!replaced)
      env.push_back(v);
  }
  return env;
}

std::vector<char*> pointers(std::vector<std::string>& v)
{
  std::vector<char*> p;
  for (auto& s : v)
    p.push_back(&s[0]);
  p.push_back(nullptr);
  return p;
}

// Starts a program (found on PATH); stdout to out_fd if >= 0. -1 if it did not start.
pid_t spawn(std::vector<std::string> args, std::vector<std::string> env, int out_fd = -1, int extra_fd = -1)
{
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (out_fd >= 0)
    posix_spawn_file_actions_adddup2(&fa, out_fd, 1);
  if (extra_fd >= 0)
    posix_spawn_file_actions_adddup2(&fa, extra_fd, 3);
  std::vector<char*> argv = pointers(args), envp = pointers(env);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// Reads fd until EOF or `seconds`.
std::string readAll(int fd, double seconds)
{
  std::string out;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < end)
  {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 50) <= 0)
      continue;
    char buf[256];
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0)
      break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

// Runs a program to its end (at most `seconds`); its stdout, trimmed.
std::string run(const std::vector<std::string>& args, const std::vector<std::string>& env, double seconds = 20.0)
{
  int fd[2];
  if (pipe2(fd, O_CLOEXEC) != 0)
    return std::string();
  const pid_t pid = spawn(args, env, fd[1]);
  close(fd[1]);
  std::string out = pid > 0 ? readAll(fd[0], seconds) : std::string();
  close(fd[0]);
  if (pid > 0)
  {
    kill(pid, SIGTERM);  // (gone already, unless it overran)
    waitpid(pid, nullptr, 0);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' '))
    out.pop_back();
  return out;
}

void stop(pid_t pid)
{
  if (pid <= 0)
    return;
  kill(pid, SIGTERM);
  for (int i = 0; i < 400 && waitpid(pid, nullptr, WNOHANG) != pid; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  if (kill(pid, 0) == 0)
  {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
}

// Xvfb on a free display (it picks the number: -displayfd).
class XServer
{
public:
  std::string start()
  {
    int fd[2];
    if (pipe2(fd, O_CLOEXEC) != 0)
      return "pipe2 failed";
    pid_ = spawn({"Xvfb", "-displayfd", "3", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"}, environmentWith({}),
                 -1, fd[1]);
    close(fd[1]);
    const std::string n = pid_ > 0 ? readLine(fd[0]) : std::string();
    close(fd[0]);
    if (pid_ <= 0)
      return "Xvfb did not start (scripts/setup installs xvfb)";
    if (n.empty())
      return "Xvfb gave no display number";
    display_ = ":" + n;
    return std::string();
  }
  ~XServer() { stop(pid_); }
  const std::string& display() const { return display_; }

private:
  static std::string readLine(int fd)
  {
    std::string s;
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(20.0);
    while (ros::WallTime::now() < end && s.find('\n') == std::string::npos)
    {
      pollfd p{fd, POLLIN, 0};
      char c[16];
      ssize_t n = 0;
      if (poll(&p, 1, 50) > 0 && (n = read(fd, c, sizeof c)) <= 0)
        break;
      s.append(c, static_cast<std::size_t>(std::max<ssize_t>(n, 0)));
    }
    return s.substr(0, s.find('\n'));
  }
  pid_t pid_ = -1;
  std::string display_;
};

// The tracks' speeds (device ids 8 and 9) in the bridge's telemetry, with wall times.
struct Tracks
{
  struct Sample
  {
    double t;
    int right, left;
  };
  std::mutex mutex;
  std::vector<Sample> samples;
  void add(const servosila_engineer::Telemetry::ConstPtr& m)
  {
    Sample s{wallNow(), 0, 0};
    bool seen = false;
    for (const auto& motor : m->motors)
    {
      if (motor.device_id == 8)
        s.right = motor.speed;
      if (motor.device_id == 9)
        s.left = motor.speed;
      seen = seen || motor.device_id == 8 || motor.device_id == 9;
    }
    std::lock_guard<std::mutex> l(mutex);
    if (seen)
      samples.push_back(s);
  }
  std::vector<Sample> since(double t)
  {
    std::lock_guard<std::mutex> l(mutex);
    std::vector<Sample> out;
    for (const Sample& s : samples)
      if (s.t >= t)
        out.push_back(s);
    return out;
  }
};

// What the GUI published on its topics, with wall times.
struct GuiOutput
{
  std::mutex mutex;
  std::vector<std::pair<double, double>> linear;     // (t, linear.x)
  std::vector<std::pair<double, bool>> joints_zero;  // (t, all five zero)
  std::vector<std::pair<double, int>> gripper;
  ros::Subscriber cmd, joints, grip;
  explicit GuiOutput(const LinkTopics& t)
  {
    ros::NodeHandle nh;
    cmd = nh.subscribe<geometry_msgs::Twist>(t.cmd_vel, 100,
                                             [this](const geometry_msgs::Twist::ConstPtr& m)
                                             {
                                               std::lock_guard<std::mutex> l(mutex);
                                               linear.emplace_back(wallNow(), m->linear.x);
                                             });
    joints = nh.subscribe<sensor_msgs::JointState>(
        t.joint, 100,
        [this](const sensor_msgs::JointState::ConstPtr& m)
        {
          const bool zero = m->velocity.size() == 5 &&
                            std::all_of(m->velocity.begin(), m->velocity.end(), [](double v) { return v == 0.0; });
          std::lock_guard<std::mutex> l(mutex);
          joints_zero.emplace_back(wallNow(), zero);
        });
    grip = nh.subscribe<std_msgs::Int8>(t.gripper, 100,
                                        [this](const std_msgs::Int8::ConstPtr& m)
                                        {
                                          std::lock_guard<std::mutex> l(mutex);
                                          gripper.emplace_back(wallNow(), m->data);
                                        });
  }
  bool connected() const
  {
    return cmd.getNumPublishers() > 0 && joints.getNumPublishers() > 0 && grip.getNumPublishers() > 0;
  }
  template <typename T>
  static std::size_t countSince(const std::vector<T>& v, double t)
  {
    std::size_t n = 0;
    for (const auto& x : v)
      n += x.first >= t;
    return n;
  }
  // Since t: exactly one zero Twist, the last one; one zero of the joints; one 0 for
  // the gripper.
  void expectOneZeroOfEachSince(double t)
  {
    std::lock_guard<std::mutex> l(mutex);
    ASSERT_FALSE(linear.empty());
    EXPECT_EQ(linear.back().second, 0.0);
    std::size_t zeros = 0;
    for (const auto& m : linear)
      zeros += m.first >= t && m.second == 0.0;
    EXPECT_EQ(zeros, 1u) << "exactly one zero Twist";
    EXPECT_EQ(countSince(joints_zero, t), 1u) << "one zero of the joints";
    EXPECT_TRUE(!joints_zero.empty() && joints_zero.back().second);
    EXPECT_EQ(countSince(gripper, t), 1u) << "one gripper 0";
    EXPECT_TRUE(!gripper.empty() && gripper.back().second == 0);
  }
};

// The teleop_gui executable on an X display, and its window's id once it has the
// focus ("" if it never had it).
std::string startGuiWithTheFocus(const std::vector<std::string>& env, const LinkTopics& t, const GuiOutput& out,
                                 pid_t* gui)
{
  *gui = spawn({SERVOSILA_GUI_EXE, "__name:=gui_x11", "_cmd_vel_topic:=" + t.cmd_vel, "_joint_topic:=" + t.joint,
                "_gripper_topic:=" + t.gripper, "_gamepad:=false"},
               env);
  if (*gui <= 0 || !servosila_test::waitFor([&] { return out.connected(); }, 30.0))
    return std::string();
  std::string window =
      run({"xdotool", "search", "--sync", "--onlyvisible", "--name", "^Servosila Engineer teleop$"}, env);
  // Without a window manager the window gives itself the focus when shown.
  const auto focused = [&] { return run({"xdotool", "getwindowfocus"}, env) == window; };
  if (window.empty() || !servosila_test::waitFor(focused, 10.0))
    return std::string();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // its event loop settled
  return window;
}

bool tracksMoving(Tracks& tracks)
{
  const auto s = tracks.since(wallNow() - 0.5);
  return !s.empty() && s.back().right != 0 && s.back().left != 0;
}

}  // namespace

// The teleop_gui executable in a real X server: W held (XTEST, as from a keyboard)
// drives the mock robot's tracks; another window (xmessage) takes the focus as a
// window manager's alt-tab would, so W's auto-repeat and release go there. The GUI
// must stop the robot: the tracks' speeds in the mock's telemetry go to 0 and stay
// there, with one zero Twist, one zero of the five joints and one gripper 0.
TEST(TeleopGuiX11, AnotherWindowTakingTheFocusWhileWIsHeldStopsTheTracks)
{
  XServer x;
  const std::string error = x.start();
  ASSERT_TRUE(error.empty()) << error;
  const char* tmp = std::getenv("TMPDIR");
  const std::string config = std::string(tmp ? tmp : "/tmp") + "/servosila_gui_x11_config";
  const std::vector<std::string> env =
      environmentWith({"DISPLAY=" + x.display(), "QT_QPA_PLATFORM=xcb", "XDG_CONFIG_HOME=" + config});
  const LinkTopics t = testTopics();
  Tracks tracks;
  ros::Subscriber telemetry = ros::NodeHandle().subscribe<servosila_engineer::Telemetry>(
      "/telemetry", 20, [&](const servosila_engineer::Telemetry::ConstPtr& m) { tracks.add(m); });
  GuiOutput out(t);
  pid_t gui = -1, thief = -1;
  struct Cleanup
  {
    std::function<void()> f;
    ~Cleanup() { f(); }
  } cleanup{[&]
            {
              run({"xdotool", "keyup", "w"}, env);
              stop(thief);
              stop(gui);
            }};
  ASSERT_FALSE(startGuiWithTheFocus(env, t, out, &gui).empty()) << "the GUI never had the focus on " << x.display();
  run({"xdotool", "keydown", "w"}, env);
  ASSERT_TRUE(servosila_test::waitFor([&] { return tracksMoving(tracks); }, 10.0)) << "W did not drive the tracks";

  thief = spawn({"xmessage", "-name", "servosila_focus_thief", "another window"}, env);
  ASSERT_GT(thief, 0) << "xmessage did not start (x11-utils)";
  const std::string other = run({"xdotool", "search", "--sync", "--classname", "servosila_focus_thief"}, env);
  ASSERT_FALSE(other.empty()) << "no second window";
  const double focus = wallNow();
  run({"xdotool", "windowfocus", "--sync", other.substr(0, other.find('\n'))}, env);
  // The tracks stop, and stay stopped, W still held (its auto-repeat goes to the other
  // window, and so will its release).
  double stopped_at = focus;
  const bool stopped = servosila_test::waitFor(
      [&]
      {
        const auto s = tracks.since(focus);
        if (!s.empty() && s.back().right == 0 && s.back().left == 0)
          stopped_at = s.back().t;
        return stopped_at > focus;
      },
      4.0);
  EXPECT_TRUE(stopped) << "the mock's tracks kept moving after the GUI lost the focus";
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const auto after = tracks.since(stopped_at);
  EXPECT_GE(after.size(), 5u) << "telemetry every 0.2 s";
  for (const auto& s : after)
    EXPECT_TRUE(s.right == 0 && s.left == 0)
        << "moving at " << s.t - focus << " s after the focus went: " << s.right << ", " << s.left;
  // What the GUI sent: forward until the loss reached it, then one zero, then nothing.
  out.expectOneZeroOfEachSince(focus);
}

// teleop_gui's defaults: its keys on the bridge's "gui" source, its pad on `gamepad`.
TEST(TeleopGuiProcess, DefaultsPublishOnTheGuiAndPadSourcesBesideTheBridgesTopics)
{
  const char* tmp = std::getenv("TMPDIR");
  const std::vector<std::string> env =
      environmentWith({"XDG_CONFIG_HOME=" + std::string(tmp ? tmp : "/tmp") + "/servosila_gui_defaults_config",
                       "QT_QPA_PLATFORM=offscreen"});
  const pid_t gui = spawn({SERVOSILA_GUI_EXE, "__ns:=/gui_defaults", "__name:=teleop_gui", "_gamepad:=false"}, env);
  ASSERT_GT(gui, 0);
  const std::vector<std::string> expected{"/gui_defaults/gui_vel",
                                          "/gui_defaults/gui_joint_velocity_cmd",
                                          "/gui_defaults/gui_gripper_cmd",
                                          "/gui_defaults/joy_vel",
                                          "/gui_defaults/joy_joint_velocity_cmd",
                                          "/gui_defaults/joy_gripper_cmd",
                                          "/gui_defaults/e_stop",
                                          "/gui_defaults/headlight"};
  std::vector<std::string> missing = expected;
  servosila_test::waitFor(
      [&]
      {
        ros::master::V_TopicInfo topics;
        ros::master::getTopics(topics);
        missing.clear();
        for (const std::string& e : expected)
          if (std::none_of(topics.begin(), topics.end(), [&](const ros::master::TopicInfo& i) { return i.name == e; }))
            missing.push_back(e);
        return missing.empty();
      },
      30.0);
  stop(gui);
  std::string m;
  for (const std::string& s : missing)
    m += s + " ";
  EXPECT_TRUE(missing.empty()) << "not advertised: " << m;
}

// The teleop_gui executable itself, stopped by SIGTERM as roslaunch stops it: the
// window closes as by its close button (its settings saved, the geometry among them,
// which nothing but the close saves) and a last zero goes out on cmd_vel.
TEST(TeleopGuiProcess, SigtermSavesTheSettingsAndSendsTheLastZero)
{
  const char* tmp = std::getenv("TMPDIR");
  const std::string config = std::string(tmp ? tmp : "/tmp") + "/servosila_gui_sigterm_config";
  const std::string file = config + "/servosila_engineer/teleop_gui.conf";
  std::remove(file.c_str());
  std::mutex m;
  std::vector<double> linear;
  ros::NodeHandle nh;
  ros::Subscriber sub = nh.subscribe<geometry_msgs::Twist>("/gui_sigterm/cmd_vel", 10,
                                                           [&](const geometry_msgs::Twist::ConstPtr& t)
                                                           {
                                                             std::lock_guard<std::mutex> l(m);
                                                             linear.push_back(t->linear.x);
                                                           });
  // Its own environment: a config directory of its own, Qt offscreen.
  std::vector<std::string> env{"XDG_CONFIG_HOME=" + config, "QT_QPA_PLATFORM=offscreen"};
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "XDG_CONFIG_HOME=", 16) != 0 && std::strncmp(*e, "QT_QPA_PLATFORM=", 16) != 0)
      env.push_back(*e);
  std::vector<char*> envp;
  for (auto& e : env)
    envp.push_back(&e[0]);
  envp.push_back(nullptr);
  std::vector<std::string> args{SERVOSILA_GUI_EXE, "__name:=gui_sigterm", "_cmd_vel_topic:=/gui_sigterm/cmd_vel",
                                "_gamepad:=false"};
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(&a[0]);
  argv.push_back(nullptr);
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, SERVOSILA_GUI_EXE, nullptr, nullptr, argv.data(), envp.data()), 0);
  const bool connected = servosila_test::waitFor([&] { return sub.getNumPublishers() > 0; }, 30.0);
  ros::WallDuration(1.0).sleep();  // the window shown and its event loop running
  kill(pid, SIGTERM);
  int status = 0;
  bool exited = false;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(20.0);
  while (!exited && ros::WallTime::now() < end)
  {
    exited = waitpid(pid, &status, WNOHANG) == pid;
    ros::WallDuration(0.02).sleep();
  }
  if (!exited)
  {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  ASSERT_TRUE(connected) << "the GUI never advertised /gui_sigterm/cmd_vel";
  ASSERT_TRUE(exited) << "the GUI did not exit within 20 s of SIGTERM";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
  std::ifstream f(file);
  std::stringstream text;
  text << f.rdbuf();
  EXPECT_NE(text.str().find("geometry"), std::string::npos) << file << ":\n" << text.str();
  EXPECT_TRUE(servosila_test::waitFor(
      [&]
      {
        std::lock_guard<std::mutex> l(m);
        return !linear.empty() && linear.back() == 0.0;
      },
      5.0))
      << "no last zero on cmd_vel";
}

// --count-cmd-vel FILE TOPIC: the counter process. It writes "ready" once a publisher
// is connected, then one "wall time,linear,angular" line per Twist, until SIGINT.
// --- The views' rectification against ROS's own: scaledCameraInfo, image_geometry ------
namespace
{
// A camera_info of w x h with this model and D (R = I, P = K, the principal point a
// little off centre).
sensor_msgs::CameraInfo cameraInfo(const std::string& model, std::uint32_t w, std::uint32_t h, double f,
                                   const std::vector<double>& D)
{
  sensor_msgs::CameraInfo i;
  i.width = w;
  i.height = h;
  i.distortion_model = model;
  i.D = D;
  const double cx = (w - 1) / 2.0 + 3.0, cy = (h - 1) / 2.0 - 2.0;
  i.K = {f, 0, cx, 0, f * 1.01, cy, 0, 0, 1};
  i.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  i.P = {f, 0, cx, 0, 0, f * 1.01, cy, 0, 0, 0, 1, 0};
  return i;
}

std::vector<sensor_msgs::CameraInfo> testCameras(std::uint32_t w, std::uint32_t h)
{
  const double f = 420.0 * w / 640;
  return {cameraInfo("plumb_bob", w, h, f, {-0.28, 0.08, 0.0008, -0.0006, -0.01}),
          cameraInfo("rational_polynomial", w, h, f, {-0.25, 0.05, 0.0005, -0.0004, 0.0, 0.02, 0.01, 0.0}),
          cameraInfo("equidistant", w, h, 300.0 * w / 640, {0.03, -0.01, 0.004, -0.001})};
}

// Something to rectify: a grid of lines over a colour gradient.
cv::Mat testPicture(int w, int h)
{
  cv::Mat img(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(255 * x / w), static_cast<uchar>(255 * y / h), 90);
  for (int x = 16; x < w; x += 40)
    cv::line(img, cv::Point(x, 0), cv::Point(x, h - 1), cv::Scalar::all(255), 2, cv::LINE_AA);
  for (int y = 12; y < h; y += 40)
    cv::line(img, cv::Point(0, y), cv::Point(w - 1, y), cv::Scalar::all(0), 2, cv::LINE_AA);
  return img;
}

QImage toQImage(const cv::Mat& rgb)
{
  return QImage(rgb.data, rgb.cols, rgb.rows, static_cast<int>(rgb.step), QImage::Format_RGB888).copy();
}

// The largest difference of any channel of any pixel (INT_MAX if the sizes differ).
int maxDifference(const QImage& a, const cv::Mat& b)
{
  if (a.width() != b.cols || a.height() != b.rows)
    return std::numeric_limits<int>::max();
  const QImage rgb = a.convertToFormat(QImage::Format_RGB888);
  const cv::Mat m(rgb.height(), rgb.width(), CV_8UC3, const_cast<uchar*>(rgb.constBits()),
                  static_cast<std::size_t>(rgb.bytesPerLine()));
  cv::Mat d;
  cv::absdiff(m, b, d);
  double most = 0.0;
  cv::minMaxLoc(d.reshape(1), nullptr, &most);
  return static_cast<int>(most);
}

cv::Mat rectifiedByImageGeometry(const sensor_msgs::CameraInfo& info, const cv::Mat& raw)
{
  image_geometry::PinholeCameraModel m;
  m.fromCameraInfo(info);
  cv::Mat out;
  m.rectifyImage(raw, out);
  return out;
}

}  // namespace

TEST(TeleopGuiRectification, TheScalingIsScaledCameraInfos)
{
  for (const auto& info : testCameras(1280, 720))
    for (const auto& size : {std::make_pair(960u, 540u), std::make_pair(640u, 360u), std::make_pair(1280u, 720u)})
    {
      const CameraCalibration gui = scaledCalibration(calibrationFromCameraInfo(info), static_cast<int>(size.first),
                                                      static_cast<int>(size.second));
      const CameraCalibration ros =
          calibrationFromCameraInfo(servosila_engineer::scaledCameraInfo(info, size.first, size.second));
      EXPECT_TRUE(gui == ros) << info.distortion_model << " at " << size.first << "x" << size.second;
    }
  sensor_msgs::CameraInfo uncalibrated;
  uncalibrated.width = 1280;
  uncalibrated.height = 720;
  EXPECT_TRUE(scaledCalibration(calibrationFromCameraInfo(uncalibrated), 960, 540) ==
              calibrationFromCameraInfo(servosila_engineer::scaledCameraInfo(uncalibrated, 960, 540)));
}

TEST(TeleopGuiRectification, RectifiesAsImageGeometry)
{
  const cv::Mat raw = testPicture(640, 480), raw_small = testPicture(480, 270);
  for (const auto& info : testCameras(640, 480))
  {
    Rectifier r;
    r.setEnabled(true);
    r.setCalibration(calibrationFromCameraInfo(info));
    QString note;
    const QImage rect = r.apply(toQImage(raw), &note);
    EXPECT_EQ(note, "rectified");
    EXPECT_LE(maxDifference(rect, rectifiedByImageGeometry(info, raw)), 1) << info.distortion_model;
    // A stream downscaled from the calibration: as image_geometry with scaledCameraInfo.
    const QImage small = r.apply(toQImage(raw_small), &note);
    EXPECT_EQ(note, "rectified (calibrated at 640x480)");
    EXPECT_LE(
        maxDifference(small, rectifiedByImageGeometry(servosila_engineer::scaledCameraInfo(info, 480, 270), raw_small)),
        1)
        << info.distortion_model << " at 480x270";
  }
}

// A camera topic of the test's own with its camera_info beside it: the view shows it
// as it is until rectified, then (with an uncalibrated camera_info) still as it is,
// saying so, then (calibrated) rectified as image_geometry rectifies it.
TEST_F(TeleopGuiRos, ARectifiedViewShowsItsTopicRectifiedWithItsCameraInfo)
{
  const int view = 2;  // stereo/right: no such camera in this test
  ros::NodeHandle nh;
  ros::Publisher image_pub = nh.advertise<sensor_msgs::Image>("/gui_rectify/image_raw", 1);
  ros::Publisher info_pub = nh.advertise<sensor_msgs::CameraInfo>("/gui_rectify/camera_info", 1);
  const cv::Mat raw = testPicture(640, 480);
  const sensor_msgs::CameraInfo calibrated = testCameras(640, 480)[0];
  sensor_msgs::CameraInfo uncalibrated;
  uncalibrated.width = 640;
  uncalibrated.height = 480;
  uncalibrated.distortion_model = "plumb_bob";
  std::mutex mutex;
  sensor_msgs::CameraInfo info = uncalibrated;
  std::atomic<bool> stop{false};
  std::thread camera(
      [&]
      {
        sensor_msgs::Image img;
        img.width = 640;
        img.height = 480;
        img.encoding = "rgb8";
        img.step = 640 * 3;
        img.data.assign(raw.data, raw.data + raw.total() * 3);
        while (!stop)
        {
          img.header.stamp = ros::Time::now();
          {
            std::lock_guard<std::mutex> l(mutex);
            info.header.stamp = img.header.stamp;
            info_pub.publish(info);
          }
          image_pub.publish(img);
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
      });
  const CameraSource before = window_->cameraSource(view);
  CameraSource src = before;
  src.kind = CameraSource::Kind::kTopic;
  src.topic = "/gui_rectify/image_raw";
  window_->setCameraSource(view, src);
  CameraView* v = window_->cameraView(view);
  const cv::Mat expected = rectifiedByImageGeometry(calibrated, raw);
  auto shows = [&](const cv::Mat& m, const QString& note)
  { return maxDifference(v->shownImage(), m) <= 1 && v->rectification() == note; };
  EXPECT_TRUE(waitQt([&] { return shows(raw, ""); }, 15.0)) << v->infoLabel()->text().toStdString();
  window_->setRectified(view, true);
  EXPECT_TRUE(waitQt([&] { return shows(raw, "uncalibrated: not rectified"); }, 10.0))
      << v->rectification().toStdString();
  EXPECT_TRUE(v->infoLabel()->text().contains("uncalibrated: not rectified")) << v->infoLabel()->text().toStdString();
  {
    std::lock_guard<std::mutex> l(mutex);
    info = calibrated;
  }
  EXPECT_TRUE(waitQt([&] { return shows(expected, "rectified"); }, 10.0))
      << v->rectification().toStdString() << ", " << maxDifference(v->shownImage(), expected);
  EXPECT_TRUE(v->infoLabel()->text().endsWith("rgb8, rectified")) << v->infoLabel()->text().toStdString();
  EXPECT_GT(maxDifference(v->shownImage(), raw), 100) << "the picture changed";
  window_->setRectified(view, false);
  EXPECT_TRUE(waitQt([&] { return shows(raw, ""); }, 10.0)) << v->rectification().toStdString();
  stop = true;
  camera.join();
  window_->setCameraSource(view, before);
}

int countCmdVel(int argc, char** argv, const std::string& file, const std::string& topic)
{
  ros::init(argc, argv, "gui_cmd_vel_counter");
  ros::NodeHandle nh;
  std::FILE* out = std::fopen(file.c_str(), "w");
  if (!out)
    return 1;
  ros::Subscriber sub = nh.subscribe<geometry_msgs::Twist>(
      topic, 100,
      [out](const geometry_msgs::Twist::ConstPtr& m)
      {
        std::fprintf(out, "%.6f,%.9g,%.9g\n", ros::WallTime::now().toSec(), m->linear.x, m->angular.z);
        std::fflush(out);
      });
  bool ready = false;
  while (ros::ok())
  {
    ros::spinOnce();
    if (!ready && sub.getNumPublishers() > 0)
    {
      std::fprintf(out, "ready\n");
      std::fflush(out);
      ready = true;
    }
    ros::WallDuration(0.002).sleep();
  }
  std::fclose(out);
  return 0;
}

int main(int argc, char** argv)
{
  if (argc >= 4 && std::string(argv[1]) == "--count-cmd-vel")
    return countCmdVel(argc, argv, argv[2], argv[3]);
  setenv("QT_QPA_PLATFORM", "offscreen", 0);
  const char* tmp = std::getenv("TMPDIR");
  setenv("XDG_CONFIG_HOME", (std::string(tmp ? tmp : "/tmp") + "/servosila_gui_rostest_config").c_str(), 1);
  ros::init(argc, argv, "teleop_gui_rostest");
  QApplication app(argc, argv);
  QApplication::setOrganizationName("servosila_engineer");
  QApplication::setApplicationName("teleop_gui_rostest");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  spinner.stop();
  ros::shutdown();
  return rc;
}
