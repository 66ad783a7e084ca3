// The status publisher's `stale` flag while the host's wall clock steps by an hour: the pool and
// the publisher read their clocks from an injected TestClock, and each look's ChannelStatus goes
// out through a real EstimatePublisher to a MonitorReader on a test-only domain. Three channels
// at 10 Hz, one of them silent after 9.9 s, stale_after_ms 5000, a look every second: stepped
// forward or back, before or after the look that first sees the silent channel's last sample,
// only the silent channel is stale, from the first look more than 5 s after that sample (15 s).
// And a channel in an expired channel's slot starts from its own receipt. Built into dds_tests
// (real participants, run serially).
#include "app/status_publisher.h"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "dds/estimate_publisher.h"
#include "dds/monitor_reader.h"
#include "dds/participant.h"
#include "integration/process_util.h"
#include "pool/worker_pool.h"
#include "service/pool/test_clock.h"
#include "test_units.h"

namespace goniobias::service {
namespace {

using test_units::kHourNs;
using test_units::kSecondNs;

constexpr std::int64_t kStaleEpochNs = 1'767'225'600'000'000'000;  // 2026-01-01 UTC
constexpr std::int64_t kStaleAfterMs = 5000;
constexpr std::int64_t kStaleSampleNs = 100'000'000;  // every channel at 10 Hz
constexpr int kStaleSamplesPerLook = 10;              // a look (status period) every second
constexpr int kStaleLooks = 20;
constexpr std::int64_t kSilentLastNs = 9'900'000'000;  // the silent channel's last sample
// Slot 0 (its first sample comes first): each look writes its status before the fed channels'.
constexpr std::array<std::string_view, 3> kStaleChannels = {"silent", "fed1", "fed2"};

// Per look, the channels the monitor saw as stale, comma-separated.
using StaleByLook = std::vector<std::string>;

StaleByLook ExpectedStale() {
  StaleByLook v(kStaleLooks);
  for (int look = 15; look <= kStaleLooks; ++look) v[look - 1] = "silent";  // 15 - 9.9 > 5
  return v;
}

// A pool and a status publisher on one TestClock, the statuses read back through DDS.
struct StaleBench {
  explicit StaleBench(std::int64_t channel_expiry_ns = 0)
      : pool(Options(&clock, channel_expiry_ns), nullptr),
        service(ParticipantAt()),
        publisher(service, EstimatePublisherOptions{}),
        consumer(ParticipantAt()),
        monitor(consumer, MonitorReaderOptions{}),
        sut("stale_test", kStaleAfterMs, pool, publisher) {
    pool.Start();
    EXPECT_TRUE(monitor.WaitEstimateWritersMatched(1, 20000));
  }
  ~StaleBench() { pool.StopAndDrain(); }
  static PoolOptions Options(const Clock* clock, std::int64_t channel_expiry_ns) {
    PoolOptions o;
    o.max_channels = 8;
    o.queue_capacity = 1024;
    o.idle_wait_us = 1000;
    o.estimate_period_ms = 0;  // no estimate falls due by time: a due channel does not expire
    o.channel_expiry_ns = channel_expiry_ns;
    o.clock = clock;
    return o;
  }
  static ParticipantOptions ParticipantAt() {
    ParticipantOptions o;
    o.domain_id = testing::TestDomain(6);
    o.participant_profile = "goniobias_udp_loopback";
    return o;
  }
  void Submit(std::string_view id, std::uint64_t seq, std::int64_t elapsed_ns) {
    InputSample s;
    s.seq = seq;
    s.sample.t_ns = kStaleEpochNs + elapsed_ns;  // the publishers' clock does not step
    s.sample.alpha_rad = 0.01 * static_cast<double>(seq);
    s.sample.beta_rad = 0.2;
    s.sample.sigma_alpha_rad = s.sample.sigma_beta_rad = 1e-5;
    EXPECT_EQ(pool.Submit(id, s, clock.WallNs()), SubmitResult::kQueued);
  }
  // Takes the monitor's records into `latest` until `seen` holds (false after 20 s).
  template <typename Seen>
  bool TakeUntil(Seen seen) {
    return testing::WaitUntil(
        [&] {
          monitor.TakeChannelStatus(
              [&](const ChannelStatusRecord& r) { latest[r.channel_id] = r; });
          return seen();
        },
        std::chrono::seconds(20));
  }
  // A look, then the monitor's records until `written` (a channel whose status this look
  // writes, the last slot so written) arrived with this look's time: the rest of it came before.
  void Look(std::string_view written) {
    sut.PublishChannels(false);
    const std::int64_t published_t_ns = clock.WallNs();
    EXPECT_TRUE(TakeUntil([&] {
      return latest[std::string(written)].published_t_ns == published_t_ns;
    })) << written;
  }

