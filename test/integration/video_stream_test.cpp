// The camera -> video_streamer -> RTSP -> stream_client path with a real roscore,
// the camera driver replaying YUYV frames (no device), in one nodelet manager or as
// nodes (video_stream_{nodelet,node}.test):
//  - lazy end to end: no operator subscriber, no RTSP client, an idle camera;
//  - every frame on the operator's side carries the camera's own header.stamp;
//  - max_fps and bitrate change at runtime (dynamic_reconfigure) without a reconnect;
//  - start-up refuses an unknown encoder, naming it, and an auth file others can read;
//  - serving all interfaces without authentication is said at WARN, once per process.
#include <dynamic_reconfigure/Reconfigure.h>
#include <gtest/gtest.h>
#include <nodelet/NodeletUnload.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "servosila_test/camera_helpers.h"
#include "servosila_test/loopback_connect.h"
#include "servosila_test/startup_failure.h"
#include "servosila_test/wait_for.h"

using servosila_test::waitFor;

namespace
{
std::string g_replay, g_camera_ns, g_client_ns, g_streamer, g_manager, g_mode;
int g_width = 320, g_height = 240, g_max_fps = 10;

struct Collector
{
  std::mutex m;
  std::vector<sensor_msgs::ImageConstPtr> images;
  std::vector<ros::Time> info_stamps;
  std::size_t count()
  {
    std::lock_guard<std::mutex> l(m);
    return images.size();
  }
  void onImage(const sensor_msgs::ImageConstPtr& i)
  {
    std::lock_guard<std::mutex> l(m);
    images.push_back(i);
  }
  void onInfo(const sensor_msgs::CameraInfoConstPtr& i)
  {
    std::lock_guard<std::mutex> l(m);
    info_stamps.push_back(i->header.stamp);
  }
};

class VideoStreamTest : public testing::Test
{
protected:
  static void SetUpTestCase()
  {
    // YUYV frames: left half bright, right half dark, a bar moving along the top.
    const std::string tmp = g_replay + ".part";
    {
      std::ofstream f(tmp, std::ios::binary);
      std::vector<std::uint8_t> frame(static_cast<std::size_t>(g_width) * g_height * 2);
      for (int i = 0; i < 60; ++i)
      {
        for (int y = 0; y < g_height; ++y)
          for (int x = 0; x < g_width; ++x)
          {
            const bool bright = x < g_width / 2 || (y < 16 && x / 8 == i % (g_width / 8));
            std::uint8_t* p = &frame[(static_cast<std::size_t>(y) * g_width + x) * 2];
            p[0] = bright ? 220 : 30;
            p[1] = 128;
          }
        f.write(reinterpret_cast<const char*>(frame.data()), static_cast<std::streamsize>(frame.size()));
      }
    }
    ASSERT_EQ(std::rename(tmp.c_str(), g_replay.c_str()), 0);
  }
  static void TearDownTestCase() { std::remove(g_replay.c_str()); }

  ros::NodeHandle nh_;
  servosila_test::DiagnosticsWatch diag_{nh_};

  std::string cameraDiag() { return g_camera_ns.substr(1) + "/driver: capture"; }
  std::string streamerDiag() { return g_streamer.substr(1) + ": stream"; }
  std::string clientDiag() { return g_client_ns.substr(1) + "/stream_client: stream"; }

  bool cameraIdle()
  {
    const auto d = diag_.get(cameraDiag());
    return d.message.find("idle") != std::string::npos;
  }
  int streamerClients()
  {
    const auto d = diag_.get(streamerDiag());
    auto it = d.values.find("clients");
    return it == d.values.end() ? -1 : std::stoi(it->second);
  }

