// The floor of any roscpp process, for the camera benchmark: ros::init and a
// NodeHandle (which starts roscpp's own threads: the poll manager, the XML-RPC server,
// the internal callback queue, rosout), then nothing but a wait for SIGINT/SIGTERM.
// No spinner, no topic, no timer of ours: whatever CPU it uses idle is roscpp's.
#include <ros/ros.h>

#include <pthread.h>
#include <signal.h>

int main(int argc, char** argv)
{
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);  // roscpp's threads inherit it
  ros::init(argc, argv, "roscpp_idle", ros::init_options::NoSigintHandler);
  ros::NodeHandle nh;
  int sig = 0;
  sigwait(&stop_signals, &sig);
  ros::shutdown();
  return 0;
}