  testing::TestClock clock{kStaleEpochNs};
  WorkerPool pool;
  Participant service;
  EstimatePublisher publisher;
  Participant consumer;
  MonitorReader monitor;
  StatusPublisher sut;
  std::map<std::string, ChannelStatusRecord> latest;  // by channel, as the monitor saw them
};

// The three channels for kStaleLooks seconds; the wall clock steps by step_ns once steady time
// reaches step_at_ns (after that instant's samples, before its look). Also checks that every
// published time is the stepped wall clock's.
StaleByLook RunStale(std::int64_t step_ns, std::int64_t step_at_ns) {
  StaleBench bench;
  StaleByLook stale;
  std::int64_t elapsed_ns = 0;
  std::uint64_t seq = 0;
  bool stepped = false;
  for (int look = 1; look <= kStaleLooks; ++look) {
    for (int i = 0; i < kStaleSamplesPerLook; ++i) {
      bench.clock.Advance(kStaleSampleNs);
      elapsed_ns += kStaleSampleNs;
      ++seq;
      for (const std::string_view id : kStaleChannels) {
        if (id == "silent" && elapsed_ns > kSilentLastNs) continue;
        bench.Submit(id, seq, elapsed_ns);
      }
      if (!stepped && elapsed_ns >= step_at_ns) {
        bench.clock.StepWall(step_ns);
        stepped = true;
      }
    }
    // A fed channel's status goes out at every look (its count moved), after the silent one's.
    bench.Look("fed2");
    std::string ids;
    for (const std::string_view id : kStaleChannels) {
      if (!bench.latest[std::string(id)].stale) continue;
      ids += (ids.empty() ? "" : ",") + std::string(id);
    }
    stale.push_back(ids);
  }
  // last_receive_t_ns stays the wall time of the receipt: the stepped clock's.
  EXPECT_EQ(bench.latest["fed1"].last_receive_t_ns, bench.clock.WallNs());
  return stale;
}

TEST(StatusPublisherStale, WithoutAStepOnlyTheSilentChannelGoesStaleAtTheFirstLookPastTheLimit) {
  EXPECT_EQ(RunStale(0, 0), ExpectedStale());
}

// At 13 s, after the fed channels' samples and before the look: judged by the wall clock every
// channel read an hour old, so all three were stale at that look.
TEST(StatusPublisherStale, AWallClockSteppedForwardAnHourMarksNoFedChannelStale) {
  EXPECT_EQ(RunStale(kHourNs, 13 * kSecondNs), ExpectedStale());
}

// Judged by the wall clock the silent channel's last sample was an hour in the future: it did
// not read stale before the end of the run (nor for an hour).
TEST(StatusPublisherStale, AWallClockSteppedBackAnHourStillMarksTheSilentChannelStale) {
  EXPECT_EQ(RunStale(-kHourNs, 13 * kSecondNs), ExpectedStale());
}

// The step falls between the silent channel's last sample and the look that first sees it, so
// its wall age is off by the hour: its receipt is placed at the look before (9 s), the earliest
// it can have been, and it goes stale at the same look (15 - 9 > 5, 14 - 9 is not).
TEST(StatusPublisherStale, AStepBeforeTheLookThatSeesTheLastSampleMovesTheFlagByLessThanALook) {
  EXPECT_EQ(RunStale(kHourNs, kSilentLastNs), ExpectedStale());
  EXPECT_EQ(RunStale(-kHourNs, kSilentLastNs), ExpectedStale());
}

// A channel that takes an expired channel's slot with the same count (1 sample each) is a new
// generation: it starts from its own receipt. Judged by the count alone it would inherit the old
// channel's, 10 s old, and read stale at once.
TEST(StatusPublisherStale, AChannelInAnExpiredChannelsSlotStartsFreshThoughItsCountIsTheSame) {
  StaleBench bench(8 * kSecondNs);  // > stale_after + a look, as the config requires
  bench.Submit("gone", 1, 0);
  bench.Look("gone");
  // Its worker takes it at this steady time (the idle clock of its expiry starts there).
  EXPECT_TRUE(
      testing::WaitUntil([&] { return bench.pool.worker_counters(0).processed.load() == 1; },
                         std::chrono::seconds(20)));
  for (int look = 1; look <= 9; ++look) {
    bench.clock.Advance(kSecondNs);
    bench.sut.PublishChannels(false);
  }
  // Its stale status went out (at 6 s) before the slot goes.
  EXPECT_TRUE(bench.TakeUntil([&] { return bench.latest["gone"].stale; }));
  EXPECT_TRUE(testing::WaitUntil(
      [&] {
        bench.pool.Reclaim();
        return bench.pool.ingest_counters().channels_expired.load() == 1;
      },
      std::chrono::seconds(20)));
  bench.clock.Advance(kSecondNs);
  bench.Submit("new", 1, 10 * kSecondNs);
  ChannelIdCopy slot0;
  ASSERT_TRUE(bench.pool.registry().CopyId(0, &slot0));
  ASSERT_EQ(slot0.view(), "new") << "the test needs the reused slot";
  bench.Look("new");
  EXPECT_EQ(bench.latest["new"].samples_received, 1u);
  EXPECT_FALSE(bench.latest["new"].stale);
}

}  // namespace
}  // namespace goniobias::service