  bool reconfigure(int max_fps, int bitrate, std::string* why)
  {
    dynamic_reconfigure::Reconfigure srv;
    dynamic_reconfigure::IntParameter p;
    p.name = "max_fps";
    p.value = max_fps;
    srv.request.config.ints.push_back(p);
    p.name = "bitrate";
    p.value = bitrate;
    srv.request.config.ints.push_back(p);
    if (!ros::service::waitForService(g_streamer + "/set_parameters", ros::Duration(10)))
    {
      *why = "no service " + g_streamer + "/set_parameters";
      return false;
    }
    if (!ros::service::call(g_streamer + "/set_parameters", srv))
    {
      *why = "the call failed";
      return false;
    }
    for (const auto& i : srv.response.config.ints)
    {
      if ((i.name == "max_fps" && i.value != max_fps) || (i.name == "bitrate" && i.value != bitrate))
      {
        *why = i.name + " is " + std::to_string(i.value) + " after the call";
        return false;
      }
    }
    return true;
  }
};

TEST_F(VideoStreamTest, NobodyWatchingMeansAnIdleCamera)
{
  ASSERT_TRUE(waitFor([&] { return !diag_.get(cameraDiag()).message.empty(); }, 20.0)) << "no camera diagnostics";
  ASSERT_TRUE(waitFor([&] { return streamerClients() >= 0; }, 20.0)) << "no streamer diagnostics";
  // Nobody subscribes to the operator's image_raw: no RTSP client, the camera idles.
  ros::WallDuration(2.0).sleep();
  EXPECT_TRUE(cameraIdle()) << diag_.get(cameraDiag()).message;
  EXPECT_EQ(streamerClients(), 0);
  EXPECT_NE(diag_.get(clientDiag()).message.find("no subscriber"), std::string::npos)
      << diag_.get(clientDiag()).message;
}

TEST_F(VideoStreamTest, OperatorFramesCarryTheCamerasStamps)
{
  Collector op, cam;
  ros::Subscriber s1 = nh_.subscribe(g_client_ns + "/image_raw", 10, &Collector::onImage, &op);
  ros::Subscriber s2 = nh_.subscribe(g_client_ns + "/camera_info", 10, &Collector::onInfo, &op);
  ASSERT_TRUE(waitFor([&] { return op.count() >= 1; }, 30.0)) << "no frame through RTSP";
  EXPECT_TRUE(waitFor([&] { return !cameraIdle(); }, 3.0)) << "watched, the camera streams";
  // The camera's own frames, from now on (the camera streams anyway while watched).
  ros::Subscriber s3 = nh_.subscribe(g_camera_ns + "/image_raw", 50, &Collector::onImage, &cam);
  ASSERT_TRUE(waitFor([&] { return cam.count() >= 1; }, 10.0));
  const std::size_t start = op.count();
  ASSERT_TRUE(waitFor([&] { return op.count() >= start + 30; }, 30.0)) << op.count() - start << " frames";
  s1.shutdown();
  s2.shutdown();
  s3.shutdown();
  std::set<std::uint64_t> camera_stamps;
  ros::Time first_camera;
  {
    std::lock_guard<std::mutex> l(cam.m);
    for (const auto& i : cam.images)
      camera_stamps.insert(i->header.stamp.toNSec());
    first_camera = cam.images.front()->header.stamp;
  }
  std::lock_guard<std::mutex> l(op.m);
  std::size_t compared = 0, matched = 0;
  for (const auto& i : op.images)
  {
    EXPECT_EQ(i->encoding, "rgb8");
    EXPECT_EQ(i->width, static_cast<std::uint32_t>(g_width));
    EXPECT_EQ(i->height, static_cast<std::uint32_t>(g_height));
    EXPECT_EQ(i->header.frame_id, g_camera_ns.substr(1) + "_optical_frame");
    if (i->header.stamp < first_camera)
      continue;
    ++compared;
    matched += camera_stamps.count(i->header.stamp.toNSec());
  }
  EXPECT_GE(compared, 25u);
  EXPECT_EQ(matched, compared) << "every operator frame's stamp is a camera frame's stamp, to the nanosecond";
  // camera_info goes with the image, same stamp.
  std::set<std::uint64_t> info;
  for (const auto& t : op.info_stamps)
    info.insert(t.toNSec());
  std::size_t with_info = 0;
  for (const auto& i : op.images)
    with_info += info.count(i->header.stamp.toNSec());
  EXPECT_GE(with_info + 2, op.images.size());
  // The picture itself: left bright, right dark.
  const auto& last = op.images.back();
  const std::uint8_t* row = &last->data[static_cast<std::size_t>(last->step) * (g_height / 2)];
  EXPECT_GT(row[3 * (g_width / 8)], 180);
  EXPECT_LT(row[3 * (g_width - g_width / 8)], 80);
}

TEST_F(VideoStreamTest, RateAndBitrateChangeWithoutAReconnect)
{
  Collector op;
  ros::Subscriber s1 = nh_.subscribe(g_client_ns + "/image_raw", 10, &Collector::onImage, &op);
  ASSERT_TRUE(waitFor([&] { return op.count() >= 3; }, 30.0));
  // Rate before: max_fps frames per second of capture time.
  auto rateOver = [&](double seconds)
  {
    const std::size_t a = op.count();
    ros::Time t0;
    {
      std::lock_guard<std::mutex> l(op.m);
      t0 = op.images.back()->header.stamp;
    }
    ros::WallDuration(seconds).sleep();
    std::lock_guard<std::mutex> l(op.m);
    const double span = (op.images.back()->header.stamp - t0).toSec();
    return span > 0 ? (op.images.size() - a) / span : 0.0;
  };
  const double before = rateOver(3.0);
  EXPECT_NEAR(before, g_max_fps, 0.25 * g_max_fps);
  std::string why;
  ASSERT_TRUE(reconfigure(g_max_fps / 2, 300, &why)) << why;
  ros::WallDuration(0.5).sleep();
  const double after = rateOver(3.0);
  EXPECT_NEAR(after, g_max_fps / 2.0, 0.25 * g_max_fps / 2.0) << "before " << before;
  // The same RTSP session all along.
  ASSERT_TRUE(waitFor([&] { return diag_.get(clientDiag()).values.count("reconnects") > 0; }, 5.0));
  EXPECT_EQ(diag_.get(clientDiag()).values["reconnects"], "0");
  ASSERT_TRUE(waitFor([&] { return diag_.get(streamerDiag()).values["bitrate set (kbit/s)"] == "300"; }, 5.0));
  EXPECT_EQ(diag_.get(streamerDiag()).values["max_fps"], std::to_string(g_max_fps / 2));
  ASSERT_TRUE(reconfigure(g_max_fps, 800, &why)) << why;
  // Out of range: refused, the value kept.
  dynamic_reconfigure::Reconfigure bad;
  dynamic_reconfigure::IntParameter p;
  p.name = "bitrate";
  p.value = 5;
  bad.request.config.ints.push_back(p);
  ros::service::call(g_streamer + "/set_parameters", bad);
  for (const auto& i : bad.response.config.ints)
  {
    if (i.name == "bitrate")
    {
      EXPECT_EQ(i.value, 800);
    }
  }
}

TEST_F(VideoStreamTest, TheLastViewerGoneTheCameraIdlesAgain)
{
  {
    Collector op;
    ros::Subscriber s1 = nh_.subscribe(g_client_ns + "/image_raw", 10, &Collector::onImage, &op);
    ASSERT_TRUE(waitFor([&] { return op.count() >= 3; }, 30.0));
    EXPECT_TRUE(waitFor([&] { return streamerClients() == 1; }, 5.0));
  }
  EXPECT_TRUE(waitFor([&] { return streamerClients() == 0; }, 10.0)) << streamerClients();
  EXPECT_TRUE(waitFor([&] { return cameraIdle(); }, 10.0)) << diag_.get(cameraDiag()).message;
}

TEST_F(VideoStreamTest, AnUnknownEncoderStopsStartUp)
{
  if (g_mode == "nodelet")
  {
    const std::string name = "/bad_streamer";
    EXPECT_EQ(servosila_test::nodeletLoadFails(
                  g_manager, name, "servosila_engineer/VideoStreamer",
                  [&]
                  {
                    ros::param::set(name + "/encoder", "nosuchh264enc");
                    ros::param::set(name + "/port", 18599);
                    ros::param::set(name + "/mount", "/bad");
                  },
                  "nosuchh264enc"),
              "");
  }
  else
  {
    std::string out;
    const int rc = servosila_test::runProcess(
        {SERVOSILA_STREAMER_EXE, "__name:=bad_streamer", "_encoder:=nosuchh264enc", "_port:=18599", "_mount:=/bad"},
        20.0, &out);
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find("nosuchh264enc"), std::string::npos) << out;
    // A port in use (the streamer under test holds it).
    const int rc2 = servosila_test::runProcess(
        {SERVOSILA_STREAMER_EXE, "__name:=bad_streamer2", "_port:=" + std::to_string(18555), "_mount:=/other"}, 20.0,
        &out);
    EXPECT_EQ(rc2, 1) << out;
    EXPECT_NE(out.find("18555"), std::string::npos) << out;
  }
}

