// Overload: a worker behind its queue sheds estimates, not samples. Deterministic: the samples
// are queued before the worker starts, so what the worker sees (queue depth at each estimate,
// the order of its messages) does not depend on timing.
#include <gtest/gtest.h>

#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "pool/worker_pool.h"
#include "pool_test_util.h"

namespace goniobias::service {
namespace {

using testing::MakeChannel;
using testing::PlanarChannel;

// Records, per estimate, its channel, the newest sample time it used, whether it was the final
// one, and the depth of the owning worker's queue at that moment.
class DepthSink : public ForwardingSink {
 public:
  struct Seen {
    std::string channel;
    std::int64_t t_last_ns;
    bool final_estimate;
    std::size_t depth;
  };
  void OnEstimate(std::string_view id, std::uint32_t worker, const core::BiasEstimate& e,
                  std::uint64_t /*seq*/, bool final_estimate) noexcept override {
    std::lock_guard<std::mutex> lock(m_);  // test only
    seen_.push_back(Seen{std::string(id), e.t_last_ns, final_estimate, pool_->queue_depth(worker)});
  }
  void set_pool(const WorkerPool* pool) { pool_ = pool; }
  std::vector<Seen> seen() {
    std::lock_guard<std::mutex> lock(m_);
    return seen_;
  }

 private:
  const WorkerPool* pool_ = nullptr;
  std::mutex m_;
  std::vector<Seen> seen_;
};

constexpr int kChannels = 20;
constexpr std::uint64_t kSamplesPerChannel = 2000;
constexpr std::size_t kDeferDepth = 1024;
constexpr std::uint32_t kForcedEvery = 512;
constexpr std::uint32_t kCadence = 100;

PoolOptions BehindOptions() {
  PoolOptions o;
  o.workers = 1;
  o.queue_capacity = 1 << 16;  // holds every sample: nothing may overflow
  o.max_channels = 64;
  o.channel.window_samples = 128;
  o.channel.min_samples = 12;
  o.channel.recompute_every_samples = kCadence;
  o.estimate_period_ms = 0;
  o.estimate_defer_depth = kDeferDepth;
  o.estimate_forced_every = kForcedEvery;
  return o;
}

struct Drained {
  std::vector<DepthSink::Seen> seen;
  std::vector<std::uint64_t> deferred;  // per channel index
  std::uint64_t worker_deferred = 0;
  std::uint64_t accepted = 0, rejected = 0;
  std::vector<InputSample> first_channel;  // channel 0's samples, for their times
};

Drained QueueEverythingThenDrain(const PoolOptions& o) {
  DepthSink sink;
  WorkerPool sut(o, &sink);
  sink.set_pool(&sut);
  std::mt19937_64 rng(2024);
  std::vector<PlanarChannel> ch;
  ch.reserve(kChannels);
  for (int k = 0; k < kChannels; ++k) ch.push_back(MakeChannel(rng));
  Drained run;
  run.first_channel.reserve(kSamplesPerChannel);
  // Round robin, as a station publishes: every channel falls due within a few rounds.
  for (std::uint64_t i = 0; i < kSamplesPerChannel; ++i) {
    for (int k = 0; k < kChannels; ++k) {
      const InputSample s = ch[k].At(i, rng);
      if (k == 0) run.first_channel.push_back(s);
      EXPECT_EQ(sut.Submit("c" + std::to_string(k), s, 1), SubmitResult::kQueued);
    }
  }
  sut.Start();
  sut.StopAndDrain();
  run.seen = sink.seen();
  for (std::uint32_t i = 0; i < sut.registry().size(); ++i) {
    const ChannelCounters& c = sut.channel_counters(i);
    run.deferred.push_back(c.estimates_deferred.load());
    run.accepted += c.accepted.load();
    run.rejected += c.rejected_total();
  }
  run.worker_deferred = sut.worker_counters(0).estimates_deferred.load();
  return run;
}

TEST(WorkerPoolOverload, AWorkerBehindItsQueueDrainsSamplesAndDefersEstimates) {
  const Drained run = QueueEverythingThenDrain(BehindOptions());
  EXPECT_EQ(run.accepted, kChannels * kSamplesPerChannel);
  EXPECT_EQ(run.rejected, 0u);
  // While the queue is above the mark, at most one estimate per kForcedEvery messages taken
  // (one bulk of slack). Estimating in place on the count cadence would have run one per
  // kCadence samples of each channel: kChannels * kSamplesPerChannel / kCadence of them.
  std::size_t deep = 0;
  for (const DepthSink::Seen& s : run.seen) {
    if (!s.final_estimate && s.depth >= kDeferDepth) ++deep;
  }
  const std::size_t total = kChannels * kSamplesPerChannel;
  EXPECT_LE(deep, total / kForcedEvery + 1);
  EXPECT_GT(deep, 0u) << "estimates must go on, at the forced rate, while the queue is deep";
  std::uint64_t sum = 0;
  for (std::uint64_t d : run.deferred) sum += d;
  EXPECT_GT(sum, 0u);
  EXPECT_EQ(sum, run.worker_deferred) << "the worker's total is the sum of its channels'";
}

TEST(WorkerPoolOverload, EveryDueChannelIsEstimatedWhileTheQueueStaysDeep) {
  const Drained run = QueueEverythingThenDrain(BehindOptions());
  // Every channel falls due within min_samples + kCadence of its own samples (the staggered
  // count cadence), i.e. within that many rounds of kChannels messages; due channels are served
  // oldest first, one per kForcedEvery messages (plus one bulk of 64 of slack each). So each
  // channel's first estimate uses no sample beyond this round, long before the queue drains.
  const std::size_t due_by = kChannels * (12 + kCadence);
  const std::size_t served_by = due_by + kChannels * (kForcedEvery + 64);
  const std::size_t round = served_by / kChannels;
  ASSERT_LT(round, kSamplesPerChannel / 2) << "the setup must leave the queue deep for long";
  const std::int64_t latest_t_ns = run.first_channel[round].sample.t_ns;  // same times for all
  std::map<std::string, std::int64_t> first;
  for (const DepthSink::Seen& s : run.seen) {
    if (!s.final_estimate) first.try_emplace(s.channel, s.t_last_ns);
  }
  ASSERT_EQ(first.size(), static_cast<std::size_t>(kChannels)) << "a channel starved";
  for (const auto& [id, t] : first) {
    EXPECT_LE(t, latest_t_ns) << id << " waited beyond its FIFO turn";
  }
}

TEST(WorkerPoolOverload, RefusesAZeroForcedEstimateInterval) {
  PoolOptions o = BehindOptions();
  o.estimate_forced_every = 0;
  EXPECT_THROW(WorkerPool(o, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace goniobias::service
