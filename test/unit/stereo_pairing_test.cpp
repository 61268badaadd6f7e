// The stereo pairing core: nearest-by-stamp pairs within max_skew, drops counted, bounded queues.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "servosila_engineer/stereo/stereo_pairing.h"

namespace servosila_engineer
{
namespace stereo
{
namespace
{
using Pairer = StampPairer<int, int>;  // payload: the frame number
using Pairs = std::vector<Pairer::Pair>;

constexpr double kFrame = 1.0 / 30.0;  // s

PairingOptions options(double max_skew, std::size_t max_queue = 5, bool use_period = true)
{
  PairingOptions o;
  o.max_skew = max_skew;
  o.max_queue = max_queue;
  o.use_frame_period = use_period;
  return o;
}

void append(Pairs* all, const Pairs& more)
{
  all->insert(all->end(), more.begin(), more.end());
}

// Feeds n frames per side, the right ones offset by `offset` s, interleaved in stamp order.
Pairs feedOffset(Pairer* p, int n, double offset, double t0 = 100.0)
{
  Pairs all;
  for (int k = 0; k < n; ++k)
  {
    const double tl = t0 + k * kFrame;
    const double tr = tl + offset;
    if (offset >= 0)
    {
      append(&all, p->addLeft(tl, k));
      append(&all, p->addRight(tr, k));
    }
    else
    {
      append(&all, p->addRight(tr, k));
      append(&all, p->addLeft(tl, k));
    }
  }
  return all;
}

TEST(StereoPairing, ExactPairsAreEmittedAtOnce)
{
  Pairer p(options(0.02));
  for (int k = 0; k < 10; ++k)
  {
    const double t = 100.0 + k * kFrame;
    EXPECT_TRUE(p.addLeft(t, k).empty());
    const Pairs out = p.addRight(t, k);  // the pair is complete: no waiting for the next frame
    ASSERT_EQ(out.size(), 1u) << k;
    EXPECT_EQ(out[0].left, k);
    EXPECT_EQ(out[0].right, k);
    EXPECT_DOUBLE_EQ(out[0].skew(), 0.0);
  }
  EXPECT_EQ(p.stats().pairs, 10u);
  EXPECT_EQ(p.stats().droppedTotal(), 0u);
  EXPECT_DOUBLE_EQ(p.stats().max_abs_skew, 0.0);
  EXPECT_EQ(p.queued(Side::kLeft) + p.queued(Side::kRight), 0u);
}

TEST(StereoPairing, ExactMatchingWithZeroSkewDropsAMismatch)
{
  // max_skew 0: an image and its camera_info, which must carry the same stamp.
  Pairer p(options(0.0));
  EXPECT_EQ(p.addLeft(1.0, 1).size(), 0u);
  EXPECT_EQ(p.addRight(1.0, 1).size(), 1u);
  EXPECT_EQ(p.addRight(2.0, 2).size(), 0u);  // its image never comes
  EXPECT_EQ(p.addLeft(3.0, 3).size(), 0u);
  EXPECT_EQ(p.stats().droppedOn(Side::kRight), 1u);
  const Pairs out = p.addRight(3.0, 3);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].left, 3);
  EXPECT_EQ(p.stats().pairs, 2u);
  EXPECT_EQ(p.stats().droppedBy(DropReason::kNoPartner), 1u);
}

TEST(StereoPairing, HalfFrameOffsetsPairEveryFrameWithTheRightSkew)
{
  for (double offset : {0.5 * kFrame, -0.5 * kFrame, 0.45 * kFrame, -0.3 * kFrame, 0.01, -0.016})
  // (|offset| above half a frame is a smaller offset to the neighbouring frame: see TheNearerOfTwoCandidatesWins)
  {
    Pairer p(options(0.02));
    const Pairs out = feedOffset(&p, 60, offset);
    // Every frame pairs with its own partner; at most the last waits for a next frame.
    ASSERT_GE(out.size(), 59u) << offset;
    for (const auto& pair : out)
    {
      EXPECT_EQ(pair.left, pair.right) << offset;
      EXPECT_NEAR(pair.skew(), offset, 1e-9);
    }
    EXPECT_EQ(p.stats().droppedTotal(), 0u) << offset;
    EXPECT_NEAR(p.stats().meanAbsSkew(), std::fabs(offset), 1e-9);
    EXPECT_NEAR(p.stats().max_abs_skew, std::fabs(offset), 1e-9);
    EXPECT_NEAR(p.stats().last_skew, offset, 1e-9);
    EXPECT_LE(p.queued(Side::kLeft) + p.queued(Side::kRight), 2u);
  }
}

TEST(StereoPairing, AShortSkewPairsWithoutWaitingOnceTheFramePeriodIsKnown)
{
  Pairer p(options(0.02));
  EXPECT_TRUE(p.addLeft(0.0, 0).empty());
  EXPECT_TRUE(p.addRight(0.005, 0).empty());            // the next left frame could still be nearer
  EXPECT_EQ(p.addLeft(kFrame, 1).size(), 1u);           // now it is known not to be
  EXPECT_EQ(p.addRight(kFrame + 0.005, 1).size(), 1u);  // period known: at once
}

TEST(StereoPairing, WithoutThePeriodAPairWaitsForTheNextFrame)
{
  Pairer p(options(0.02, 5, false));
  EXPECT_TRUE(p.addLeft(0.0, 0).empty());
  EXPECT_TRUE(p.addRight(0.005, 0).empty());
  EXPECT_TRUE(p.addLeft(kFrame, 1).size() == 1u);
  EXPECT_TRUE(p.addRight(kFrame + 0.005, 1).empty());
  // The other side passing the frame by more than max_skew also ends the wait.
  const Pairs out = p.addRight(kFrame + 0.03, 2);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].left, 1);
  EXPECT_EQ(out[0].right, 1);
}