TEST_F(VideoStreamTest, AnAuthFileOthersCanReadStopsStartUp)
{
  const std::string file = g_replay + ".auth";
  std::ofstream(file) << "operator:s3cret\n";
  ASSERT_EQ(chmod(file.c_str(), 0644), 0);
  const std::string needle = "permissions 0644 are too open (others can read it); chmod 600 " + file;
  if (g_mode == "nodelet")
  {
    const std::string name = "/open_auth_streamer";
    EXPECT_EQ(servosila_test::nodeletLoadFails(
                  g_manager, name, "servosila_engineer/VideoStreamer",
                  [&]
                  {
                    ros::param::set(name + "/auth_file", file);
                    ros::param::set(name + "/port", 18596);
                    ros::param::set(name + "/mount", "/open_auth");
                  },
                  needle),
              "");
  }
  else
  {
    std::string out;
    const int rc = servosila_test::runProcess({SERVOSILA_STREAMER_EXE, "__name:=open_auth_streamer",
                                               "_auth_file:=" + file, "_port:=18596", "_mount:=/open_auth"},
                                              20.0, &out);
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find(needle), std::string::npos) << out;
    EXPECT_EQ(out.find("s3cret"), std::string::npos) << "a password in the output: " << out;
  }
  std::remove(file.c_str());
}

