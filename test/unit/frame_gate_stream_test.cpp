// StreamReceiver over a real RTSP stream on loopback with RTP packets lost after the
// jitter buffer (ReceiverConfig::test_drop_every): every frame it passes on shows the
// picture that was captured at its stamp (the frame number drawn into each frame,
// camera/frame_code.h, read back from the decoded picture), stamps only increase, and
// the damaged frames were dropped and counted.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "servosila_engineer/camera/frame_code.h"
#include "servosila_engineer/stream/rtsp_streamer.h"
#include "servosila_engineer/stream/stream_receiver.h"
#include "servosila_test/free_port.h"

namespace st = servosila_engineer::stream;

namespace
{
constexpr std::uint32_t kRgb3 = 'R' | ('G' << 8) | ('B' << 16) | (static_cast<std::uint32_t>('3') << 24);

struct Seen
{
  std::int64_t number;
  std::uint64_t stamp_ns;
  bool has_stamp;
};

// Frames pushed (number -> stamp) and passed on, with the receiver's counts.
struct Session
{
  std::map<std::int64_t, std::uint64_t> pushed;
  std::vector<Seen> seen;
  st::ReceiverStats stats;
};

Session stream(unsigned drop_every, double seconds, bool request_keyframe = true)
{
  Session run;
  st::ServerConfig sc;
  sc.address = "127.0.0.1";
  sc.port = servosila_test::freePort();
  auto server = st::acquireServer(sc);
  st::EncoderConfig ec;
  ec.keyframe_interval = 0.5;
  ec.bitrate = 800;
  std::atomic<bool> active{false};
  st::RtspMount mount(server, "/front_zoom", ec, 2, [&](bool on) { active = on; }, {});
  std::mutex mutex;
  st::ReceiverConfig rc;
  rc.url = "rtsp://127.0.0.1:" + std::to_string(sc.port) + "/front_zoom";
  rc.test_drop_every = drop_every;
  rc.request_keyframe = request_keyframe;
  st::StreamReceiver receiver(rc,
                              [&](const st::DecodedFrame& f)
                              {
                                const std::int64_t n =
                                    servosila_engineer::camera::readFrameCode(f.rgb, f.width, f.height, f.step);
                                std::lock_guard<std::mutex> lock(mutex);
                                run.seen.push_back({n, f.stamp_ns, f.has_stamp});
                              });
  receiver.start();
  constexpr std::uint32_t w = 320, h = 240;
  std::uint32_t number = 1000;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  const auto give_up = end + std::chrono::seconds(20);  // the first client
  while (std::chrono::steady_clock::now() < (active ? end : give_up))
  {
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
    if (!active)
      continue;
    auto data = std::make_shared<std::vector<std::uint8_t>>(static_cast<std::size_t>(w) * h * 3);
    servosila_engineer::camera::drawFrameCode(kRgb3, data->data(), w, h, number);
    st::RawFrame f;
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
    {
      std::lock_guard<std::mutex> lock(mutex);
      run.pushed[number] = f.stamp_ns;
    }
    mount.push(f);
    ++number;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  receiver.stop();
  run.stats = receiver.stats();
  return run;
}

// Every frame passed on: readable, the picture of its stamp, stamps increasing.
void expectWholeAndInOrder(const Session& run)
{
  ASSERT_FALSE(run.seen.empty());
  for (std::size_t i = 0; i < run.seen.size(); ++i)
  {
    const Seen& s = run.seen[i];
    ASSERT_TRUE(s.has_stamp) << i;
    ASSERT_GE(s.number, 0) << "frame " << i << " passed on with an unreadable (damaged) picture";
    const auto p = run.pushed.find(s.number);
    ASSERT_NE(p, run.pushed.end()) << i << ": picture " << s.number << " was never pushed";
    EXPECT_EQ(p->second, s.stamp_ns) << i << ": picture " << s.number << " with another frame's stamp";
    if (i > 0)
    {
      EXPECT_GT(s.stamp_ns, run.seen[i - 1].stamp_ns) << i;
    }
  }
}
}  // namespace

TEST(FrameGateStream, WithoutLossEveryFramePassesWhole)
{
  const Session run = stream(0, 3.0);
  expectWholeAndInOrder(run);
  EXPECT_GT(run.seen.size(), 30u);
  EXPECT_EQ(run.stats.frames, run.seen.size());
  EXPECT_EQ(run.stats.frames_backwards, 0u);
  std::printf("no loss: %zu frames passed, %llu damaged (before the first key frame)\n", run.seen.size(),
              static_cast<unsigned long long>(run.stats.frames_damaged));
}

TEST(FrameGateStream, LostPacketsDropTheDamagedFramesUntilTheNextKeyFrame)
{
  const Session run = stream(25, 6.0);
  expectWholeAndInOrder(run);
  EXPECT_GT(run.stats.frames_damaged, 10u) << "a loss every 25 packets damages frames";
  EXPECT_GT(run.seen.size(), 10u) << "the intact key frames and what follows them pass";
  EXPECT_EQ(run.stats.frames, run.seen.size());
  std::printf("a packet in 25 lost: %zu frames passed, %llu damaged dropped, %llu backwards dropped\n", run.seen.size(),
              static_cast<unsigned long long>(run.stats.frames_damaged),
              static_cast<unsigned long long>(run.stats.frames_backwards));
}

// A lost packet asks for a key frame (RTCP PLI): the frames it costs end within a round
// trip, not at the next periodic key frame (every 0.5 s here, 15 frames). Both runs side
// by side, a packet in 60 lost (about one a second at this picture's size).
TEST(FrameGateStream, ALossAsksForAKeyFrameAndCostsFewerFrames)
{
  const Session waiting = stream(60, 6.0, false);
  const Session asking = stream(60, 6.0, true);
  expectWholeAndInOrder(waiting);
  expectWholeAndInOrder(asking);
  std::printf(
      "a packet in 60 lost, 6 s: key frame on request: %zu passed, %llu damaged dropped; periodic key frames "
      "only: %zu passed, %llu damaged dropped\n",
      asking.seen.size(), static_cast<unsigned long long>(asking.stats.frames_damaged), waiting.seen.size(),
      static_cast<unsigned long long>(waiting.stats.frames_damaged));
  EXPECT_GT(waiting.stats.frames_damaged, 0u) << "the loss damaged nothing: the test proves nothing";
  EXPECT_LT(2 * asking.stats.frames_damaged, waiting.stats.frames_damaged);
  EXPECT_GT(asking.seen.size(), waiting.seen.size());
}