TEST(StereoPairing, SkewBeyondTheLimitIsNeverPairedAndIsCounted)
{
  Pairer p(options(0.02));
  // 25 ms apart, 100 ms between frames: no frame has a partner within 20 ms.
  Pairs out;
  for (int k = 0; k < 10; ++k)
  {
    append(&out, p.addLeft(k * 0.1, k));
    append(&out, p.addRight(k * 0.1 + 0.025, k));
  }
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(p.stats().pairs, 0u);
  EXPECT_EQ(p.stats().droppedOn(Side::kLeft), 10u);
  EXPECT_EQ(p.stats().droppedOn(Side::kRight), 9u);  // the last right waits for the next left
  EXPECT_EQ(p.stats().droppedBy(DropReason::kNoPartner), 19u);
  // Then within the limit again: used at once.
  append(&out, p.addLeft(1.0, 10));
  append(&out, p.addRight(1.0 + 0.015, 10));
  append(&out, p.addLeft(1.1, 11));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].left, 10);
  EXPECT_EQ(p.stats().droppedOn(Side::kRight), 10u);
}

TEST(StereoPairing, JustInsideAndJustOutsideTheLimit)
{
  Pairer p(options(0.02));
  Pairs out;
  append(&out, p.addLeft(10.0, 0));
  append(&out, p.addRight(10.0199, 0));
  append(&out, p.addLeft(10.1, 1));
  append(&out, p.addRight(10.1201, 1));
  append(&out, p.addLeft(10.2, 2));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].left, 0);
  EXPECT_EQ(p.stats().droppedTotal(), 2u);
  for (const auto& pair : out)
    EXPECT_LE(std::fabs(pair.skew()), 0.02);
}

TEST(StereoPairing, TheNearerOfTwoCandidatesWins)
{
  Pairer p(options(0.02, 5, false));
  Pairs out;
  // Left at 0 and 30 ms, right at 16 ms: 30 ms is nearer (14 < 16) and takes it.
  append(&out, p.addLeft(0.000, 0));
  append(&out, p.addRight(0.016, 0));
  append(&out, p.addLeft(0.030, 1));
  EXPECT_TRUE(out.empty());  // the right's next frame could be nearer still to 30 ms
  append(&out, p.addRight(0.050, 1));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].left, 1);
  EXPECT_EQ(out[0].right, 0);
  EXPECT_EQ(p.stats().droppedBy(DropReason::kNearerFrame), 1u);
  EXPECT_EQ(p.stats().droppedOn(Side::kLeft), 1u);
}