// Every interface, no auth_file: one WARN per process saying how to turn
// authentication on, however many mounts the process serves.
TEST_F(VideoStreamTest, NoAuthenticationOnAllInterfacesIsWarnedOnce)
{
  const std::string needle = "without authentication: anyone on the network can watch";
  const auto count = [&](const std::vector<std::string>& lines)
  {
    return std::count_if(lines.begin(), lines.end(),
                         [&](const std::string& l) { return l.find(needle) != std::string::npos; });
  };
  if (g_mode == "nodelet")
  {
    std::vector<std::string> warnings;
    std::mutex m;
    ros::Subscriber rosout = nh_.subscribe<rosgraph_msgs::Log>("/rosout", 100,
                                                               [&](const rosgraph_msgs::Log::ConstPtr& l)
                                                               {
                                                                 std::lock_guard<std::mutex> lock(m);
                                                                 if (l->level == rosgraph_msgs::Log::WARN)
                                                                   warnings.push_back(l->msg);
                                                               });
    ros::ServiceClient load = nh_.serviceClient<nodelet::NodeletLoad>(g_manager + "/load_nodelet");
    ros::ServiceClient unload = nh_.serviceClient<nodelet::NodeletUnload>(g_manager + "/unload_nodelet");
    ASSERT_TRUE(load.waitForExistence(ros::Duration(10.0)));
    // Connected to every /rosout publisher the master lists (the manager among them)
    // before the nodelets log, as nodeletLoadFails does.
    XmlRpc::XmlRpcValue sargs, sresult, state;
    sargs[0] = ros::this_node::getName();
    ASSERT_TRUE(ros::master::execute("getSystemState", sargs, sresult, state, true));
    int publishers = 0;
    for (int i = 0; i < state[0].size(); ++i)
      if (std::string(state[0][i][0]) == "/rosout")
        publishers = state[0][i][1].size();
    ASSERT_TRUE(waitFor([&] { return static_cast<int>(rosout.getNumPublishers()) >= publishers - 1; }, 10.0))
        << rosout.getNumPublishers() << " of " << publishers;
    ros::WallDuration(0.5).sleep();
    for (const std::string name : {"/open_a", "/open_b"})
    {
      ros::param::set(name + "/address", "0.0.0.0");
      ros::param::set(name + "/port", 18597);
      ros::param::set(name + "/mount", name);
      nodelet::NodeletLoad srv;
      srv.request.name = name;
      srv.request.type = "servosila_engineer/VideoStreamer";
      EXPECT_TRUE(load.call(srv) && srv.response.success) << name;
    }
    EXPECT_TRUE(waitFor(
        [&]
        {
          std::lock_guard<std::mutex> lock(m);
          return count(warnings) >= 1;
        },
        10.0));
    ros::WallDuration(1.0).sleep();  // a second warning, if there were one, would be in by now
    {
      std::lock_guard<std::mutex> lock(m);
      EXPECT_EQ(count(warnings), 1) << "once per process, not once per mount";
      for (const auto& w : warnings)
      {
        if (w.find(needle) != std::string::npos)
        {
          EXPECT_NE(w.find("0.0.0.0:18597"), std::string::npos) << w;
          EXPECT_NE(w.find("set auth_file"), std::string::npos) << w;
        }
      }
    }
    for (const std::string name : {"/open_a", "/open_b"})
    {
      nodelet::NodeletUnload srv;
      srv.request.name = name;
      EXPECT_TRUE(unload.call(srv) && srv.response.success) << name;
      ros::param::del(name);
    }
  }
  else
  {
    // The node serves until killed: its first seconds' output.
    std::string out;
    servosila_test::runProcess(
        {SERVOSILA_STREAMER_EXE, "__name:=open_streamer", "_address:=0.0.0.0", "_port:=18597", "_mount:=/open"}, 4.0,
        &out);
    std::vector<std::string> lines;
    std::size_t b = 0;
    for (std::size_t e; (e = out.find('\n', b)) != std::string::npos; b = e + 1)
      lines.push_back(out.substr(b, e - b));
    EXPECT_EQ(count(lines), 1) << out;
    EXPECT_NE(out.find("[ WARN]"), std::string::npos) << out;
  }
}

}  // namespace

