// stream::FrameGate (what the operator side passes on), urlWithoutUserinfo and
// hasIdrSlice: sequences of access units and frames with the verdicts and counts exact.
#include <gtest/gtest.h>

#include <vector>

#include "servosila_engineer/stream/frame_stamp.h"
#include "servosila_engineer/stream/stream_receiver.h"

namespace s = servosila_engineer::stream;
using V = s::FrameGate::Verdict;

namespace
{
constexpr std::uint64_t kMs = 1000000;

// One AU, then its decoded frame: whether it was passed on.
V feed(s::FrameGate* g, bool missing, bool key, std::uint64_t stamp_ms, bool has_stamp = true)
{
  const bool passed = g->accessUnit(missing, key, has_stamp);
  return g->frame(true, passed, has_stamp, stamp_ms * kMs);
}
}  // namespace

TEST(FrameGate, WaitsForTheFirstKeyFrame)
{
  s::FrameGate g;
  EXPECT_EQ(feed(&g, false, false, 1), V::kDamaged);
  EXPECT_EQ(feed(&g, false, false, 2), V::kDamaged);
  EXPECT_EQ(feed(&g, false, true, 3), V::kPass);
  EXPECT_EQ(feed(&g, false, false, 4), V::kPass);
  EXPECT_EQ(g.damaged(), 2u);
  EXPECT_EQ(g.backwards(), 0u);
}

TEST(FrameGate, AGapDropsEveryFrameUntilTheNextKeyFrame)
{
  s::FrameGate g;
  EXPECT_EQ(feed(&g, false, true, 10), V::kPass);
  EXPECT_EQ(feed(&g, false, false, 20), V::kPass);
  EXPECT_EQ(feed(&g, true, false, 30), V::kDamaged);   // packets missing
  EXPECT_EQ(feed(&g, false, false, 40), V::kDamaged);  // whole, but its reference chain is not
  EXPECT_EQ(feed(&g, false, false, 50), V::kDamaged);
  EXPECT_EQ(feed(&g, false, true, 60), V::kPass);  // the next key frame
  EXPECT_EQ(feed(&g, false, false, 70), V::kPass);
  EXPECT_EQ(g.damaged(), 3u);
  EXPECT_EQ(g.backwards(), 0u);
}

TEST(FrameGate, ADamagedKeyFrameDoesNotRepairTheChain)
{
  s::FrameGate g;
  EXPECT_EQ(feed(&g, false, true, 10), V::kPass);
  EXPECT_EQ(feed(&g, true, false, 20), V::kDamaged);
  EXPECT_EQ(feed(&g, true, true, 30), V::kDamaged);  // a key frame with packets missing
  EXPECT_EQ(feed(&g, false, false, 40), V::kDamaged);
  EXPECT_EQ(feed(&g, false, true, 50), V::kPass);
  EXPECT_EQ(g.damaged(), 3u);
}

TEST(FrameGate, AnAccessUnitWithoutItsStampIsDamagedOnceTheStreamHadStamps)
{
  s::FrameGate g;
  EXPECT_EQ(feed(&g, false, true, 10), V::kPass);
  // The SEI travels in the AU's first packet: no stamp, that packet was lost (the
  // issue's case: such a frame was published with the time it was received).
  EXPECT_EQ(feed(&g, false, false, 0, false), V::kDamaged);
  EXPECT_EQ(feed(&g, false, false, 30), V::kDamaged);
  EXPECT_EQ(feed(&g, false, true, 40), V::kPass);
  EXPECT_EQ(g.damaged(), 2u);
}

TEST(FrameGate, AStreamWithoutStampsPasses)
{
  s::FrameGate g;
  EXPECT_EQ(feed(&g, false, true, 0, false), V::kPass);
  EXPECT_EQ(feed(&g, false, false, 0, false), V::kPass);
  EXPECT_EQ(g.damaged(), 0u);
  EXPECT_EQ(g.backwards(), 0u);
}

TEST(FrameGate, AStampNotAfterTheLastIsDroppedAndCounted)
{
  s::FrameGate g;
  EXPECT_EQ(feed(&g, false, true, 100), V::kPass);
  EXPECT_EQ(feed(&g, false, false, 400), V::kPass);  // 0.3 s ahead, as in the issue
  EXPECT_EQ(feed(&g, false, false, 200), V::kBackwards);
  EXPECT_EQ(feed(&g, false, false, 400), V::kBackwards);  // equal is not later
  EXPECT_EQ(feed(&g, false, false, 401), V::kPass);
  EXPECT_EQ(g.backwards(), 2u);
  EXPECT_EQ(g.damaged(), 0u);
}

