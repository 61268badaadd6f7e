// teleop_gui: the operator's Qt window (MainWindow) with its ROS side (RosLink) in a
// thread of its own. Parameters (gui/link_topics.h): ~cmd_vel_topic (gui_vel: the
// bridge's "gui" source), ~joint_topic (gui_joint_velocity_cmd beside it),
// ~gripper_topic (gui_gripper_cmd beside it), ~telemetry_topic (telemetry); the GUI's
// game pad, the bridge's `gamepad` source (gamepad_teleop's too: run one of the two;
// ~gamepad false turns the GUI's off): ~pad_cmd_vel_topic (joy_vel),
// ~pad_joint_topic (joy_joint_velocity_cmd), ~pad_gripper_topic (joy_gripper_cmd),
// all beside cmd_vel; ~bridge (teleop_bridge, beside cmd_vel): its ~release service
// re-arms the E-STOP, and its ~e_stop_heartbeat_timeout, if set, makes this GUI send
// the heartbeat; ~joystick_deadzone (0.1 of the joystick's radius, per axis);
// ~gamepad (true: read a pad, hot-pluggable), ~gamepad_device ("" = the
// first found), ~deadman_button, ~deadzone, ~joint_scale/<joint> (as gamepad_teleop's);
// ~joints/<joint>/{count_min,count_max,deg_at_min,deg_at_max} for the arm panel's bars
// (as the bridge's; operator.launch loads config/teleop.yaml). The four camera views'
// sources (topics or RTSP URLs, whose default host is the ROS master's) and the limits
// are the window's (QSettings), never with credentials: ~auth_file ("" = none) names the
// RTSP views' credentials file, read as stream_client's (stream/auth_file.h: a
// user:password line, chmod 600); a bad file stops the GUI with its message.
// --screenshot FILE [--after S]: save the window to FILE after S seconds (5) and quit.
#include <ros/ros.h>

#include <fcntl.h>
#include <unistd.h>

#include <QApplication>
#include <QSocketNotifier>
#include <QThread>
#include <QTimer>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <stdexcept>
#include <string>

#include "servosila_engineer/gui/main_window.h"
#include "servosila_engineer/gui/ros_link.h"
#include "servosila_engineer/stream/auth_file.h"
#include "servosila_engineer/teleop/arm_controller.h"
#include "servosila_engineer/teleop/gamepad.h"

namespace
{
namespace t = servosila_engineer::teleop;

int g_signal_pipe[2] = {-1, -1};  // written by the signal handler, read by the widget thread

// The bars' ranges: the bridge's parameter names over the lab's defaults.
std::array<std::pair<double, double>, t::kNumJoints> jointRanges(const ros::NodeHandle& pnh)
{
  std::array<std::pair<double, double>, t::kNumJoints> r;
  const t::ArmConfig defaults = t::defaultArmConfig();
  for (std::size_t i = 0; i < t::kNumJoints; ++i)
  {
    t::JointRange range = defaults.joints[i].range;
    const std::string base = std::string("joints/") + t::jointName(static_cast<t::Joint>(i)) + "/";
    pnh.param(base + "count_min", range.count_min, range.count_min);
    pnh.param(base + "count_max", range.count_max, range.count_max);
    pnh.param(base + "deg_at_min", range.deg_at_min, range.deg_at_min);
    pnh.param(base + "deg_at_max", range.deg_at_max, range.deg_at_max);
    r[i] = {t::radLo(range), t::radHi(range)};
  }
  return r;
}

// The pad's mapping: gamepad_teleop's parameter names; a bad value is refused with
// its name and the defaults are kept.
t::PadTeleopConfig padConfig(const ros::NodeHandle& pnh)
{
  t::PadTeleopConfig c;
  int deadman = static_cast<int>(c.deadman_button);
  pnh.param("deadman_button", deadman, deadman);
  if (deadman < 0)
  {
    ROS_ERROR("teleop_gui: invalid game pad parameter ~deadman_button %d (must be 0..%zu); using the defaults", deadman,
              t::kNumPadButtons - 1);
    return t::PadTeleopConfig();
  }
  c.deadman_button = static_cast<std::size_t>(deadman);
  pnh.param("deadzone", c.deadzone, c.deadzone);
  for (std::size_t i = 0; i < t::kNumJoints; ++i)
    pnh.param(std::string("joint_scale/") + t::jointName(static_cast<t::Joint>(i)), c.joint_scale[i], c.joint_scale[i]);
  const std::string e = t::validate(c);
  if (!e.empty())
  {
    ROS_ERROR("teleop_gui: invalid game pad parameter ~%s; using the defaults", e.c_str());
    return t::PadTeleopConfig();
  }
  return c;
}

// The topics: the parameters over LinkTopics' defaults ("" = the default).
servosila_engineer::gui::LinkTopics linkTopics(const ros::NodeHandle& pnh)
{
  servosila_engineer::gui::LinkTopics t;
  pnh.param<std::string>("cmd_vel_topic", t.cmd_vel, t.cmd_vel);
  pnh.param<std::string>("telemetry_topic", t.telemetry, t.telemetry);
  pnh.param<std::string>("joint_topic", t.joint, t.joint);
  pnh.param<std::string>("gripper_topic", t.gripper, t.gripper);
  pnh.param<std::string>("pad_cmd_vel_topic", t.pad_cmd_vel, t.pad_cmd_vel);
  pnh.param<std::string>("pad_joint_topic", t.pad_joint, t.pad_joint);
  pnh.param<std::string>("pad_gripper_topic", t.pad_gripper, t.pad_gripper);
  pnh.param<std::string>("bridge", t.bridge, t.bridge);
  return servosila_engineer::gui::resolved(t);
}

double joystickDeadzone(const ros::NodeHandle& pnh)
{
  double d = servosila_engineer::gui::kDefaultJoystickDeadzone;
  pnh.param("joystick_deadzone", d, d);
  if (!std::isfinite(d) || d < 0.0 || d >= 1.0)
  {
    ROS_ERROR("teleop_gui: invalid ~joystick_deadzone %g (must be in [0, 1)); using %g", d,
              servosila_engineer::gui::kDefaultJoystickDeadzone);
    d = servosila_engineer::gui::kDefaultJoystickDeadzone;
  }
  return d;
}

// SIGINT (Ctrl-C) and SIGTERM (how roslaunch stops the GUI): the handler only writes
// a byte into a pipe (async-signal-safe); the widget thread reads it and closes the
// window as a click on its close button would, so the settings are saved and the
// controls stop, then main's final zero goes out.
bool installSignalPipe()
{
  if (::pipe2(g_signal_pipe, O_CLOEXEC | O_NONBLOCK) != 0)
  {
    std::perror("teleop_gui: pipe2");
    return false;
  }
  struct sigaction sa = {};
  sa.sa_handler = [](int)
  {
    const int saved = errno;
    const char c = 1;
    const ssize_t n = ::write(g_signal_pipe[1], &c, 1);
    (void)n;
    errno = saved;
  };
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // the other threads' system calls go on
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return true;
}

// The widget thread's side of the signal pipe: drain it, close the window, quit.
void closeOnSignal(QSocketNotifier* notifier, servosila_engineer::gui::MainWindow* window)
{
  QObject::connect(notifier, &QSocketNotifier::activated, window,
                   [window]
                   {
                     char buf[16];
                     while (::read(g_signal_pipe[0], buf, sizeof buf) > 0)
                     {
                     }
                     std::fprintf(stderr, "teleop_gui: signal received, closing the window\n");
                     window->close();
                     QApplication::quit();
                   });
}

// --screenshot: saves the window to file after the given seconds, then closes it.
void screenshotAfter(servosila_engineer::gui::MainWindow* window, const QString& file, double after)
{
  QTimer::singleShot(static_cast<int>(after * 1000), window,
                     [window, file]
                     {
                       const bool ok = window->grab().save(file);
                       std::fprintf(stderr, "teleop_gui: %s %s\n", ok ? "saved" : "could not save",
                                    file.toUtf8().constData());
                       window->close();
                     });
}
}  // namespace

