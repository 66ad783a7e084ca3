// Shard mapping of service instances (service/shard/shard_filter.h): stable, balanced, and
// independent of the worker mapping inside an instance.
#include "shard/shard_filter.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>

namespace goniobias::service {
namespace {

std::string Id(int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "ch%05d", i);  // the simulator's ids
  return buf;
}

// The mapping written out from its definition (FNV-1a 64 of the id's bytes, then murmur3 fmix64,
// then (h ^ h >> 32) mod n), independently of shard_filter.h and channel_hash.h.
std::uint32_t ReferenceShard(std::string_view id, std::uint32_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64 offset basis
  for (const unsigned char c : id) {
    h ^= c;
    h *= 0x100000001b3ULL;  // FNV-1a 64 prime
  }
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ULL;
  h ^= h >> 33;
  return static_cast<std::uint32_t>((h ^ (h >> 32)) % n);
}

TEST(ShardOfChannel, IsStableAcrossCallsAndPinnedForKnownIds) {
  // Pinned: the mapping is a contract between processes (and versions) of one deployment. A change
  // of the hash, the finaliser or the fold moves channels between running instances.
  // FNV-1a 64 test vectors of its specification.
  static_assert(Fnv1a64("") == 0xcbf29ce484222325ULL);
  static_assert(Fnv1a64("a") == 0xaf63dc4c8601ec8cULL);
  static_assert(Fnv1a64("foobar") == 0x85944171f73967e8ULL);
  // Known ids, computed by hand from the definition (and by ReferenceShard below); compile time:
  // constexpr, no heap.
  static_assert(ShardOfChannel("ch00000", 1) == 0);
  static_assert(ShardOfChannel("ch00000", 3) == 0);
  static_assert(ShardOfChannel("ch00001", 3) == 1);
  static_assert(ShardOfChannel("ch00042", 3) == 2);
  EXPECT_EQ(ShardOfChannel("ch00000", 16), 4u);
  EXPECT_EQ(ShardOfChannel("ch00001", 16), 9u);
  EXPECT_EQ(ShardOfChannel("ch00002", 7), 5u);
  EXPECT_EQ(ShardOfChannel("ch12345", 5), 0u);
  // Shards follow sensors: a channel "SENSOR/..." hashes its sensor id "radar-7".
  EXPECT_EQ(ShardOfChannel("radar-7/az", 7), 4u);
  EXPECT_EQ(ShardOfChannel("radar-7/az", 7), ReferenceShard("radar-7", 7));
  EXPECT_EQ(ShardOfChannel("ch00000", 3), ShardOfChannel(std::string("ch00000"), 3));
  // And the definition over many ids and shard counts.
  for (int i = 0; i < 2000; ++i) {
    const std::string id = Id(i);
    for (std::uint32_t n = 1; n <= 16; ++n) {
      ASSERT_EQ(ShardOfChannel(id, n), ReferenceShard(id, n)) << id << " of " << n;
    }
  }
}

TEST(ShardOfChannel, SpreadsSequentialIdsEvenlyOverShards) {
  for (std::uint32_t n : {2u, 3u, 5u}) {
    std::map<std::uint32_t, int> count;
    constexpr int kIds = 30000;
    for (int i = 0; i < kIds; ++i) ++count[ShardOfChannel(Id(i), n)];
    for (std::uint32_t k = 0; k < n; ++k) {
      EXPECT_NEAR(count[k], kIds / static_cast<double>(n), kIds / 50.0)
          << "shard " << k << " of " << n;
    }
  }
}

TEST(ShardOfChannel, IsIndependentOfTheWorkerMapping) {
  // 3 shards x 3 workers: with the workers' own function every channel of shard k would sit on
  // worker k. Each shard's channels must spread over all workers.
  constexpr std::uint32_t kShards = 3, kWorkers = 3;
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> cell;
  constexpr int kIds = 27000;
  for (int i = 0; i < kIds; ++i) {
    const std::string id = Id(i);
    ++cell[{ShardOfChannel(id, kShards), ShardOf(Fnv1a64(id), kWorkers)}];
  }
  for (std::uint32_t s = 0; s < kShards; ++s) {
    for (std::uint32_t w = 0; w < kWorkers; ++w) {
      EXPECT_NEAR(cell[std::make_pair(s, w)], kIds / 9.0, kIds / 90.0)
          << "shard " << s << " worker " << w;
    }
  }
}

TEST(ShardOfChannel, AllChannelsOfASensorShareOneShard) {
  // 40 sensors x 25 channels each ("SENSOR/FLIGHT-k"): every sensor's channels on one shard, and
  // the sensors still spread over the shards.
  constexpr std::uint32_t kShards = 4;
  std::map<std::uint32_t, int> sensors_per_shard;
  for (int s = 0; s < 40; ++s) {
    const std::string sensor = "THEO-" + std::to_string(s);
    const std::uint32_t shard = ShardOfSensor(sensor, kShards);
    ++sensors_per_shard[shard];
    ShardFilter owner(shard, kShards);
    for (int k = 0; k < 25; ++k) {
      const std::string channel = sensor + "/FLIGHT-" + std::to_string(k);
      EXPECT_EQ(ShardOfChannel(channel, kShards), shard) << channel;
      EXPECT_TRUE(owner.Owns(channel)) << channel;
    }
  }
  EXPECT_EQ(sensors_per_shard.size(), kShards);
  for (const auto& [shard, n] : sensors_per_shard) EXPECT_GE(n, 4) << "shard " << shard;
}

TEST(ShardFilter, AnExplicitSensorMapMovesAChannelToItsSensorsShard) {
  const core::SensorMap map = {{"cam-east", "THEO-2"}, {"THEO-2/FLIGHT-1", "THEO-9"}};
  constexpr std::uint32_t kShards = 3;
  EXPECT_EQ(ShardOfChannel("cam-east", map, kShards), ShardOfSensor("THEO-2", kShards));
  EXPECT_EQ(ShardOfChannel("THEO-2/FLIGHT-1", map, kShards), ShardOfSensor("THEO-9", kShards));
  EXPECT_EQ(ShardOfChannel("THEO-2/FLIGHT-2", map, kShards), ShardOfSensor("THEO-2", kShards));
  EXPECT_EQ(ShardOfSensor("THEO-2", kShards), ReferenceShard("THEO-2", kShards));
  ShardFilter theo2(ShardOfSensor("THEO-2", kShards), kShards, &map);
  EXPECT_TRUE(theo2.Owns("cam-east"));
  EXPECT_TRUE(theo2.Owns("THEO-2/FLIGHT-2"));
  EXPECT_EQ(theo2.Owns("THEO-2/FLIGHT-1"),
            ShardOfSensor("THEO-9", kShards) == ShardOfSensor("THEO-2", kShards));
}

TEST(ShardFilter, OwnsItsShardCountsTheOthersAndPassesInvalidIdsOn) {
  ShardFilter sut(1, 3);
  int owned = 0;
  std::uint64_t others = 0;
  for (int i = 0; i < 300; ++i) {
    const std::string id = Id(i);
    const bool mine = ShardOfChannel(id, 3) == 1;
    EXPECT_EQ(sut.Owns(id, 2), mine) << id;
    owned += mine;
    others += mine ? 0 : 2;
  }
  EXPECT_GT(owned, 50);
  EXPECT_EQ(sut.other_shard_samples(), others);
  EXPECT_TRUE(sut.Owns(""));                    // the pool counts it invalid
  EXPECT_TRUE(sut.Owns(std::string(65, 'x')));  // longer than string<64>
  EXPECT_EQ(sut.other_shard_samples(), others);
  ShardFilter single(0, 1);
  EXPECT_TRUE(single.Owns("anything"));
  EXPECT_EQ(single.other_shard_samples(), 0u);
}

}  // namespace
}  // namespace goniobias::service
