// The status publisher's `stale` flag while the host's wall clock steps by an hour: the pool and
// the publisher read their clocks from an injected TestClock, and each look's ChannelStatus goes
// out through a real EstimatePublisher to a MonitorReader on a test-only domain. Three channels
// at 10 Hz, one of them silent after 9.9 s, stale_after_ms 5000, a look every second: stepped
// forward or back, before or after the look that first sees the silent channel's last sample,
// only the silent channel is stale, from the first look more than 5 s after that sample (15 s).
// Built into dds_tests (real participants, run serially).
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

// The three channels for kStaleLooks seconds; the wall clock steps by step_ns once steady time
// reaches step_at_ns (after that instant's samples, before its look). Also checks that every
// published time is the stepped wall clock's.
StaleByLook RunStale(std::int64_t step_ns, std::int64_t step_at_ns) {
  testing::TestClock clock(kStaleEpochNs);
  PoolOptions po;
  po.max_channels = 8;
  po.queue_capacity = 1024;
  po.idle_wait_us = 1000;
  po.clock = &clock;
  WorkerPool pool(po, nullptr);
  pool.Start();
  ParticipantOptions participant;
  participant.domain_id = testing::TestDomain(6);
  participant.participant_profile = "goniobias_udp_loopback";
  Participant service(participant);
  EstimatePublisher publisher(service, EstimatePublisherOptions{});
  Participant consumer(participant);
  MonitorReader monitor(consumer, MonitorReaderOptions{});
  EXPECT_TRUE(monitor.WaitEstimateWritersMatched(1, 20000));
  StatusPublisher sut("stale_test", kStaleAfterMs, pool, publisher);

  std::map<std::string, ChannelStatusRecord> latest;
  StaleByLook stale;
  std::int64_t elapsed_ns = 0;
  std::uint64_t seq = 0;
  bool stepped = false;
  for (int look = 1; look <= kStaleLooks; ++look) {
    for (int i = 0; i < kStaleSamplesPerLook; ++i) {
      clock.Advance(kStaleSampleNs);
      elapsed_ns += kStaleSampleNs;
      ++seq;
      for (const std::string_view id : kStaleChannels) {
        if (id == "silent" && elapsed_ns > kSilentLastNs) continue;
        InputSample s;
        s.seq = seq;
        s.sample.t_ns = kStaleEpochNs + elapsed_ns;  // the publishers' clock does not step
        s.sample.alpha_rad = 0.01 * static_cast<double>(seq);
        s.sample.beta_rad = 0.2;
        s.sample.sigma_alpha_rad = s.sample.sigma_beta_rad = 1e-5;
        EXPECT_EQ(pool.Submit(id, s, clock.WallNs()), SubmitResult::kQueued);
      }
      if (!stepped && elapsed_ns >= step_at_ns) {
        clock.StepWall(step_ns);
        stepped = true;
      }
    }
    sut.PublishChannels(false);
    // A fed channel's status goes out at every look (its count moved), after the silent one's:
    // once it is in, so is the rest of the look.
    const std::int64_t published_t_ns = clock.WallNs();
    EXPECT_TRUE(testing::WaitUntil(
        [&] {
          monitor.TakeChannelStatus(
              [&](const ChannelStatusRecord& r) { latest[r.channel_id] = r; });
          return latest["fed2"].published_t_ns == published_t_ns;
        },
        std::chrono::seconds(20)))
        << "look " << look;
    std::string ids;
    for (const std::string_view id : kStaleChannels) {
      if (!latest[std::string(id)].stale) continue;
      ids += (ids.empty() ? "" : ",") + std::string(id);
    }
    stale.push_back(ids);
  }
  // last_receive_t_ns stays the wall time of the receipt: the stepped clock's.
  EXPECT_EQ(latest["fed1"].last_receive_t_ns, clock.WallNs());
  pool.StopAndDrain();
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

}  // namespace
}  // namespace goniobias::service
