// rostest: the GUI's window with its ROS side (RosLink in its own thread), on Qt's
// offscreen platform, against the real teleop bridge and mock robot over UDP and
// sim_camera's images (test/integration/teleop_gui.test). QTest presses the keys; the
// test reads what arrives on /cmd_vel, and what the window shows of telemetry, link
// and cameras (sim_camera's topic in two of the four views).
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

#include <geometry_msgs/Twist.h>
#include <std_msgs/Bool.h>

#include "servosila_engineer/gui/main_window.h"
#include "servosila_engineer/gui/ros_link.h"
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

// Where the counter process writes what it receives on /cmd_vel.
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
    link_ = new RosLink("/cmd_vel", "/telemetry");
    thread_ = new QThread();
    link_->moveToThread(thread_);
    thread_->start();
    connectWindow(window_, link_);
    window_->show();
    // What reaches /cmd_vel is counted by a subscriber in a process of its own (this
    // binary again, --count-cmd-vel): in this process roscpp could connect the GUI's
    // publisher to a subscriber both intra-process and over TCP, and deliver each
    // message twice.
    file_ = counterFile();
    std::remove(file_.c_str());
    std::vector<std::string> args{"/proc/self/exe", "--count-cmd-vel", file_, "__name:=gui_cmd_vel_counter"};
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
    thread_->quit();
    thread_->wait();
    delete link_;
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
  ASSERT_TRUE(waitQt([&] { return !received().empty(); }, 2.0)) << "no Twist on /cmd_vel";
  EXPECT_DOUBLE_EQ(received().front().linear, 0.5);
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
  QTest::mouseClick(window_->estopButton(), Qt::LeftButton);
  EXPECT_FALSE(window_->drive().emergencyStopped());
}

// The E-STOP is the bridge's: Escape engages it for every source (the bridge's
// latched e_stop_state says so, and another publisher's cmd_vel no longer reaches the
// robot), and a click on the latched button releases it.
TEST_F(TeleopGuiRos, EmergencyStopIsTheBridges)
{
  ros::NodeHandle nh;
  std::mutex m;
  int state = -1;
  ros::Subscriber s = nh.subscribe<std_msgs::Bool>("/e_stop_state", 10,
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
  EXPECT_TRUE(waitQt([&] { return bridge() == 1; }, 5.0)) << "Escape did not engage the bridge's e-stop";
  EXPECT_TRUE(window_->estopButton()->text().contains("LATCHED"));  // the window's own latch, at once
  QTest::mouseClick(window_->estopButton(), Qt::LeftButton);
  EXPECT_TRUE(waitQt([&] { return bridge() == 0; }, 5.0)) << "the click did not release the bridge's e-stop";
  // The window hears the bridge's state on its own link, a moment later.
  EXPECT_TRUE(waitQt([&] { return !window_->estopButton()->text().contains("LATCHED"); }, 5.0))
      << window_->estopButton()->text().toStdString();
  // Engaged elsewhere (here: this test, as move_base's operator would), the window
  // shows it and its button releases it.
  ros::Publisher p = nh.advertise<std_msgs::Bool>("/e_stop", 1, true);
  std_msgs::Bool on;
  on.data = true;
  p.publish(on);
  EXPECT_TRUE(waitQt([&] { return window_->estopButton()->text().contains("at the bridge"); }, 5.0))
      << window_->estopButton()->text().toStdString();
  QTest::mouseClick(window_->estopButton(), Qt::LeftButton);
  EXPECT_TRUE(waitQt([&] { return bridge() == 0; }, 5.0));
  EXPECT_FALSE(window_->drive().emergencyStopped());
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

// --count-cmd-vel FILE: the counter process. It writes "ready" once a publisher is
// connected, then one "wall time,linear,angular" line per Twist, until SIGINT.
int countCmdVel(int argc, char** argv, const std::string& file)
{
  ros::init(argc, argv, "gui_cmd_vel_counter");
  ros::NodeHandle nh;
  std::FILE* out = std::fopen(file.c_str(), "w");
  if (!out)
    return 1;
  ros::Subscriber sub = nh.subscribe<geometry_msgs::Twist>(
      "/cmd_vel", 100,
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
  if (argc >= 3 && std::string(argv[1]) == "--count-cmd-vel")
    return countCmdVel(argc, argv, argv[2]);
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
