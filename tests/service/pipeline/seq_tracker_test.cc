// The seq and timeline rules of one channel, without a pool: what each seq is taken for, what
// it counts, and when a run of old stamps is a new timeline.
#include "pipeline/seq_tracker.h"

#include <gtest/gtest.h>

namespace goniobias::service {
namespace {

TEST(SeqTracker, CountsGapsAndTakesThemBackWhenTheSkippedSeqArrives) {
  SeqTracker sut;
  ChannelCounters cc;
  EXPECT_EQ(sut.Classify(100, cc), SeqClass::kNew);
  EXPECT_EQ(sut.Classify(104, cc), SeqClass::kNew);  // 101, 102, 103 missing
  EXPECT_EQ(cc.seq_gaps.load(), 3u);
  EXPECT_EQ(sut.Classify(102, cc), SeqClass::kLate);
  EXPECT_EQ(cc.seq_gaps.load(), 2u);
  EXPECT_EQ(cc.seq_reordered.load(), 1u);
  EXPECT_EQ(sut.Classify(102, cc), SeqClass::kDuplicate);
  EXPECT_EQ(sut.Classify(104, cc), SeqClass::kDuplicate);
  EXPECT_EQ(sut.Classify(104 - 64, cc), SeqClass::kOld);
  EXPECT_EQ(cc.seq_gaps.load(), 2u) << "duplicates and old seqs are no gaps";
}

TEST(SeqTracker, OurOwnQueueOverflowDropsAreNoGaps) {
  SeqTracker sut;
  ChannelCounters cc;
  EXPECT_EQ(sut.Classify(1, cc), SeqClass::kNew);
  cc.rejected[static_cast<std::size_t>(RejectReason::kQueueOverflow)].store(2);
  EXPECT_EQ(sut.Classify(5, cc), SeqClass::kNew);  // 2, 3, 4 skipped: two were ours
  EXPECT_EQ(cc.seq_gaps.load(), 1u);
  EXPECT_EQ(sut.Classify(8, cc), SeqClass::kNew);  // the credit is spent: both are gaps
  EXPECT_EQ(cc.seq_gaps.load(), 3u);
}

TEST(SeqTracker, ANewTimelineNeedsItsRunInTimeOrder) {
  SeqTracker sut;
  const SeqRules rules{3, 0};
  EXPECT_FALSE(sut.NewTimeline(100, rules));
  EXPECT_FALSE(sut.NewTimeline(200, rules));
  EXPECT_FALSE(sut.NewTimeline(150, rules)) << "out of order among itself: the run starts over";
  EXPECT_FALSE(sut.NewTimeline(160, rules));
  EXPECT_TRUE(sut.NewTimeline(170, rules));
  EXPECT_FALSE(sut.NewTimeline(180, rules)) << "the run restarts after a new timeline";
  EXPECT_FALSE(sut.NewTimeline(1, SeqRules{0, 0})) << "0: never";
}

TEST(SeqTracker, AcceptingEndsTheBackwardsRun) {
  SeqTracker sut;
  const SeqRules rules{2, 0};
  EXPECT_FALSE(sut.NewTimeline(100, rules));
  sut.Accept(7, false);
  EXPECT_FALSE(sut.NewTimeline(110, rules)) << "the run counted from the accepted sample on";
  EXPECT_TRUE(sut.NewTimeline(120, rules));
  EXPECT_EQ(sut.last_seq(), 7u);
  EXPECT_TRUE(sut.has_seq());
}

TEST(SeqTracker, ARestoredChannelTakesItsRefillInOrderAndWithinReach) {
  SeqTracker sut;
  ChannelCounters cc;
  const SeqRules rules{16, 4};
  sut.Restore(100, rules);
  EXPECT_EQ(sut.Classify(99, cc), SeqClass::kDuplicate) << "received by the instance before";
  EXPECT_FALSE(sut.TakeAsRefill(90, 5, rules)) << "beyond the history's reach: the refill ends";
  EXPECT_FALSE(sut.TakeAsRefill(98, 5, rules)) << "ended for good";

  SeqTracker again;
  again.Restore(100, rules);
  EXPECT_TRUE(again.TakeAsRefill(97, 5, rules));
  EXPECT_TRUE(again.TakeAsRefill(98, 6, rules));
  EXPECT_FALSE(again.TakeAsRefill(98, 7, rules)) << "not after the refill's previous seq";
}

TEST(SeqTracker, ANewTimelineForgetsTheSeenSeqsAndCountsTheReset) {
  SeqTracker sut;
  ChannelCounters cc;
  EXPECT_EQ(sut.Classify(500, cc), SeqClass::kNew);
  sut.Accept(500, false);
  sut.StartTimeline(3, cc);
  EXPECT_EQ(cc.timeline_resets.load(), 1u);
  EXPECT_FALSE(sut.has_seq());
  EXPECT_EQ(sut.Classify(4, cc), SeqClass::kNew);
  EXPECT_EQ(cc.seq_gaps.load(), 0u);
}

}  // namespace
}  // namespace goniobias::service
