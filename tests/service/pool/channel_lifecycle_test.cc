// Channel lifecycle: slots freed after expiry and reused (registry generations, tombstones), the
// per-sensor quota, and the accounting identity after releases. No DDS; runs under TSan.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "pool/channel_registry.h"
#include "pool/worker_pool.h"
#include "pool_test_util.h"
#include "test_clock.h"
#include "test_units.h"

namespace goniobias::service {
namespace {

using testing::MakeChannel;
using testing::PlanarChannel;
using testing::RecordingSink;
using testing::TestClock;
using testing::WaitFor;

TEST(ChannelRegistryLifecycle, AReleasedSlotIsReusedUnderANewGeneration) {
  ChannelRegistry sut(2);
  const auto a = sut.FindOrInsert("alpha");
  ASSERT_EQ(sut.FindOrInsert("beta").outcome, ChannelRegistry::Outcome::kInserted);
  EXPECT_EQ(sut.FindOrInsert("gamma").outcome, ChannelRegistry::Outcome::kChannelLimit);
  const std::uint32_t g_alpha = sut.generation(a.index);
  EXPECT_TRUE(ChannelRegistry::IsLive(g_alpha));

  sut.Release(a.index);
  EXPECT_FALSE(ChannelRegistry::IsLive(sut.generation(a.index)));
  ChannelIdCopy copy;
  EXPECT_FALSE(sut.CopyId(a.index, &copy));  // a free slot has no id
  EXPECT_EQ(sut.Find("alpha").outcome, ChannelRegistry::Outcome::kChannelLimit);  // absent
  EXPECT_EQ(sut.live(), 1u);

  const auto g = sut.FindOrInsert("gamma");
  ASSERT_EQ(g.outcome, ChannelRegistry::Outcome::kInserted);
  EXPECT_EQ(g.index, a.index);  // the freed slot
  EXPECT_NE(sut.generation(g.index), g_alpha);
  EXPECT_TRUE(ChannelRegistry::IsLive(sut.generation(g.index)));
  ASSERT_TRUE(sut.CopyId(g.index, &copy));
  EXPECT_EQ(copy.view(), "gamma");
  EXPECT_EQ(copy.generation, sut.generation(g.index));
  EXPECT_EQ(sut.FindOrInsert("beta").outcome, ChannelRegistry::Outcome::kFound);
  EXPECT_EQ(sut.size(), 2u);  // never more indices than capacity
}

TEST(ChannelRegistryLifecycle, ThousandsOfReleaseCyclesKeepLookupsExact) {
  // Every release leaves a tombstone: without the rebuild the table would fill with them and a
  // probe for a new id would never end.
  ChannelRegistry sut(3);
  std::vector<std::string> live = {"k0", "k1", "k2"};
  for (const auto& id : live)
    ASSERT_EQ(sut.FindOrInsert(id).outcome, ChannelRegistry::Outcome::kInserted);
  for (int i = 3; i < 5000; ++i) {
    const std::string& victim = live[static_cast<std::size_t>(i % 3)];
    const auto found = sut.Find(victim);
    ASSERT_EQ(found.outcome, ChannelRegistry::Outcome::kFound) << victim;
    sut.Release(found.index);
    const std::string fresh = "k" + std::to_string(i);
    const auto ins = sut.FindOrInsert(fresh);
    ASSERT_EQ(ins.outcome, ChannelRegistry::Outcome::kInserted) << fresh;
    ASSERT_EQ(sut.id(ins.index), fresh);
    EXPECT_EQ(sut.Find(victim).outcome, ChannelRegistry::Outcome::kChannelLimit) << victim;
    live[static_cast<std::size_t>(i % 3)] = fresh;
  }
  for (const auto& id : live) EXPECT_EQ(sut.Find(id).outcome, ChannelRegistry::Outcome::kFound);
  EXPECT_EQ(sut.live(), 3u);
  EXPECT_EQ(sut.size(), 3u);
}

PoolOptions LifecycleOptions() {
  PoolOptions o;
  o.workers = 2;
  o.queue_capacity = 4096;
  o.max_channels = 4;
  o.channel.window_samples = 128;
  o.channel.min_samples = 12;
  o.channel.recompute_every_samples = 1000;  // no estimate before the final one
  o.estimate_period_ms = 0;
  o.idle_wait_us = 1000;
  // Long against any stall of a loaded (or TSan) run, so that a good channel never expires
  // mid-stream; the tests wait for the expiry, never sleep for it.
  o.channel_expiry_ns = 1'000'000'000;
  return o;
}

InputSample NaNSample() {
  InputSample s;
  s.seq = 1;
  s.sample.t_ns = 1'000'000'000;
  s.sample.beta_rad = std::numeric_limits<double>::quiet_NaN();
  s.sample.alpha_rad = 0.1;
  s.sample.sigma_beta_rad = s.sample.sigma_alpha_rad = 1e-5;
  return s;
}

// received = accepted + every rejection, over live and freed channels and the service-wide
// refusals: nothing lost in silence.
void ExpectServiceIdentity(const WorkerPool& pool) {
  std::uint64_t received = pool.retired_counters().received.load();
  std::uint64_t accepted = pool.retired_counters().accepted.load();
  std::uint64_t rejected = 0;
  for (const auto& r : pool.retired_counters().rejected) rejected += r.load();
  for (std::uint32_t i = 0; i < pool.registry().size(); ++i) {
    const ChannelCounters& c = pool.channel_counters(i);
    EXPECT_EQ(c.received.load(), c.accepted.load() + c.rejected_total()) << "slot " << i;
    received += c.received.load();
    accepted += c.accepted.load();
    rejected += c.rejected_total();
  }
  const IngestCounters& in = pool.ingest_counters();
  const std::uint64_t outside = in.rejected_channel_limit.load() +
                                in.rejected_invalid_channel_id.load() +
                                in.rejected_sensor_quota.load();
  EXPECT_EQ(received, accepted + rejected);
  EXPECT_GT(received + outside, 0u);
}

TEST(ChannelLifecycle, SlotsTakenByAFloodOfNaNIdsAreFreedAfterExpiryForNewGoodChannels) {
  RecordingSink sink;
  WorkerPool sut(LifecycleOptions(), &sink);
  sut.Start();
  // The flood: ten ids, one NaN each; four get slots, six are refused channel_limit.
  int limited = 0;
  for (int k = 0; k < 10; ++k) {
    if (sut.Submit("flood/" + std::to_string(k), NaNSample(), 1) == SubmitResult::kChannelLimit) {
      ++limited;
    }
  }
  EXPECT_EQ(limited, 6);
  // The workers retire the four idle channels; the producer frees them at its next Submit.
  ASSERT_TRUE(WaitFor([&] { return sut.retire_pending() == 4; }));
  std::mt19937_64 rng(11);
  std::vector<PlanarChannel> good;
  good.reserve(4);
  for (int k = 0; k < 4; ++k) good.push_back(MakeChannel(rng));
  for (std::uint64_t i = 0; i < 120; ++i) {
    for (int k = 0; k < 4; ++k) {
      ASSERT_EQ(sut.Submit("good/" + std::to_string(k), good[k].At(i, rng), 2),
                SubmitResult::kQueued)
          << "sample " << i << " of good/" << k;
    }
  }
  EXPECT_EQ(sut.ingest_counters().channels_expired.load(), 4u);
  sut.StopAndDrain();
  const auto got = sink.snapshot();
  for (int k = 0; k < 4; ++k) {
    const auto it = got.find("good/" + std::to_string(k));
    ASSERT_NE(it, got.end()) << k;
    const core::BiasEstimate& e = it->second.last;
    // A reused slot starts a clean window: only this channel's samples.
    EXPECT_EQ(e.n_samples, 120) << k;
    EXPECT_LT(std::abs(e.s_beta_rad - good[k].s_beta_rad), 4.0 * e.sigma_s_beta_rad) << k;
  }
  // The flood's NaN samples stay counted (folded into the retired totals).
  EXPECT_EQ(sut.retired_counters().received.load(), 4u);
  EXPECT_EQ(
      sut.retired_counters().rejected[static_cast<std::size_t>(RejectReason::kNonFinite)].load(),
      4u);
  EXPECT_EQ(sut.ingest_counters().rejected_channel_limit.load(), 6u);
  ExpectServiceIdentity(sut);
}

TEST(ChannelLifecycle, WithoutExpiryTheSlotsStayTakenForever) {
  PoolOptions o = LifecycleOptions();
  o.channel_expiry_ns = 0;  // never: the insert-only behaviour
  WorkerPool sut(o, nullptr);
  sut.Start();
  for (int k = 0; k < 4; ++k) sut.Submit("flood/" + std::to_string(k), NaNSample(), 1);
  std::mt19937_64 rng(12);
  const PlanarChannel c = MakeChannel(rng);
  ASSERT_TRUE(WaitFor([&] { return testing::Processed(sut) == 4; }));
  EXPECT_EQ(sut.Submit("good/0", c.At(0, rng), 2), SubmitResult::kChannelLimit);
  sut.StopAndDrain();
  EXPECT_EQ(sut.ingest_counters().channels_expired.load(), 0u);
  ExpectServiceIdentity(sut);
}

TEST(ChannelLifecycle, AnExpiredChannelThatComesBackStartsAFreshWindowAndPublishedAFinalEstimate) {
  RecordingSink sink;
  PoolOptions o = LifecycleOptions();
  o.workers = 1;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(13);
  const PlanarChannel c = MakeChannel(rng);
  for (std::uint64_t i = 0; i < 40; ++i)
    ASSERT_EQ(sut.Submit("a", c.At(i, rng), 1), SubmitResult::kQueued);
  const std::uint32_t gen_before = sut.registry().generation(0);
  // Retired: its final estimate (it had news) is out before the slot goes back.
  ASSERT_TRUE(WaitFor([&] { return sut.retire_pending() == 1; }));
  auto got = sink.snapshot();
  ASSERT_EQ(got.count("a"), 1u);
  EXPECT_TRUE(got["a"].final_seen);
  EXPECT_EQ(got["a"].last.n_samples, 40);
  // Back again, with a new timeline of its own: a new generation, counters from zero.
  for (std::uint64_t i = 0; i < 20; ++i)
    ASSERT_EQ(sut.Submit("a", c.At(i, rng), 1), SubmitResult::kQueued);
  EXPECT_NE(sut.registry().generation(0), gen_before);
  sut.StopAndDrain();
  EXPECT_EQ(sut.channel_counters(0).received.load(), 20u);
  EXPECT_EQ(sut.channel_counters(0).accepted.load(), 20u);  // not time_backwards: a new window
  EXPECT_EQ(sut.retired_counters().accepted.load(), 40u);
  got = sink.snapshot();
  EXPECT_EQ(got["a"].last.n_samples, 20);
  ExpectServiceIdentity(sut);
}

TEST(ChannelLifecycle, ASensorQuotaKeepsOneSourceFromTakingEverySlot) {
  PoolOptions o = LifecycleOptions();
  o.max_channels = 6;
  o.max_channels_per_sensor = 2;
  std::vector<std::string> logged;  // called on this (the producer) thread
  o.on_sensor_quota = [&](std::string_view s) { logged.emplace_back(s); };
  WorkerPool sut(o, nullptr);
  sut.Start();
  std::mt19937_64 rng(14);
  const PlanarChannel c = MakeChannel(rng);
  EXPECT_EQ(sut.Submit("bad/1", c.At(0, rng), 1), SubmitResult::kQueued);
  EXPECT_EQ(sut.Submit("bad/2", c.At(0, rng), 1), SubmitResult::kQueued);
  for (int k = 3; k < 20; ++k) {
    EXPECT_EQ(sut.Submit("bad/" + std::to_string(k), c.At(0, rng), 1), SubmitResult::kSensorQuota);
  }
  EXPECT_EQ(sut.Submit("bad/1", c.At(1, rng), 1), SubmitResult::kQueued);  // known ones go on
  EXPECT_EQ(sut.Submit("good/1", c.At(0, rng), 1), SubmitResult::kQueued);
  EXPECT_EQ(sut.Submit("other", c.At(0, rng), 1), SubmitResult::kQueued);  // its own sensor
  EXPECT_EQ(sut.ingest_counters().rejected_sensor_quota.load(), 17u);
  ASSERT_EQ(logged.size(), 1u);  // once per sensor
  EXPECT_EQ(logged[0], "bad");
  // Once bad's channels expired, it may take slots again.
  ASSERT_TRUE(WaitFor([&] { return sut.retire_pending() == 4; }));
  EXPECT_EQ(sut.Submit("bad/3", c.At(0, rng), 1), SubmitResult::kQueued);
  EXPECT_EQ(sut.ingest_counters().channels_expired.load(), 4u);
  sut.StopAndDrain();
  ExpectServiceIdentity(sut);
}

constexpr std::int64_t kWallNs = 1'767'225'600'000'000'000;  // 2026-01-01 UTC
using test_units::kHourNs;

InputSample StampedAt(const PlanarChannel& c, std::uint64_t i, std::int64_t t_ns,
                      std::mt19937_64& rng) {
  InputSample s = c.At(i, rng);
  s.sample.t_ns = t_ns;
  return s;
}

// A new channel whose every sample is refused at ingest never reaches a worker, so no worker
// retired it. Before: ten ids with only future stamps held all ten slots for good, and the new
// channel was refused channel_limit however long it waited.
TEST(ChannelLifecycle, SlotsOfNewIdsWithOnlyFutureStampsExpireAndANewChannelGetsOne) {
  TestClock clock(kWallNs);
  PoolOptions o = LifecycleOptions();
  o.max_channels = 10;
  o.max_future_skew_ns = 10'000'000'000;
  o.channel_expiry_ns = 60'000'000'000;
  o.clock = &clock;
  WorkerPool sut(o, nullptr);
  sut.Start();
  std::mt19937_64 rng(15);
  const PlanarChannel c = MakeChannel(rng);
  for (int k = 0; k < 10; ++k) {
    for (std::uint64_t i = 0; i < 3; ++i) {
      ASSERT_EQ(sut.Submit("future/" + std::to_string(k),
                           StampedAt(c, i, clock.WallNs() + kHourNs, rng), clock.WallNs()),
                SubmitResult::kTimeInFuture);
    }
  }
  const auto good = [&](std::uint64_t i) {
    return sut.Submit("good/0", StampedAt(c, i, clock.WallNs(), rng), clock.WallNs());
  };
  EXPECT_EQ(good(0), SubmitResult::kChannelLimit);
  // Idle for half the expiry: the slots stay, as any channel's would.
  clock.Advance(o.channel_expiry_ns / 2);
  sut.Reclaim();
  EXPECT_EQ(good(1), SubmitResult::kChannelLimit);
  EXPECT_EQ(sut.ingest_counters().channels_expired.load(), 0u);
  // Past the expiry: freed by the rule of every idle channel, and the new channel gets a slot.
  clock.Advance(o.channel_expiry_ns / 2 + 1'000'000'000);
  EXPECT_TRUE(WaitFor(
      [&] {
        sut.Reclaim();
        return sut.ingest_counters().channels_expired.load() == 10;
      },
      std::chrono::seconds(10)))
      << "expired " << sut.ingest_counters().channels_expired.load() << " of 10";
  EXPECT_EQ(good(2), SubmitResult::kQueued);
  sut.StopAndDrain();
  EXPECT_EQ(sut.retired_counters().received.load(), 30u);
  EXPECT_EQ(
      sut.retired_counters().rejected[static_cast<std::size_t>(RejectReason::kTimeInFuture)].load(),
      30u);
  EXPECT_EQ(sut.ingest_counters().rejected_channel_limit.load(), 2u);
  ExpectServiceIdentity(sut);
}

// The same for a new channel whose only sample found its worker's queue full (queue_overflow).
TEST(ChannelLifecycle, TheSlotOfANewIdWhoseOnlySampleOverflowedExpires) {
  TestClock clock(kWallNs);
  PoolOptions o = LifecycleOptions();
  o.workers = 1;
  o.queue_capacity = 64;
  o.max_channels = 2;
  o.clock = &clock;
  WorkerPool sut(o, nullptr);
  std::mt19937_64 rng(16);
  const PlanarChannel c = MakeChannel(rng);
  // Before Start nothing is taken: "busy" fills the queue, then "late" overflows.
  std::uint64_t queued = 0;
  while (sut.Submit("busy", c.At(queued, rng), 1) == SubmitResult::kQueued) {
    ASSERT_LT(++queued, 100'000u);
  }
  ASSERT_EQ(sut.Submit("late", c.At(0, rng), 1), SubmitResult::kQueueFull);
  sut.Start();
  ASSERT_TRUE(WaitFor([&] { return testing::Processed(sut) == queued; }));
  clock.Advance(o.channel_expiry_ns + 1'000'000'000);
  EXPECT_TRUE(WaitFor(
      [&] {
        sut.Reclaim();
        return sut.ingest_counters().channels_expired.load() == 2;
      },
      std::chrono::seconds(10)))
      << "expired " << sut.ingest_counters().channels_expired.load() << " of 2";
  EXPECT_EQ(sut.Submit("next/0", c.At(0, rng), 1), SubmitResult::kQueued);
  EXPECT_EQ(sut.Submit("next/1", c.At(0, rng), 1), SubmitResult::kQueued);
  sut.StopAndDrain();
  ExpectServiceIdentity(sut);
}

}  // namespace
}  // namespace goniobias::service