int main(int argc, char** argv)
{
  namespace g = servosila_engineer::gui;
  ros::init(argc, argv, "teleop_gui", ros::init_options::NoSigintHandler);
  QApplication app(argc, argv);
  QApplication::setOrganizationName("servosila_engineer");
  QApplication::setApplicationName("teleop_gui");
  QString screenshot;
  double after = 5.0;
  const QStringList args = app.arguments();
  for (int i = 1; i + 1 < args.size(); ++i)
  {
    if (args[i] == "--screenshot")
      screenshot = args[i + 1];
    else if (args[i] == "--after")
      after = args[i + 1].toDouble();
  }
  if (!installSignalPipe())
    return 1;

  ros::NodeHandle pnh("~");
  const g::LinkTopics topics = linkTopics(pnh);
  ROS_INFO("teleop_gui: keys and joystick on %s, %s, %s; the pad on %s, %s, %s; the bridge %s", topics.cmd_vel.c_str(),
           topics.joint.c_str(), topics.gripper.c_str(), topics.pad_cmd_vel.c_str(), topics.pad_joint.c_str(),
           topics.pad_gripper.c_str(), topics.bridge.c_str());
  ros::AsyncSpinner spinner(2);
  spinner.start();

  // The RTSP views' credentials before the window, so that no view first connects
  // without them (and gets the robot's 401s).
  const std::string auth_file = pnh.param<std::string>("auth_file", "");
  servosila_engineer::stream::Credentials credentials;
  if (!auth_file.empty())
  {
    try
    {
      credentials = servosila_engineer::stream::clientCredentials(auth_file);
    }
    catch (const std::runtime_error& e)
    {
      ROS_FATAL("teleop_gui: ~auth_file: %s", e.what());
      return 1;
    }
    ROS_INFO("teleop_gui: RTSP credentials of user '%s' from %s", credentials.user.c_str(), auth_file.c_str());
  }
  g::MainWindow window(nullptr, QString::fromStdString(ros::master::getHost()), credentials);
  window.setJointRanges(jointRanges(pnh));
  window.setJoystickDeadzone(joystickDeadzone(pnh));
  if (pnh.param("gamepad", true))
    window.startGamepad(QString::fromStdString(pnh.param<std::string>("gamepad_device", "")), padConfig(pnh));
  QThread ros_thread;
  auto* link = new g::RosLink(topics);
  link->moveToThread(&ros_thread);
  QObject::connect(&ros_thread, &QThread::finished, link, &QObject::deleteLater);
  ros_thread.start();
  g::connectWindow(&window, link);
  QSocketNotifier signal_notifier(g_signal_pipe[0], QSocketNotifier::Read);
  closeOnSignal(&signal_notifier, &window);
  window.show();
  if (!screenshot.isEmpty())
    screenshotAfter(&window, screenshot, after);
  const int rc = app.exec();
  // A last zero if this GUI was driving (close() stopped the controls), then ROS goes.
  QMetaObject::invokeMethod(link, "publishVelocity", Qt::BlockingQueuedConnection, Q_ARG(double, 0.0),
                            Q_ARG(double, 0.0));
  ros_thread.quit();
  ros_thread.wait();
  spinner.stop();
  ros::shutdown();
  return rc;
}
