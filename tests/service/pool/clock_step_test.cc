// The host's wall clock stepped by an hour, forward or back, while the pool serves (the pool
// reads its clocks through an injected TestClock; the publishers' stamps keep their own clock):
// every counter comes out as without a step. No DDS; runs under TSan.
#include <gtest/gtest.h>

#include <cstdint>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "pool/worker_pool.h"
#include "pool_test_util.h"
#include "test_clock.h"
#include "test_units.h"

namespace goniobias::service {
namespace {

using testing::MakeChannel;
using testing::PlanarChannel;
using testing::Processed;
using testing::TestClock;
using testing::WaitFor;

using test_units::kHourNs;
constexpr std::int64_t kEpochNs = 1'767'225'600'000'000'000;  // 2026-01-01 UTC
constexpr std::int64_t kPeriodNs = 50'000'000;                // 20 Hz per channel
constexpr std::int64_t kYear2100Ns = 4'102'444'800LL * 1'000'000'000LL;
constexpr int kClockChannels = 6;
constexpr int kRounds = 400;
constexpr std::int64_t kIdlePassTimeoutMs = 20'000;
constexpr std::int64_t kExpiryNs = 40'000'000'000;

// What a run counted: while it streamed, and after the quiet spell that ends every pass (idle
// timeout) and then every channel (expiry).
struct Counted {
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;
  std::uint64_t time_in_future = 0;
  std::uint64_t passes_while_streaming = 0;
  std::uint64_t expired_while_streaming = 0;
  std::uint64_t passes_after_quiet = 0;
  std::uint64_t expired_after_quiet = 0;
  bool operator==(const Counted&) const = default;
};

std::ostream& operator<<(std::ostream& os, const Counted& c) {
  return os << "accepted " << c.accepted << ", rejected " << c.rejected << " (time_in_future "
            << c.time_in_future << "), passes " << c.passes_while_streaming << " / "
            << c.passes_after_quiet << ", expired " << c.expired_while_streaming << " / "
            << c.expired_after_quiet;
}

PoolOptions StepOptions(const Clock* clock) {
  PoolOptions o;
  o.workers = 2;
  o.queue_capacity = 4096;
  o.max_channels = 16;
  o.channel.window_samples = 128;
  o.channel.min_samples = 12;
  o.channel.recompute_every_samples = 32;
  o.estimate_period_ms = 1000;
  o.idle_wait_us = 1000;
  o.max_future_skew_ns = 10'000'000'000;  // the serve default
  o.channel_expiry_ns = kExpiryNs;
  o.passes.enabled = true;
  o.passes.config.gap_ns = 60'000'000'000LL;
  o.passes.idle_timeout_ms = kIdlePassTimeoutMs;
  o.clock = clock;
  return o;
}

std::uint64_t Passes(const WorkerPool& pool) {
  std::uint64_t n = 0;
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) n += pool.worker_counters(w).passes;
  return n;
}

// kClockChannels channels at 20 Hz for 20 s, stamped by their publishers' clock (which does not
// step); the service's wall clock steps by `step_ns` halfway. One sample stamped 2100 (refused in
// every run). Then nothing for the idle pass timeout, then for the expiry.
Counted RunStepped(std::int64_t step_ns) {
  TestClock clock(kEpochNs);
  WorkerPool pool(StepOptions(&clock), nullptr);
  pool.Start();
  std::mt19937_64 rng(808);
  std::vector<PlanarChannel> ch;
  for (int k = 0; k < kClockChannels; ++k) ch.push_back(MakeChannel(rng));
  std::uint64_t queued = 0;
  for (int i = 0; i < kRounds; ++i) {
    clock.Advance(kPeriodNs);
    if (i == kRounds / 2) clock.StepWall(step_ns);
    for (int k = 0; k < kClockChannels; ++k) {
      InputSample s = ch[k].At(static_cast<std::uint64_t>(i), rng);
      s.sample.t_ns = kEpochNs + i * kPeriodNs;  // the publisher's clock: 50 ms transport
      if (k == 0 && i == 300) s.sample.t_ns = kYear2100Ns;
      if (pool.Submit("c" + std::to_string(k), s, clock.WallNs()) == SubmitResult::kQueued) {
        ++queued;
      }
    }
    // In step with the workers: a channel looks idle only when the test's time says so.
    EXPECT_TRUE(WaitFor([&] { return Processed(pool) == queued; }));
  }
  Counted c;
  c.passes_while_streaming = Passes(pool);
  c.expired_while_streaming = pool.ingest_counters().channels_expired;
  clock.Advance((kIdlePassTimeoutMs + 1000) * 1'000'000);
  EXPECT_TRUE(WaitFor([&] { return Passes(pool) >= kClockChannels; }));
  c.passes_after_quiet = Passes(pool);
  clock.Advance(kExpiryNs);
  EXPECT_TRUE(WaitFor([&] {
    pool.Reclaim();
    return pool.ingest_counters().channels_expired >= kClockChannels;
  }));
  c.expired_after_quiet = pool.ingest_counters().channels_expired;
  pool.StopAndDrain();
  const RetiredCounters& r = pool.retired_counters();
  c.accepted = r.accepted;
  for (const auto& x : r.rejected) c.rejected += x;
  c.time_in_future = r.rejected[static_cast<std::size_t>(RejectReason::kTimeInFuture)];
  EXPECT_EQ(r.received, c.accepted + c.rejected);
  return c;
}

TEST(ClockSteps, WithoutAStepOnlyTheSampleFrom2100IsRefusedAndIdleChannelsGoOnTime) {
  const Counted c = RunStepped(0);
  EXPECT_EQ(c.accepted, std::uint64_t{kClockChannels} * kRounds - 1);
  EXPECT_EQ(c.rejected, 1u);
  EXPECT_EQ(c.time_in_future, 1u);
  EXPECT_EQ(c.passes_while_streaming, 0u);
  EXPECT_EQ(c.expired_while_streaming, 0u);
  EXPECT_EQ(c.passes_after_quiet, std::uint64_t{kClockChannels});
  EXPECT_EQ(c.expired_after_quiet, std::uint64_t{kClockChannels});
}

// Stepped back, the receive clock is an hour behind the publishers: judged against it alone,
// every later sample was an hour "in the future".
TEST(ClockSteps, AWallClockSteppedBackAnHourRefusesNoMoreSamplesThanWithoutAStep) {
  EXPECT_EQ(RunStepped(-kHourNs), RunStepped(0));
}

// Stepped forward, samples look an hour old: nothing refused, no pass or channel timed out.
TEST(ClockSteps, AWallClockSteppedForwardAnHourChangesNoCounter) {
  EXPECT_EQ(RunStepped(kHourNs), RunStepped(0));
}

// After a step back the check measures against the timeline from before the step: a stamp
// beyond it by more than the skew is still refused, one within it is not.
TEST(ClockSteps, AfterAStepBackAStampBeyondTheTimelineBeforeTheStepIsStillRefused) {
  TestClock clock(kEpochNs);
  PoolOptions o = StepOptions(&clock);
  o.passes.enabled = false;
  WorkerPool pool(o, nullptr);
  pool.Start();
  std::mt19937_64 rng(809);
  const PlanarChannel c = MakeChannel(rng);
  auto submit = [&](std::uint64_t i, std::int64_t t_ns) {
    InputSample s = c.At(i, rng);
    s.sample.t_ns = t_ns;
    return pool.Submit("c", s, clock.WallNs());
  };
  EXPECT_EQ(submit(0, kEpochNs), SubmitResult::kQueued);
  clock.StepWall(-kHourNs);
  clock.Advance(1'000'000'000);
  EXPECT_EQ(submit(1, kEpochNs + 1'000'000'000), SubmitResult::kQueued);  // on time
  EXPECT_EQ(submit(2, kEpochNs + 1'000'000'000 + 9'000'000'000), SubmitResult::kQueued);
  EXPECT_EQ(submit(3, kEpochNs + 1'000'000'000 + 11'000'000'000), SubmitResult::kTimeInFuture);
  clock.StepWall(2 * kHourNs);  // now an hour ahead of the publisher: the new high mark
  EXPECT_EQ(submit(4, kEpochNs + 1'000'000'000 + kHourNs + 9'000'000'000), SubmitResult::kQueued);
  EXPECT_EQ(submit(5, kEpochNs + 1'000'000'000 + kHourNs + 11'000'000'000),
            SubmitResult::kTimeInFuture);
  pool.StopAndDrain();
}

}  // namespace
}  // namespace goniobias::service
