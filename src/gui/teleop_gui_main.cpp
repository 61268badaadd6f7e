// teleop_gui: the operator's Qt window (MainWindow) with its ROS side (RosLink) in a
// thread of its own. Parameters: ~cmd_vel_topic (cmd_vel), ~telemetry_topic
// (telemetry); the four camera views' sources (topics or RTSP URLs, whose default host
// is the ROS master's) and the limits are the window's (QSettings).
// --screenshot FILE [--after S]: save the window to FILE after S seconds (5) and quit.
#include <ros/ros.h>

#include <QApplication>
#include <QThread>
#include <QTimer>

#include <csignal>

#include "main_window.h"
#include "ros_link.h"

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
  std::signal(SIGINT, [](int) { QMetaObject::invokeMethod(qApp, "quit", Qt::QueuedConnection); });
  std::signal(SIGTERM, [](int) { QMetaObject::invokeMethod(qApp, "quit", Qt::QueuedConnection); });

  ros::NodeHandle pnh("~");
  const QString cmd_vel = QString::fromStdString(pnh.param<std::string>("cmd_vel_topic", "cmd_vel"));
  const QString telemetry = QString::fromStdString(pnh.param<std::string>("telemetry_topic", "telemetry"));
  ros::AsyncSpinner spinner(2);
  spinner.start();

  g::MainWindow window(nullptr, QString::fromStdString(ros::master::getHost()));
  QThread ros_thread;
  auto* link = new g::RosLink(cmd_vel, telemetry);
  link->moveToThread(&ros_thread);
  QObject::connect(&ros_thread, &QThread::finished, link, &QObject::deleteLater);
  ros_thread.start();
  g::connectWindow(&window, link);
  window.show();
  if (!screenshot.isEmpty())
    QTimer::singleShot(static_cast<int>(after * 1000), &window,
                       [&window, screenshot]
                       {
                         const bool ok = window.grab().save(screenshot);
                         std::fprintf(stderr, "teleop_gui: %s %s\n", ok ? "saved" : "could not save",
                                      screenshot.toUtf8().constData());
                         window.close();
                       });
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