// The robot's clock set back (issue 30): every frame would count as backwards and the
// operator's view would freeze until the stamps passed the old ones. A step back of
// more than 1 s starts the gate again; a smaller one is still a frame out of order.
TEST(FrameGate, AClockSetBackByMoreThanASecondStartsAgain)
{
  s::FrameGate g;
  const std::uint64_t s1 = 1000;  // ms
  EXPECT_EQ(feed(&g, false, true, 100 * s1), V::kPass);
  EXPECT_EQ(feed(&g, false, false, 100 * s1 + s1 / 10), V::kPass);
  EXPECT_EQ(feed(&g, false, false, 40 * s1), V::kPass);  // set back by a minute
  EXPECT_EQ(feed(&g, false, false, 40 * s1 + s1 / 10), V::kPass);
  EXPECT_EQ(feed(&g, false, false, 40 * s1 + s1 / 20), V::kBackwards);  // 50 ms back: out of order
  EXPECT_EQ(feed(&g, false, false, 39 * s1 + s1 / 10), V::kBackwards);  // exactly 1 s back: still out of order
  EXPECT_EQ(g.clockSteps(), 1u);
  EXPECT_EQ(g.backwards(), 2u);
}

TEST(FrameGate, AFrameWithNoKnownAccessUnitIsDamaged)
{
  s::FrameGate g;
  EXPECT_TRUE(g.accessUnit(false, true, true));
  EXPECT_EQ(g.frame(false, false, false, 0), V::kDamaged);
  EXPECT_EQ(g.damaged(), 1u);
}

TEST(FrameGate, ARestartWaitsForAKeyFrameAndKeepsTheLastStamp)
{
  s::FrameGate g;
  EXPECT_EQ(feed(&g, false, true, 100), V::kPass);
  g.restart();
  EXPECT_EQ(feed(&g, false, false, 200), V::kDamaged);
  EXPECT_EQ(feed(&g, false, true, 50), V::kBackwards);  // older than what was passed on
  EXPECT_EQ(feed(&g, false, false, 300), V::kPass);
  EXPECT_EQ(g.damaged(), 1u);
  EXPECT_EQ(g.backwards(), 1u);
}

TEST(FrameGate, MixedSequenceCountsExactly)
{
  s::FrameGate g;
  // key, P, P(gap), P, key, P(back), P, P(no stamp), key, P
  const struct
  {
    bool missing, key, has_stamp;
    std::uint64_t ms;
    V want;
  } seq[] = {
      {false, true, true, 1, V::kPass},    {false, false, true, 2, V::kPass},
      {true, false, true, 3, V::kDamaged}, {false, false, true, 4, V::kDamaged},
      {false, true, true, 5, V::kPass},    {false, false, true, 5, V::kBackwards},
      {false, false, true, 7, V::kPass},   {false, false, false, 0, V::kDamaged},
      {false, true, true, 9, V::kPass},    {false, false, true, 10, V::kPass},
  };
  for (const auto& a : seq)
    EXPECT_EQ(feed(&g, a.missing, a.key, a.ms, a.has_stamp), a.want) << a.ms;
  EXPECT_EQ(g.damaged(), 3u);
  EXPECT_EQ(g.backwards(), 1u);
}

TEST(UrlWithoutUserinfo, StripsUserAndPassword)
{
  EXPECT_EQ(s::urlWithoutUserinfo("rtsp://op:s3cret@robot:8554/front_zoom"), "rtsp://robot:8554/front_zoom");
  EXPECT_EQ(s::urlWithoutUserinfo("rtsp://op@robot/x"), "rtsp://robot/x");
  EXPECT_EQ(s::urlWithoutUserinfo("rtsp://a:b@c@robot:8554"), "rtsp://robot:8554");
  // A password with '/' (review: the first version stopped at it and kept the password).
  EXPECT_EQ(s::urlWithoutUserinfo("rtsp://op:pa/ss@robot:8554/front_zoom"), "rtsp://robot:8554/front_zoom");
  EXPECT_EQ(s::urlWithoutUserinfo("rtsp://op:p?w#@robot:8554/x"), "rtsp://robot:8554/x");
  EXPECT_EQ(s::urlWithoutUserinfo("robot:8554"), "robot:8554");
  EXPECT_TRUE(s::urlHasUserinfo("rtsp://op:pw@robot/x"));
  EXPECT_FALSE(s::urlHasUserinfo("rtsp://robot/x"));
}

TEST(HasIdrSlice, FindsTypeFiveOnly)
{
  const std::vector<std::uint8_t> idr = {0, 0, 0, 1, 0x67, 0x42, 0, 0, 0, 1, 0x68, 0xce, 0, 0, 0, 1, 0x65, 0x88};
  const std::vector<std::uint8_t> p = {0, 0, 0, 1, 0x06, 0x05, 0x01, 0, 0, 0, 1, 0x41, 0x9a};
  EXPECT_TRUE(s::hasIdrSlice(idr.data(), idr.size()));
  EXPECT_FALSE(s::hasIdrSlice(p.data(), p.size()));
  EXPECT_FALSE(s::hasIdrSlice(nullptr, 0));
}
