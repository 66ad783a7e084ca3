#include "pool/channel_registry.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "pool/channel_hash.h"

namespace goniobias::service {
namespace {

TEST(Fnv1a64, MatchesPublishedReferenceValues) {
  // Reference values of FNV-1a 64 (Fowler/Noll/Vo test suite).
  EXPECT_EQ(Fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ULL);
}

TEST(ShardOf, SpreadsSequentialIdsEvenlyOverWorkers) {
  constexpr std::uint32_t kWorkers = 4;
  int count[kWorkers] = {};
  for (int i = 0; i < 4000; ++i) {
    ++count[ShardOf(Fnv1a64("ch" + std::to_string(i)), kWorkers)];
  }
  for (int c : count) EXPECT_NEAR(c, 1000, 150);
}

TEST(ChannelRegistry, InsertsOnceThenFindsTheSameIndex) {
  ChannelRegistry sut(8);
  const auto a = sut.FindOrInsert("alpha");
  const auto b = sut.FindOrInsert("beta");
  EXPECT_EQ(a.outcome, ChannelRegistry::Outcome::kInserted);
  EXPECT_EQ(b.outcome, ChannelRegistry::Outcome::kInserted);
  EXPECT_NE(a.index, b.index);
  const auto again = sut.FindOrInsert("alpha");
  EXPECT_EQ(again.outcome, ChannelRegistry::Outcome::kFound);
  EXPECT_EQ(again.index, a.index);
  EXPECT_EQ(sut.size(), 2u);
  EXPECT_EQ(sut.id(b.index), "beta");
}

TEST(ChannelRegistry, RefusesNewChannelsBeyondCapacityButKeepsFindingKnownOnes) {
  ChannelRegistry sut(3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(sut.FindOrInsert("c" + std::to_string(i)).outcome,
              ChannelRegistry::Outcome::kInserted);
  }
  EXPECT_EQ(sut.FindOrInsert("c3").outcome, ChannelRegistry::Outcome::kChannelLimit);
  EXPECT_EQ(sut.FindOrInsert("c1").outcome, ChannelRegistry::Outcome::kFound);
  EXPECT_EQ(sut.size(), 3u);
}

TEST(ChannelRegistry, RejectsEmptyAndOverlongIds) {
  ChannelRegistry sut(4);
  EXPECT_EQ(sut.FindOrInsert("").outcome, ChannelRegistry::Outcome::kInvalidId);
  EXPECT_EQ(sut.FindOrInsert(std::string(65, 'x')).outcome, ChannelRegistry::Outcome::kInvalidId);
  EXPECT_EQ(sut.FindOrInsert(std::string(64, 'x')).outcome, ChannelRegistry::Outcome::kInserted);
}

TEST(ChannelRegistry, HoldsManyChannelsWithDistinctIndices) {
  ChannelRegistry sut(10000);
  std::set<std::uint32_t> seen;
  for (int i = 0; i < 10000; ++i) {
    const auto l = sut.FindOrInsert("station-7/ch" + std::to_string(i));
    ASSERT_EQ(l.outcome, ChannelRegistry::Outcome::kInserted) << i;
    seen.insert(l.index);
  }
  EXPECT_EQ(seen.size(), 10000u);
  for (int i = 0; i < 10000; i += 97) {
    EXPECT_EQ(sut.FindOrInsert("station-7/ch" + std::to_string(i)).outcome,
              ChannelRegistry::Outcome::kFound);
  }
}

}  // namespace
}  // namespace goniobias::service