TEST(StereoPairing, OneSideStalledKeepsMemoryBoundedAndRecovers)
{
  Pairer p(options(0.02, 5));
  Pairs out;
  for (int k = 0; k < 5; ++k)
  {
    append(&out, p.addLeft(k * kFrame, k));
    append(&out, p.addRight(k * kFrame + 0.004, k));
  }
  EXPECT_GE(out.size(), 4u);
  // The right camera stalls for 1000 frames: at most max_queue left frames wait.
  for (int k = 5; k < 1005; ++k)
  {
    append(&out, p.addLeft(k * kFrame, k));
    EXPECT_LE(p.queued(Side::kLeft), 5u);
  }
  EXPECT_EQ(p.queued(Side::kRight), 0u);
  EXPECT_GE(p.stats().droppedBy(DropReason::kQueueFull), 990u);
  // It comes back: the left frames it has passed are dropped, the pairs go on.
  const std::size_t before = out.size();
  for (int k = 1005; k < 1010; ++k)
  {
    append(&out, p.addLeft(k * kFrame, k));
    append(&out, p.addRight(k * kFrame + 0.004, k));
  }
  EXPECT_EQ(out.size() - before, 5u);
  for (std::size_t i = before; i < out.size(); ++i)
    EXPECT_EQ(out[i].left, out[i].right);
  EXPECT_LE(p.queued(Side::kLeft) + p.queued(Side::kRight), 5u);
}

TEST(StereoPairing, TheOtherStreamPassingAFrameDropsItWithoutAQueueLimit)
{
  // max_queue large: a frame alone is dropped once the other side passed it by > max_skew.
  Pairer p(options(0.02, 1000));
  Pairs out;
  for (int k = 0; k < 100; ++k)
    append(&out, p.addRight(k * kFrame, k));  // right alone for 100 frames
  EXPECT_EQ(p.queued(Side::kRight), 100u);    // nothing says the left will not come
  append(&out, p.addLeft(99 * kFrame, 99));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].right, 99);
  EXPECT_EQ(p.queued(Side::kRight), 0u);
  EXPECT_EQ(p.stats().droppedOn(Side::kRight), 99u);
}

TEST(StereoPairing, StreamsArrivingInBurstsStillPairByStamp)
{
  // The right frames arrive 4 at a time behind the left ones (a slow transport).
  Pairer p(options(0.02, 8));
  Pairs out;
  for (int burst = 0; burst < 10; ++burst)
  {
    for (int k = burst * 4; k < burst * 4 + 4; ++k)
      append(&out, p.addLeft(k * kFrame, k));
    for (int k = burst * 4; k < burst * 4 + 4; ++k)
      append(&out, p.addRight(k * kFrame - 0.012, k));
  }
  EXPECT_GE(out.size(), 39u);
  for (const auto& pair : out)
    EXPECT_EQ(pair.left, pair.right);
  EXPECT_EQ(p.stats().droppedTotal(), 0u);
}

TEST(StereoPairing, OutOfOrderStampsWithinASideAreSortedOrDroppedAsLate)
{
  Pairer p(options(0.02, 8));
  Pairs out;
  // Left 2 arrives before left 1; the right frames come afterwards: both pair.
  append(&out, p.addLeft(2 * kFrame, 2));
  append(&out, p.addLeft(1 * kFrame, 1));
  append(&out, p.addRight(1 * kFrame + 0.002, 1));
  append(&out, p.addRight(2 * kFrame + 0.002, 2));
  append(&out, p.addLeft(3 * kFrame, 3));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].left, 1);
  EXPECT_EQ(out[0].right, 1);
  EXPECT_EQ(out[1].left, 2);
  EXPECT_EQ(out[1].right, 2);
  // A left frame older than one already paired: dropped as late, not mispaired.
  append(&out, p.addLeft(1.5 * kFrame, 99));
  EXPECT_EQ(p.stats().droppedBy(DropReason::kLate), 1u);
  // A non-finite stamp is late too.
  append(&out, p.addRight(std::nan(""), 98));
  EXPECT_EQ(p.stats().droppedBy(DropReason::kLate), 2u);
  append(&out, p.addRight(3 * kFrame + 0.002, 3));
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[2].left, 3);
  EXPECT_EQ(p.stats().pairs, 3u);
}

