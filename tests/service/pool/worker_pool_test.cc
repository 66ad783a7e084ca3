// Worker pool behaviour: accounting, validation, ordering, overflow, and a multi-threaded stress
// run that is the TSan target (build-tsan, label pool).
#include "pool/worker_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "pool_test_util.h"

namespace goniobias::service {
namespace {

using testing::MakeChannel;
using testing::PlanarChannel;
using testing::RecordingSink;

PoolOptions SmallOptions(std::uint32_t workers) {
  PoolOptions o;
  o.workers = workers;
  o.queue_capacity = 4096;
  o.max_channels = 256;
  o.channel.window_samples = 128;
  o.channel.min_samples = 12;
  o.channel.recompute_every_samples = 32;
  o.estimate_period_ms = 0;
  o.idle_wait_us = 2000;
  return o;
}

std::uint64_t Rejected(const ChannelCounters& c, RejectReason r) {
  return c.rejected[static_cast<std::size_t>(r)].load();
}

TEST(WorkerPool, AcceptsEveryGoodSampleAndPublishesAFinalEstimatePerChannel) {
  RecordingSink sink;
  WorkerPool sut(SmallOptions(3), &sink);
  sut.Start();
  std::mt19937_64 rng(42);
  std::vector<PlanarChannel> ch;
  for (int k = 0; k < 40; ++k) ch.push_back(MakeChannel(rng));
  for (std::uint64_t i = 0; i < 100; ++i) {
    for (int k = 0; k < 40; ++k) {
      ASSERT_EQ(sut.Submit("c" + std::to_string(k), ch[k].At(i, rng), 1), SubmitResult::kQueued);
    }
  }
  sut.StopAndDrain();
  const auto got = sink.snapshot();
  ASSERT_EQ(got.size(), 40u);
  for (std::uint32_t i = 0; i < sut.registry().size(); ++i) {
    const ChannelCounters& c = sut.channel_counters(i);
    EXPECT_EQ(c.received.load(), 100u);
    EXPECT_EQ(c.accepted.load(), 100u);
    EXPECT_EQ(c.rejected_total(), 0u);
  }
  int finals = 0;
  for (const auto& [id, e] : got) {
    // The last estimate covers every sample: it is the final one, or the count cadence (staggered
    // per channel) fell on the 100th sample and the drain had nothing new to add.
    finals += e.final_seen ? 1 : 0;
    EXPECT_TRUE(e.seq_monotonic) << id;
    EXPECT_TRUE(e.worker_stable) << id;  // one owner per channel
    EXPECT_EQ(e.last.n_samples, 100) << id;
  }
  // The drain estimates every channel with samples after its last cadence estimate. How many
  // those are depends on load, not only on the staggered cadence: a cadence estimate deferred
  // behind a busy worker's batch runs after more samples, up to the 100th (28-29 of 40 on a
  // loaded host under TSan, over 30 when idle). Each last estimate covers all 100 (above).
  EXPECT_GT(finals, 0);
}

TEST(WorkerPool, EstimatesConvergeToTheSimulatedBias) {
  RecordingSink sink;
  WorkerPool sut(SmallOptions(2), &sink);
  sut.Start();
  std::mt19937_64 rng(7);  // fixed seed: printed on failure via the channel id
  std::vector<PlanarChannel> ch;
  for (int k = 0; k < 8; ++k) ch.push_back(MakeChannel(rng));
  for (std::uint64_t i = 0; i < 120; ++i) {
    for (int k = 0; k < 8; ++k) sut.Submit("c" + std::to_string(k), ch[k].At(i, rng), 1);
  }
  sut.StopAndDrain();
  const auto got = sink.snapshot();
  for (int k = 0; k < 8; ++k) {
    const auto& e = got.at("c" + std::to_string(k)).last;
    ASSERT_TRUE(core::HasEstimate(e.status)) << "seed 7 channel " << k << " " << ToString(e.status);
    EXPECT_LT(std::abs(e.s_beta_rad - ch[k].s_beta_rad), 5.0 * e.sigma_s_beta_rad)
        << "seed 7 channel " << k;
  }
}

TEST(WorkerPool, RejectsBadSamplesByReasonWhileGoodChannelsContinue) {
  RecordingSink sink;
  WorkerPool sut(SmallOptions(2), &sink);
  sut.Start();
  std::mt19937_64 rng(3);
  const PlanarChannel good = MakeChannel(rng), bad = MakeChannel(rng);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (std::uint64_t i = 0; i < 60; ++i) {
    sut.Submit("good", good.At(i, rng), 1);
    InputSample s = bad.At(i, rng);
    sut.Submit("bad", s, 1);
    if (i % 10 == 5) {
      InputSample nan = bad.At(i + 1000, rng);
      nan.sample.beta_rad = kNaN;
      sut.Submit("bad", nan, 1);  // non_finite
      InputSample high = s;
      high.seq = 100000 + i;
      high.sample.beta_rad = 2.0;  // > pi/2: beta_out_of_range
      sut.Submit("bad", high, 1);
      InputSample neg = s;
      neg.seq = 200000 + i;
      neg.sample.sigma_beta_rad = -1.0;  // invalid_sigma
      sut.Submit("bad", neg, 1);
      sut.Submit("bad", s, 1);  // duplicate_seq: same seq, same time
    }
  }
  // Time backwards: a new seq far ahead, but older than the newest accepted sample.
  InputSample back = bad.At(10, rng);
  back.seq = 999999;
  sut.Submit("bad", back, 1);
  sut.StopAndDrain();

  const ChannelCounters* g = nullptr;
  const ChannelCounters* b = nullptr;
  for (std::uint32_t i = 0; i < sut.registry().size(); ++i) {
    (sut.registry().id(i) == "good" ? g : b) = &sut.channel_counters(i);
  }
  ASSERT_NE(g, nullptr);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(g->accepted.load(), 60u);
  EXPECT_EQ(g->rejected_total(), 0u);
  EXPECT_EQ(Rejected(*b, RejectReason::kNonFinite), 6u);
  // The NaN sample's seq is high but not stored; the out-of-range and invalid-sigma samples are
  // refused by the core before their seq counts.
  EXPECT_EQ(Rejected(*b, RejectReason::kBetaOutOfRange), 6u);
  EXPECT_EQ(Rejected(*b, RejectReason::kInvalidSigma), 6u);
  EXPECT_EQ(Rejected(*b, RejectReason::kDuplicateSeq), 6u);
  EXPECT_EQ(Rejected(*b, RejectReason::kTimeBackwards), 1u);
  EXPECT_EQ(b->accepted.load(), 60u);
  // Every sample is accounted for: received = accepted + rejected.
  EXPECT_EQ(b->received.load(), b->accepted.load() + b->rejected_total());
  const auto got = sink.snapshot();
  EXPECT_TRUE(core::HasEstimate(got.at("good").last.status));
  EXPECT_TRUE(core::HasEstimate(got.at("bad").last.status));
}

TEST(WorkerPool, CountsSeqGapsWithoutRejectingTheSamples) {
  WorkerPool sut(SmallOptions(1), nullptr);
  sut.Start();
  std::mt19937_64 rng(4);
  const PlanarChannel c = MakeChannel(rng);
  for (std::uint64_t i : {0, 1, 2, 5, 6, 10}) sut.Submit("g", c.At(i, rng), 1);  // seq i + 1
  sut.StopAndDrain();
  EXPECT_EQ(sut.channel_counters(0).accepted.load(), 6u);
  EXPECT_EQ(sut.channel_counters(0).seq_gaps.load(), 5u);  // 4, 5 and 8, 9, 10 missing
}

TEST(WorkerPool, CountsSamplesOfChannelsBeyondTheLimitAndInvalidIds) {
  PoolOptions o = SmallOptions(1);
  o.max_channels = 2;
  WorkerPool sut(o, nullptr);
  sut.Start();
  std::mt19937_64 rng(5);
  const PlanarChannel c = MakeChannel(rng);
  EXPECT_EQ(sut.Submit("a", c.At(0, rng), 1), SubmitResult::kQueued);
  EXPECT_EQ(sut.Submit("b", c.At(0, rng), 1), SubmitResult::kQueued);
  EXPECT_EQ(sut.Submit("c", c.At(0, rng), 1), SubmitResult::kChannelLimit);
  EXPECT_EQ(sut.Submit("c", c.At(1, rng), 1), SubmitResult::kChannelLimit);
  EXPECT_EQ(sut.Submit("", c.At(1, rng), 1), SubmitResult::kInvalidChannelId);
  EXPECT_EQ(sut.Submit("a", c.At(1, rng), 1), SubmitResult::kQueued);  // known ones continue
  sut.StopAndDrain();
  EXPECT_EQ(sut.ingest_counters().rejected_channel_limit.load(), 2u);
  EXPECT_EQ(sut.ingest_counters().rejected_invalid_channel_id.load(), 1u);
  EXPECT_EQ(sut.channel_counters(0).accepted.load(), 2u);
}

TEST(WorkerPool, QueueOverflowIsCountedPerChannelAndNeverBlocksTheProducer) {
  PoolOptions o = SmallOptions(1);
  o.queue_capacity = 64;
  WorkerPool sut(o, nullptr);
  // Not started: nothing is consumed, so the bounded queue must fill and refuse.
  std::mt19937_64 rng(9);
  const PlanarChannel c = MakeChannel(rng);
  std::uint64_t full = 0;
  for (std::uint64_t i = 0; i < 5000; ++i) {
    if (sut.Submit("x", c.At(i, rng), 1) == SubmitResult::kQueueFull) ++full;
  }
  EXPECT_GT(full, 4000u);  // capacity is about 64 (rounded up to whole blocks)
  sut.Start();
  sut.StopAndDrain();
  const ChannelCounters& cc = sut.channel_counters(0);
  EXPECT_EQ(Rejected(cc, RejectReason::kQueueOverflow), full);
  EXPECT_EQ(cc.received.load(), 5000u);
  EXPECT_EQ(cc.accepted.load() + cc.rejected_total(), 5000u);  // nothing silently dropped
}

TEST(WorkerPool, WallClockCadenceEstimatesChannelsThatStoppedSending) {
  PoolOptions o = SmallOptions(1);
  o.channel.recompute_every_samples = 1000;  // the count cadence never fires
  o.estimate_period_ms = 20;
  RecordingSink sink;
  WorkerPool sut(o, &sink);
  std::mt19937_64 rng(11);
  const PlanarChannel c = MakeChannel(rng);
  // Queued before the worker starts, so it takes all 40 in one bulk: a producer preempted
  // between two samples for more than the period would otherwise let an estimate run in the
  // middle, and the drain would add a final one.
  for (std::uint64_t i = 0; i < 40; ++i) sut.Submit("slow", c.At(i, rng), 1);
  sut.Start();
  EXPECT_TRUE(testing::WaitFor([&] { return sink.snapshot().count("slow") == 1; }));
  EXPECT_FALSE(sink.snapshot().at("slow").final_seen);
  sut.StopAndDrain();
  EXPECT_EQ(sink.snapshot().at("slow").count, 1u);  // nothing new since: no final duplicate
}

// The TSan target: one producer, four workers, a reader thread scraping every counter like the
// status publisher and /metrics do, and estimates on a short cadence. Accounting must be exact.
TEST(WorkerPoolStress, ConcurrentProducerWorkersAndReadersKeepExactAccounting) {
  PoolOptions o = SmallOptions(4);
  o.queue_capacity = 1 << 14;
  o.max_channels = 300;
  o.channel.recompute_every_samples = 64;
  o.estimate_period_ms = 5;
  RecordingSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::atomic<bool> done{false};
  std::uint64_t scrapes = 0;
  std::thread reader([&] {
    while (!done.load()) {
      std::uint64_t sum = 0;
      const std::uint32_t n = sut.registry().size();
      for (std::uint32_t i = 0; i < n; ++i) {
        const ChannelCounters& c = sut.channel_counters(i);
        sum += c.received.load(std::memory_order_relaxed) +
               c.accepted.load(std::memory_order_relaxed) + c.rejected_total() +
               c.estimates.load(std::memory_order_relaxed);
        (void)sut.registry().id(i);
      }
      for (std::uint32_t w = 0; w < sut.worker_count(); ++w) sum += sut.queue_depth(w);
      (void)sum;
      ++scrapes;
      std::this_thread::yield();
    }
  });
  std::mt19937_64 rng(2024);
  std::vector<PlanarChannel> ch;
  for (int k = 0; k < 250; ++k) ch.push_back(MakeChannel(rng));
  std::vector<std::string> ids;
  for (int k = 0; k < 250; ++k) ids.push_back("stress/" + std::to_string(k));
  std::uint64_t queued = 0, overflow = 0;
  constexpr std::uint64_t kPerChannel = 400;
  for (std::uint64_t i = 0; i < kPerChannel; ++i) {
    for (int k = 0; k < 250; ++k) {
      const SubmitResult r = sut.Submit(ids[k], ch[k].At(i, rng), 1);
      (r == SubmitResult::kQueued ? queued : overflow)++;
    }
  }
  sut.StopAndDrain();
  done.store(true);
  reader.join();
  std::uint64_t accepted = 0, rejected = 0, received = 0;
  for (std::uint32_t i = 0; i < sut.registry().size(); ++i) {
    const ChannelCounters& c = sut.channel_counters(i);
    received += c.received.load();
    accepted += c.accepted.load();
    rejected += c.rejected_total();
    // Overflow may drop samples, but a later sample never arrives before an earlier one.
    EXPECT_EQ(Rejected(c, RejectReason::kTimeBackwards), 0u) << sut.registry().id(i);
    EXPECT_EQ(Rejected(c, RejectReason::kDuplicateSeq), 0u) << sut.registry().id(i);
  }
  EXPECT_EQ(received, 250u * kPerChannel);
  EXPECT_EQ(accepted, queued);
  EXPECT_EQ(rejected, overflow);
  EXPECT_EQ(sink.snapshot().size(), 250u);
  EXPECT_GT(scrapes, 0u);
}

// Every sample of a channel is accounted for: received = accepted + rejected (every reason).
void ExpectAccounted(const ChannelCounters& c) {
  EXPECT_EQ(c.received.load(), c.accepted.load() + c.rejected_total());
}

const ChannelCounters& CountersOf(const WorkerPool& pool, std::string_view id) {
  for (std::uint32_t i = 0; i < pool.registry().size(); ++i) {
    if (pool.registry().id(i) == id) return pool.channel_counters(i);
  }
  ADD_FAILURE() << "no channel " << id;
  return pool.channel_counters(0);
}

// Measured before: one sample stamped in the year 2100 made every later sample of its channel
// `time_backwards` for good (301 received, 101 accepted), its estimate frozen at 2100. Now it is
// refused time_in_future against the receive clock; the channel goes on.
TEST(WorkerPool, RefusesASampleFromTheFutureAndTheChannelGoesOn) {
  PoolOptions o = SmallOptions(2);
  o.max_future_skew_ns = 5'000'000'000;
  RecordingSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(11);
  const PlanarChannel c = MakeChannel(rng), good = MakeChannel(rng);
  constexpr std::int64_t kYear2100Ns = 4'102'444'800LL * 1'000'000'000LL;
  for (std::uint64_t i = 0; i < 300; ++i) {
    InputSample s = c.At(i, rng);
    const std::int64_t receive_ns = s.sample.t_ns + 20'000'000;  // 20 ms transport
    if (i == 100) {
      InputSample future = s;
      future.sample.t_ns = kYear2100Ns;
      EXPECT_EQ(sut.Submit("c", future, receive_ns), SubmitResult::kTimeInFuture);
    }
    EXPECT_EQ(sut.Submit("c", s, receive_ns), SubmitResult::kQueued);
    sut.Submit("good", good.At(i, rng), receive_ns);
  }
  sut.StopAndDrain();
  const ChannelCounters& cc = CountersOf(sut, "c");
  EXPECT_EQ(cc.received.load(), 301u);
  EXPECT_EQ(cc.accepted.load(), 300u);
  EXPECT_EQ(Rejected(cc, RejectReason::kTimeInFuture), 1u);
  EXPECT_EQ(Rejected(cc, RejectReason::kTimeBackwards), 0u);
  ExpectAccounted(cc);
  ExpectAccounted(CountersOf(sut, "good"));
  const auto got = sink.snapshot();
  ASSERT_TRUE(core::HasEstimate(got.at("c").last.status));
  EXPECT_LT(got.at("c").last.t_last_ns, kYear2100Ns);
  EXPECT_LT(std::abs(got.at("c").last.s_beta_rad - c.s_beta_rad),
            4.0 * got.at("c").last.sigma_s_beta_rad);
}

// With the future check off (or a sample within the skew), a publisher whose clock jumped ahead
// and back, or one restarted with its clock and seq from the start: the run of consistent
// refusals is taken as a new timeline, counted, and the channel estimates again.
TEST(WorkerPool, RestartsAChannelOnAConsistentNewTimeline) {
  PoolOptions o = SmallOptions(1);
  o.timeline_reset_after = 16;
  RecordingSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(12);
  const PlanarChannel c = MakeChannel(rng), r = MakeChannel(rng);
  constexpr std::int64_t kYear2100Ns = 4'102'444'800LL * 1'000'000'000LL;
  for (std::uint64_t i = 0; i < 300; ++i) {
    InputSample s = c.At(i, rng);
    if (i == 100) {  // the bad sample takes the next seq; the stream's seq goes on after it
      InputSample future = s;
      future.sample.t_ns = kYear2100Ns;
      sut.Submit("jump", future, 1);
    }
    if (i >= 100) s.seq += 1;
    sut.Submit("jump", s, 1);
  }
  // A publisher restart: seq and time both start over (a replay of the same night).
  for (int pass = 0; pass < 2; ++pass) {
    for (std::uint64_t i = 0; i < 150; ++i) sut.Submit("restart", r.At(i, rng), 1);
  }
  sut.StopAndDrain();
  const ChannelCounters& j = CountersOf(sut, "jump");
  EXPECT_EQ(j.timeline_resets.load(), 1u);
  EXPECT_EQ(Rejected(j, RejectReason::kTimeBackwards), 15u);  // the evidence, counted
  EXPECT_EQ(j.accepted.load(), 301u - 15u);
  ExpectAccounted(j);
  const ChannelCounters& rs = CountersOf(sut, "restart");
  EXPECT_EQ(rs.timeline_resets.load(), 1u);
  EXPECT_EQ(Rejected(rs, RejectReason::kDuplicateSeq), 15u);
  EXPECT_EQ(rs.seq_gaps.load(), 0u);
  ExpectAccounted(rs);
  const auto got = sink.snapshot();
  ASSERT_TRUE(core::HasEstimate(got.at("jump").last.status));
  EXPECT_LT(got.at("jump").last.t_last_ns, kYear2100Ns);
  EXPECT_LT(std::abs(got.at("jump").last.s_beta_rad - c.s_beta_rad),
            4.0 * got.at("jump").last.sigma_s_beta_rad);
  ASSERT_TRUE(core::HasEstimate(got.at("restart").last.status));
}

// Measured before: an accepted config whose windows could not be allocated stopped both workers
// (worker_errors_total 1 each) with no log line and /healthz 200. Now the exception fails the
// channel, with its reason, and the worker goes on serving (and counting) every sample.
TEST(WorkerPool, AnExceptionFailsTheChannelNotTheWorker) {
  PoolOptions o = SmallOptions(1);
  o.channel.window_samples = std::size_t{1} << 60;  // std::vector refuses it: length_error
  RecordingSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(13);
  const PlanarChannel c = MakeChannel(rng);
  for (std::uint64_t i = 0; i < 50; ++i) {
    for (const char* id : {"a", "b"}) sut.Submit(id, c.At(i, rng), 1);
  }
  sut.StopAndDrain();
  EXPECT_EQ(sut.worker_counters(0).errors.load(), 0u);  // the worker did not stop
  EXPECT_EQ(sut.worker_counters(0).channel_errors.load(), 2u);
  EXPECT_EQ(sut.worker_counters(0).processed.load(), 100u);
  for (const char* id : {"a", "b"}) {
    const ChannelCounters& cc = CountersOf(sut, id);
    EXPECT_TRUE(cc.failed.load());
    EXPECT_NE(std::string(cc.failure).find("vector"), std::string::npos) << cc.failure;
    EXPECT_EQ(cc.accepted.load(), 0u);
    EXPECT_EQ(Rejected(cc, RejectReason::kChannelError), 49u);  // the first one failed it
    EXPECT_EQ(cc.received.load(), 50u);
  }
  EXPECT_TRUE(sink.snapshot().empty());
}

// A worker thread that stops anyway (only a bug can: every per-channel exception is caught; the
// fault hook stands in for it) is counted, answers checkpoint requests as failed, and refuses
// every sample it is given as worker_stopped: nothing sits uncounted in its queue, and the other
// worker's channels go on. Before, the stopped worker's queued samples were counted nowhere.
TEST(WorkerPool, AStoppedWorkerRefusesItsSamplesCountedAndTheOtherWorkerGoesOn) {
  PoolOptions o = SmallOptions(2);
  WorkerPool probe(o, nullptr);
  // One channel on each worker: the worker follows a hash of the id (its own sensor).
  std::string dead_id, live_id;
  for (int i = 0; dead_id.empty() || live_id.empty(); ++i) {
    const std::string id = "ch" + std::to_string(i);
    (probe.WorkerOfSensor(id) == 0 ? dead_id : live_id) = id;
  }
  o.fault_hook = [](std::uint32_t worker, std::uint64_t) {
    if (worker == 0) throw std::runtime_error("injected");
  };
  RecordingSink sink;
  WorkerPool sut(o, &sink);
  std::mt19937_64 rng(17);
  const PlanarChannel c = MakeChannel(rng);
  std::uint64_t seq = 0;
  auto submit = [&](int n) {
    for (int i = 0; i < n; ++i, ++seq) {
      for (const std::string& id : {dead_id, live_id}) {
        ASSERT_EQ(sut.Submit(id, c.At(seq, rng), 1), SubmitResult::kQueued);
      }
    }
  };
  submit(200);  // queued before the workers start: worker 0's first round takes some, then stops
  sut.Start();
  for (int i = 0; i < 30000 && sut.worker_counters(0).errors.load() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(sut.worker_counters(0).errors.load(), 1u);
  std::vector<ChannelCheckpoint> copy;
  EXPECT_FALSE(sut.Snapshot(&copy, 30000));  // the stopped worker's windows are not trusted
  submit(100);                               // after it stopped
  sut.StopAndDrain();

  const ChannelCounters& dead = CountersOf(sut, dead_id);
  EXPECT_EQ(dead.received.load(), 300u);
  EXPECT_GT(dead.accepted.load(), 0u);  // its first round went in
  EXPECT_LE(dead.accepted.load(), 200u);
  EXPECT_EQ(Rejected(dead, RejectReason::kWorkerStopped), 300u - dead.accepted.load());
  EXPECT_EQ(Rejected(dead, RejectReason::kQueueOverflow), 0u);
  ExpectAccounted(dead);
  const ChannelCounters& live = CountersOf(sut, live_id);
  EXPECT_EQ(live.accepted.load(), 300u);
  ExpectAccounted(live);
  EXPECT_EQ(sut.worker_counters(1).errors.load(), 0u);
  const auto snap = sink.snapshot();
  ASSERT_TRUE(snap.count(live_id));
  EXPECT_EQ(snap.at(live_id).last.status, core::EstimateStatus::kOk);
  EXPECT_EQ(sut.worker_counters(0).processed.load() + sut.worker_counters(1).processed.load(),
            600u);
}

// One absurd sigma or alpha is refused by reason (it would poison every fit of its window).
TEST(WorkerPool, RefusesImplausibleSigmasAndAlphasByReason) {
  WorkerPool sut(SmallOptions(1), nullptr);
  sut.Start();
  std::mt19937_64 rng(14);
  const PlanarChannel c = MakeChannel(rng);
  for (std::uint64_t i = 0; i < 40; ++i) {
    InputSample s = c.At(i, rng);
    if (i == 10) s.sample.sigma_beta_rad = 1e300;
    if (i == 11) s.sample.sigma_alpha_rad = 1e-300;
    if (i == 12) s.sample.alpha_rad = 1e300;
    sut.Submit("c", s, 1);
  }
  sut.StopAndDrain();
  const ChannelCounters& cc = sut.channel_counters(0);
  EXPECT_EQ(Rejected(cc, RejectReason::kSigmaOutOfBounds), 2u);
  EXPECT_EQ(Rejected(cc, RejectReason::kAlphaOutOfRange), 1u);
  EXPECT_EQ(cc.accepted.load(), 37u);
  ExpectAccounted(cc);
}

// A stamp beyond 2^62 ns (a hostile or broken publisher's INT64_MIN) is refused by its reason, also
// under old seqs: a run of them is no evidence of a new timeline, so the window survives it.
TEST(WorkerPool, RefusesTimesBeyondTheRangeWithoutRestartingTheTimeline) {
  WorkerPool sut(SmallOptions(1), nullptr);
  sut.Start();
  std::mt19937_64 rng(16);
  const PlanarChannel c = MakeChannel(rng);
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  for (std::uint64_t i = 0; i < 40; ++i) {
    InputSample s = c.At(i, rng);
    if (i == 10) s.sample.t_ns = kMin;
    sut.Submit("c", s, 1);
  }
  for (std::uint64_t i = 0; i < 20; ++i) {  // seqs of the past, stamps near INT64_MIN
    InputSample s = c.At(i, rng);
    s.sample.t_ns = kMin + static_cast<std::int64_t>(i);
    sut.Submit("c", s, 1);
  }
  sut.StopAndDrain();
  const ChannelCounters& cc = sut.channel_counters(0);
  EXPECT_EQ(Rejected(cc, RejectReason::kTimeOutOfRange), 21u);
  EXPECT_EQ(cc.accepted.load(), 39u);
  EXPECT_EQ(cc.timeline_resets.load(), 0u);
  EXPECT_EQ(cc.seq_gaps.load(), 0u);  // seq 11 was received; its stamp was refused
  EXPECT_EQ(ToString(RejectReason::kTimeOutOfRange), "time_out_of_range");
  ExpectAccounted(cc);
}

// Counters with one meaning each (measured before: swapped rows counted duplicate_seq and also
// left a seq gap; seq = 0 from a publisher that does not number its samples lost all but the
// first; a seq of 2^64 - 1 made the gap count wrap).
TEST(WorkerPool, SeqCountersSeparateGapsReorderingDuplicatesAndUnnumberedSamples) {
  WorkerPool sut(SmallOptions(1), nullptr);
  sut.Start();
  std::mt19937_64 rng(15);
  const PlanarChannel c = MakeChannel(rng);
  // "swap": rows 5 and 6 swapped, row 9 sent twice, row 12 never sent.
  for (std::uint64_t i : {0, 1, 2, 3, 4, 6, 5, 7, 8, 9, 9, 10, 11, 13, 14}) {
    sut.Submit("swap", c.At(i, rng), 1);
  }
  // "unnumbered": seq 0 on every sample.
  for (std::uint64_t i = 0; i < 30; ++i) {
    InputSample s = c.At(i, rng);
    s.seq = 0;
    sut.Submit("unnumbered", s, 1);
  }
  // "top": seq runs up to the largest value, then wraps to 1 (time goes on).
  for (std::uint64_t i = 0; i < 6; ++i) {
    InputSample s = c.At(i, rng);
    s.seq = i < 5 ? std::numeric_limits<std::uint64_t>::max() - 4 + i : 1;
    sut.Submit("top", s, 1);
  }
  sut.StopAndDrain();
  const ChannelCounters& sw = CountersOf(sut, "swap");
  EXPECT_EQ(sw.seq_gaps.load(), 1u);  // row 12 only (row 5 was late, not lost)
  EXPECT_EQ(sw.seq_reordered.load(), 1u);
  EXPECT_EQ(Rejected(sw, RejectReason::kOutOfOrder), 1u);  // the window is in time order
  EXPECT_EQ(Rejected(sw, RejectReason::kDuplicateSeq), 1u);
  EXPECT_EQ(sw.accepted.load(), 13u);
  ExpectAccounted(sw);
  const ChannelCounters& un = CountersOf(sut, "unnumbered");
  EXPECT_EQ(un.accepted.load(), 30u);
  EXPECT_EQ(un.rejected_total(), 0u);
  const ChannelCounters& top = CountersOf(sut, "top");
  EXPECT_EQ(top.accepted.load(), 6u);
  EXPECT_EQ(top.seq_gaps.load(), 0u);
}

// Samples this service dropped itself (its queue was full) are queue_overflow, not seq gaps.
TEST(WorkerPool, QueueOverflowDropsAreNotCountedAsSeqGaps) {
  PoolOptions o = SmallOptions(1);
  o.queue_capacity = 64;
  WorkerPool sut(o, nullptr);  // not started: the queue fills
  std::mt19937_64 rng(16);
  const PlanarChannel c = MakeChannel(rng);
  std::uint64_t full = 0;
  for (std::uint64_t i = 0; i < 2000; ++i) {
    if (sut.Submit("x", c.At(i, rng), 1) == SubmitResult::kQueueFull) ++full;
  }
  sut.Start();
  // Once the worker has taken what was queued, one more sample: its seq jumps over the drops.
  while (sut.worker_counters(0).processed.load() < 2000 - full) std::this_thread::yield();
  ASSERT_EQ(sut.Submit("x", c.At(2000, rng), 1), SubmitResult::kQueued);
  sut.StopAndDrain();
  const ChannelCounters& cc = sut.channel_counters(0);
  ASSERT_GT(full, 0u);
  EXPECT_EQ(Rejected(cc, RejectReason::kQueueOverflow), full);
  EXPECT_EQ(cc.seq_gaps.load(), 0u);
}

}  // namespace
}  // namespace goniobias::service
