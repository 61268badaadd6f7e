// grasp_demo: puts a series of random objects in front of sim_camera (its ~set_scene)
// and prints, for each, grasp_estimator's pose against the ground truth of the same
// image, then the success rate by the thesis's criterion. Exits when done.
// Parameters: ~objects (10), ~seed (0: from the clock), ~unseen_shapes (true: also
// Tables 6 and 7's boxes), ~camera (sim_camera's namespace, "camera"), ~timeout (s, 10).
#include <ros/ros.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <vector>

#include <geometry_msgs/PoseStamped.h>

#include "servosila_engineer/SetScene.h"
#include "servosila_engineer/grasp/datasets.h"

namespace
{
namespace g = servosila_engineer::grasp;

double rollOf(const geometry_msgs::Quaternion& q)
{
  return 2.0 * std::atan2(q.x, q.w) * 180.0 / M_PI;  // the estimator's poses turn about x only
}

// What the subscribers have received since the last clear().
struct Received
{
  std::mutex m;
  std::vector<geometry_msgs::PoseStamped> poses, truths;

  void clear()
  {
    std::lock_guard<std::mutex> l(m);
    poses.clear();
    truths.clear();
  }
};

// Puts o in front of the camera; false (logged) if sim_camera refused.
bool setScene(ros::ServiceClient& scene, const g::SceneObject& o)
{
  servosila_engineer::SetScene srv;
  srv.request.object = g::objectName(o.type);
  srv.request.height = o.height;
  srv.request.length = o.length;
  srv.request.x = o.x;
  srv.request.z = o.z;
  if (!scene.call(srv) || !srv.response.success)
  {
    ROS_ERROR("grasp_demo: set_scene refused: %s", srv.response.message.c_str());
    return false;
  }
  return true;
}

// The estimate of an image of the new scene: the same stamp as its ground truth.
bool waitForEstimate(Received& rx, const g::GripperPose& want, double timeout, geometry_msgs::PoseStamped* est)
{
  bool found = false;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  while (!found && ros::ok() && ros::WallTime::now() < end)
  {
    {
      std::lock_guard<std::mutex> l(rx.m);
      for (const auto& t : rx.truths)
        if (std::fabs(t.pose.position.x - want.x) < 1e-9 && std::fabs(t.pose.position.z - want.z) < 1e-9)
          for (const auto& p : rx.poses)
            if (p.header.stamp == t.header.stamp)
            {
              *est = p;
              found = true;
            }
    }
    ros::WallDuration(0.01).sleep();
  }
  return found;
}

// Prints o's line of the table; true if the estimate (nullptr: none came) is within
// the thesis's tolerances.
bool report(const g::SceneObject& o, const g::GripperPose& want, const geometry_msgs::PoseStamped* est, double timeout)
{
  char name[64], t[64], p[64];
  if (o.type == g::ObjectType::kBox)
    std::snprintf(name, sizeof name, "box %.3f x %.3f at %.2f %.2f", o.height, o.length, o.x, o.z);
  else
    std::snprintf(name, sizeof name, "%s at %.2f %.2f", g::objectName(o.type), o.x, o.z);
  std::snprintf(t, sizeof t, "%.3f %.3f %.3f %6.1f", want.x, want.y, want.z, want.roll);
  if (!est)
  {
    std::printf("  %-30s %-30s %-30s no estimate in %.0f s\n", name, t, "-", timeout);
    return false;
  }
  const double roll = rollOf(est->pose.orientation);
  std::snprintf(p, sizeof p, "%.3f %.3f %.3f %6.1f", est->pose.position.x, est->pose.position.y, est->pose.position.z,
                roll);
  const bool good = std::fabs(est->pose.position.x - want.x) < 0.01 &&
                    std::fabs(est->pose.position.y - want.y) < 0.01 &&
                    std::fabs(est->pose.position.z - want.z) < 0.01 && std::fabs(roll - want.roll) < 4.0;
  std::printf("  %-30s %-30s %-30s %s\n", name, t, p, good ? "ok" : "MISSED");
  return good;
}

}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "grasp_demo");
  ros::NodeHandle nh, pnh("~");
  int objects = pnh.param("objects", 10);
  int seed = pnh.param("seed", 0);
  const bool unseen = pnh.param("unseen_shapes", true);
  const std::string camera = pnh.param<std::string>("camera", "camera");
  const double timeout = pnh.param("timeout", 10.0);
  if (seed == 0)
    seed = static_cast<int>(std::chrono::system_clock::now().time_since_epoch().count() % 100000) + 1;
  Received rx;
  ros::Subscriber ps = nh.subscribe<geometry_msgs::PoseStamped>("grasp_pose", 50,
                                                                [&](const geometry_msgs::PoseStamped::ConstPtr& p)
                                                                {
                                                                  std::lock_guard<std::mutex> l(rx.m);
                                                                  rx.poses.push_back(*p);
                                                                });
  ros::Subscriber ts = nh.subscribe<geometry_msgs::PoseStamped>("grasp_truth", 50,
                                                                [&](const geometry_msgs::PoseStamped::ConstPtr& p)
                                                                {
                                                                  std::lock_guard<std::mutex> l(rx.m);
                                                                  rx.truths.push_back(*p);
                                                                });
  ros::AsyncSpinner spinner(1);
  spinner.start();
  ros::ServiceClient scene = nh.serviceClient<servosila_engineer::SetScene>(camera + "/set_scene");
  if (!scene.waitForExistence(ros::Duration(30.0)))
  {
    ROS_FATAL("grasp_demo: %s is not there", scene.getService().c_str());
    spinner.stop();
    ros::shutdown();
    return 1;
  }
  std::printf("grasp_demo: %d random objects (seed %d; %s), predicted against true grasps:\n", objects, seed,
              unseen ? "Table 5-7 shapes, cylinders, glasses" : "Table 5 shapes, cylinders, glasses");
  std::printf("  %-30s %-30s %-30s %s\n", "object", "true x y z (m) roll", "predicted", "");
  int ok = 0, done = 0;
  for (const auto& o : g::randomSceneObjects(objects, static_cast<std::uint64_t>(seed), unseen))
  {
    rx.clear();
    if (!setScene(scene, o))
      continue;
    const g::GripperPose want = g::groundTruthGrasp(o);
    geometry_msgs::PoseStamped est;
    const bool found = waitForEstimate(rx, want, timeout, &est);
    ++done;
    ok += report(o, want, found ? &est : nullptr, timeout);
  }
  std::printf(
      "grasp_demo: %d of %d grasps within the thesis's tolerances (%.0f %%: < 0.01 m on x y z, < 4 deg on "
      "roll)\n",
      ok, done, done ? 100.0 * ok / done : 0.0);
  std::fflush(stdout);
  // Stop the spinner before the subscribers go: a callback must not outlive them.
  spinner.stop();
  ros::shutdown();
  return 0;
}