TEST(StereoPairing, AClockSteppedBackRestartsThePairingInsteadOfRefusingEverything)
{
  Pairer p(options(0.02, 5));
  const Pairs before = feedOffset(&p, 10, 0.005, 1000.0);
  EXPECT_EQ(before.size(), 10u);
  // The system clock steps back 30 min (NTP): every later stamp is older than all that
  // was settled. Within kClockStep that is a late frame; beyond it, a new start.
  Pairs late;
  append(&late, p.addLeft(1000.0 + 9 * kFrame - 0.5, 50));
  EXPECT_EQ(p.stats().droppedBy(DropReason::kLate), 1u);
  EXPECT_EQ(p.stats().clock_steps, 0u);
  const Pairs after = feedOffset(&p, 10, 0.005, 1000.0 - 1800.0);
  EXPECT_EQ(p.stats().clock_steps, 1u);
  EXPECT_GE(after.size(), 9u);  // at most the frame that found the old state is lost
  for (const auto& pr : after)
    EXPECT_EQ(pr.left, pr.right);
  EXPECT_TRUE(late.empty());
}

TEST(StereoPairing, DifferentRatesPairTheNearestAndDropTheRest)
{
  // Left at 30 fps, right at 15 fps: every right pairs with the nearest left.
  Pairer p(options(0.02, 5));
  Pairs out;
  for (int k = 0; k < 60; ++k)
  {
    append(&out, p.addLeft(k * kFrame, k));
    if (k % 2 == 0)
      append(&out, p.addRight(k * kFrame + 0.003, k));
  }
  EXPECT_GE(out.size(), 29u);
  for (const auto& pair : out)
    EXPECT_EQ(pair.left, pair.right);
  EXPECT_GE(p.stats().droppedOn(Side::kLeft), 29u);
  EXPECT_EQ(p.stats().droppedOn(Side::kRight), 0u);
}

TEST(StereoPairing, ClearForgetsTheQueuesButKeepsTheStatistics)
{
  Pairer p(options(0.02));
  feedOffset(&p, 5, 0.0);
  p.addLeft(200.0, 1);
  EXPECT_EQ(p.queued(Side::kLeft), 1u);
  p.clear();
  EXPECT_EQ(p.queued(Side::kLeft), 0u);
  EXPECT_EQ(p.stats().pairs, 5u);
  // After a clear, older stamps are welcome again (a restarted stream, a rewound bag).
  EXPECT_EQ(feedOffset(&p, 3, 0.0, 1.0).size(), 3u);
}

TEST(StereoPairing, BadOptionsAreRefused)
{
  EXPECT_THROW(StampPairing{options(-0.001)}, std::invalid_argument);
  EXPECT_THROW(StampPairing{options(std::nan(""))}, std::invalid_argument);
  EXPECT_THROW(StampPairing{options(0.02, 0)}, std::invalid_argument);
}

TEST(StereoPairing, PayloadsMoveThroughAndDroppedOnesAreReleased)
{
  StampPairer<std::unique_ptr<std::string>, std::unique_ptr<std::string>> p(options(0.0));
  p.addLeft(1.0, std::make_unique<std::string>("l1"));
  p.addLeft(2.0, std::make_unique<std::string>("l2"));
  auto out = p.addRight(2.0, std::make_unique<std::string>("r2"));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(*out[0].left, "l2");
  EXPECT_EQ(*out[0].right, "r2");
  EXPECT_EQ(p.stats().droppedOn(Side::kLeft), 1u);
  EXPECT_EQ(p.queued(Side::kLeft), 0u);
}

}  // namespace
}  // namespace stereo
}  // namespace servosila_engineer
