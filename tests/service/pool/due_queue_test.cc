// The due-estimate queue alone: each slot once, oldest first, and the defer rule that lets
// samples go first without starving an estimate.
#include "pool/due_queue.h"

#include <gtest/gtest.h>

#include <vector>

namespace goniobias::service {
namespace {

TEST(DueQueue, HoldsEachSlotOnceInTheOrderItFellDue) {
  DueQueue sut(8, 100, 1000);
  sut.Mark(3, false, 1);
  sut.Mark(5, true, 2);
  sut.Mark(3, true, 3);  // already waiting: keeps its place, now also by period
  EXPECT_EQ(sut.size(), 2u);
  EXPECT_TRUE(sut.queued(3));
  std::vector<DueQueue::Due> ran;
  sut.RunAllowed(
      0, [] { return std::size_t{0}; }, [&](const DueQueue::Due& d) { ran.push_back(d); });
  ASSERT_EQ(ran.size(), 2u);
  EXPECT_EQ(ran[0].idx, 3u);
  EXPECT_TRUE(ran[0].by_period);
  EXPECT_EQ(ran[0].round, 1u) << "the round it first fell due in";
  EXPECT_EQ(ran[1].idx, 5u);
  EXPECT_FALSE(sut.queued(3));
  sut.Mark(3, false, 9);
  EXPECT_EQ(sut.size(), 1u) << "queued again once taken";
}

TEST(DueQueue, AboveTheDeferMarkOneEstimateRunsPerForcedEveryMessages) {
  DueQueue sut(8, 10, 100);
  for (std::uint32_t i = 0; i < 4; ++i) sut.Mark(i, false, 0);
  int ran = 0;
  const auto deep = [] { return std::size_t{50}; };  // the queue stays above the mark
  const auto run = [&](const DueQueue::Due&) { ++ran; };
  sut.RunAllowed(64, deep, run);
  EXPECT_EQ(ran, 0);
  sut.RunAllowed(64, deep, run);  // 128 messages taken: one estimate
  EXPECT_EQ(ran, 1);
  sut.RunAllowed(64, deep, run);
  EXPECT_EQ(ran, 1) << "the credit restarted";
  // Below the mark: they run until the queue reaches it again.
  std::size_t depth = 0;
  sut.RunAllowed(
      0, [&] { return depth; },
      [&](const DueQueue::Due&) {
        ++ran;
        depth += 6;  // samples arrived meanwhile
      });
  EXPECT_EQ(ran, 3) << "two more, then the queue was at the mark";
  EXPECT_EQ(sut.size(), 1u);
}

}  // namespace
}  // namespace goniobias::service