// Issue 30: the RTSP server accepts before authentication, so a flood of connections
// could exhaust the file descriptors of the process that holds the cameras. 20 peer
// addresses (127.0.0.2 .. 127.0.0.21: loopback, in the test's own network namespace)
// open 10 connections each, then 127.0.0.1 opens 30: at most ~max_connections (64)
// stay open, at most ~max_connections_per_peer (16) from one address; the viewer, which
// connected before, keeps its frames; once the flood is gone the server holds no more.
TEST_F(VideoStreamTest, AConnectionFloodIsCappedAndTheViewerKeepsItsFrames)
{
  int port = 0;
  ASSERT_TRUE(nh_.getParam(g_streamer + "/port", port));
  Collector op;
  ros::Subscriber s1 = nh_.subscribe(g_client_ns + "/image_raw", 10, &Collector::onImage, &op);
  ASSERT_TRUE(waitFor([&] { return op.count() >= 3; }, 30.0)) << "no frame through RTSP";
  auto value = [&](const std::string& key)
  {
    const auto d = diag_.get(streamerDiag());
    auto it = d.values.find(key);
    return it == d.values.end() ? -1L : std::stol(it->second);
  };
  const long refused_before =
      value("connections closed on arrival (max_connections, max_connections_per_peer; this port)");
  ASSERT_GE(refused_before, 0) << "no such diagnostics value";
  std::vector<int> fds;
  auto open_from = [&](const std::string& source)
  {
    std::string e;
    const int fd = servosila_test::connectFromLoopback(source, port, &e);
    ASSERT_GE(fd, 0) << "connection " << fds.size() << ": " << e;
    fds.push_back(fd);
  };
  for (int peer = 2; peer <= 21; ++peer)
    for (int i = 0; i < 10; ++i)
      open_from("127.0.0." + std::to_string(peer));
  for (int i = 0; i < 30; ++i)
    open_from("127.0.0.1");
  const std::size_t during = op.count();
  const long offered = 230;  // and the viewer's own connection, open before
  EXPECT_TRUE(waitFor(
      [&]
      {
        return value(
                   "connections closed on arrival (max_connections, max_connections_per_peer; "
                   "this port)") -
                   refused_before >=
               offered + 1 - 64;
      },
      10.0))
      << value("connections closed on arrival (max_connections, max_connections_per_peer; this port)") - refused_before
      << " closed on arrival";
  EXPECT_LE(value("connections open (this port)"), 64);
  // The viewer's stream goes on through the flood (10 fps here).
  EXPECT_TRUE(waitFor([&] { return op.count() >= during + 15; }, 10.0)) << op.count() - during << " frames";
  std::printf(
      "flood: %ld offered, %ld closed on arrival, %ld open; the viewer got %zu frames meanwhile\n", offered,
      value("connections closed on arrival (max_connections, max_connections_per_peer; this port)") - refused_before,
      value("connections open (this port)"), op.count() - during);
  for (int fd : fds)
    close(fd);
  EXPECT_TRUE(waitFor([&] { return value("connections open (this port)") <= 2; }, 10.0))
      << value("connections open (this port)") << " connections still open after the flood";
  const std::size_t after = op.count();
  EXPECT_TRUE(waitFor([&] { return op.count() >= after + 10; }, 10.0));
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "video_stream_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  ros::NodeHandle p("~");
  p.getParam("replay_file", g_replay);
  p.getParam("camera_ns", g_camera_ns);
  p.getParam("client_ns", g_client_ns);
  p.getParam("streamer", g_streamer);
  p.getParam("manager", g_manager);
  p.getParam("mode", g_mode);
  p.getParam("max_fps", g_max_fps);
  const int r = RUN_ALL_TESTS();
  spinner.stop();
  return r;
}
