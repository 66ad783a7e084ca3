// Window checkpoints: the file format (round trip, and every kind of damage refused whole with
// where it was found) and the pool's side (a snapshot of live windows; a new pool refilled from it
// estimates from full windows without a new sample, with the numbers the old windows give, and
// counts the outage as seq gaps).
#include "pool/checkpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pool/worker_pool.h"
#include "pool_test_util.h"

namespace goniobias::service {
namespace {

using testing::MakeChannel;
using testing::PlanarChannel;
using testing::RecordingSink;

std::vector<ChannelCheckpoint> TwoChannels() {
  std::vector<ChannelCheckpoint> v(2);
  v[0].channel_id = "THEO-1/SAT-7";
  v[0].last_seq = 12345;
  v[0].has_seq = true;
  for (int i = 0; i < 5; ++i) {
    v[0].window.push_back({1000 + i, 0.1 * i, -0.2 * i, 1e-5, 2e-5});
    v[0].sigma_defaulted.push_back(static_cast<std::uint8_t>(i % 2));
  }
  v[1].channel_id = "x";  // no seq: a publisher that does not number its samples
  v[1].window.push_back({7, 0.5, 0.25, 3e-6, 4e-6});
  v[1].sigma_defaulted.push_back(0);
  return v;
}

TEST(CheckpointFormat, RoundTripKeepsEveryField) {
  const std::vector<ChannelCheckpoint> in = TwoChannels();
  const CheckpointReadResult r = DecodeCheckpoint(EncodeCheckpoint(in));
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_EQ(r.channels.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(r.channels[k].channel_id, in[k].channel_id);
    EXPECT_EQ(r.channels[k].last_seq, in[k].last_seq);
    EXPECT_EQ(r.channels[k].has_seq, in[k].has_seq);
    EXPECT_EQ(r.channels[k].sigma_defaulted, in[k].sigma_defaulted);
    ASSERT_EQ(r.channels[k].window.size(), in[k].window.size());
    for (std::size_t i = 0; i < in[k].window.size(); ++i) {
      const core::Sample& a = r.channels[k].window[i];
      const core::Sample& b = in[k].window[i];
      EXPECT_EQ(a.t_ns, b.t_ns);
      EXPECT_EQ(a.beta_rad, b.beta_rad);
      EXPECT_EQ(a.alpha_rad, b.alpha_rad);
      EXPECT_EQ(a.sigma_beta_rad, b.sigma_beta_rad);
      EXPECT_EQ(a.sigma_alpha_rad, b.sigma_alpha_rad);
    }
  }
  EXPECT_TRUE(DecodeCheckpoint(EncodeCheckpoint({})).error.empty());
}

// A file cut at any byte, one flipped bit anywhere, or another file altogether: refused whole,
// never a crash, never a partial list (fuzzing covers the rest of the input space).
TEST(CheckpointFormat, EveryTruncationAndEveryFlippedByteIsRefusedWhole) {
  const std::string good = EncodeCheckpoint(TwoChannels());
  for (std::size_t n = 0; n < good.size(); ++n) {
    const CheckpointReadResult r = DecodeCheckpoint(good.substr(0, n));
    EXPECT_FALSE(r.error.empty()) << "cut at " << n;
    EXPECT_TRUE(r.channels.empty());
  }
  for (std::size_t i = 0; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] = static_cast<char>(bad[i] ^ 0x10);
    const CheckpointReadResult r = DecodeCheckpoint(bad);
    EXPECT_FALSE(r.error.empty()) << "byte " << i;
    EXPECT_TRUE(r.channels.empty());
  }
  EXPECT_NE(DecodeCheckpoint("{\"not\": \"a checkpoint\"}").error.find("GBWINDOWS1"),
            std::string::npos);
  EXPECT_NE(DecodeCheckpoint(good.substr(0, good.size() - 3)).error.find("checksum"),
            std::string::npos);
}

TEST(CheckpointFile, WritesAtomicallyAndReportsAMissingOrTruncatedFile) {
  char tmpl[] = "/tmp/goniobias_ckpt_test_XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl), nullptr);
  const std::string dir = tmpl;
  const std::string path = dir + "/windows.ckpt";
  bool missing = false;
  CheckpointReadResult r = ReadCheckpointFile(path, &missing);
  EXPECT_TRUE(missing);
  EXPECT_TRUE(r.error.empty());
  ASSERT_EQ(WriteCheckpointFile(path, TwoChannels()), "");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  r = ReadCheckpointFile(path, &missing);
  EXPECT_FALSE(missing);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.channels.size(), 2u);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  r = ReadCheckpointFile(path, &missing);
  EXPECT_NE(r.error.find(path), std::string::npos) << r.error;  // says which file
  EXPECT_TRUE(r.channels.empty());
  EXPECT_NE(WriteCheckpointFile(dir + "/absent/windows.ckpt", TwoChannels()).find("absent"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

PoolOptions CheckpointPoolOptions() {
  PoolOptions o;
  o.workers = 2;
  o.max_channels = 16;
  o.channel.window_samples = 128;
  o.channel.min_samples = 16;
  o.channel.recompute_every_samples = 1000;  // no estimate on the count cadence while feeding
  o.estimate_period_ms = 0;
  o.timeline_reset_after = 0;
  return o;
}

// Feeds `n` samples (seq 1..n) to each of `channels` and returns the pool's snapshot taken while
// the workers run, after they processed everything.
std::vector<ChannelCheckpoint> FeedAndSnapshot(const std::vector<PlanarChannel>& channels, int n,
                                               RecordingSink* sink) {
  WorkerPool pool(CheckpointPoolOptions(), sink);
  pool.Start();
  std::mt19937_64 rng(5);
  for (int i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < channels.size(); ++k) {
      EXPECT_EQ(pool.Submit("S" + std::to_string(k) + "/T", channels[k].At(i, rng), 0),
                SubmitResult::kQueued);
    }
  }
  const std::uint64_t total = static_cast<std::uint64_t>(n) * channels.size();
  EXPECT_TRUE(testing::WaitFor([&] { return testing::Processed(pool) == total; }));
  std::vector<ChannelCheckpoint> live;
  EXPECT_TRUE(pool.Snapshot(&live, 30000));
  pool.StopAndDrain();
  std::vector<ChannelCheckpoint> stopped;
  EXPECT_TRUE(pool.Snapshot(&stopped, 0));  // after the drain: read directly
  EXPECT_EQ(live.size(), stopped.size());
  return live;
}

TEST(PoolCheckpoint, ARefilledPoolEstimatesFromFullWindowsWithTheOldNumbers) {
  std::mt19937_64 rng(11);
  std::vector<PlanarChannel> channels;
  for (int k = 0; k < 6; ++k) channels.push_back(MakeChannel(rng));
  RecordingSink before;
  std::vector<ChannelCheckpoint> ckpt = FeedAndSnapshot(channels, 300, &before);
  ASSERT_EQ(ckpt.size(), channels.size());
  for (const ChannelCheckpoint& c : ckpt) {
    EXPECT_EQ(c.window.size(), 128u) << c.channel_id;
    EXPECT_EQ(c.last_seq, 300u);
    EXPECT_TRUE(c.has_seq);
  }
  // Through the file, as a restarted service reads it.
  const CheckpointReadResult read = DecodeCheckpoint(EncodeCheckpoint(ckpt));
  ASSERT_TRUE(read.error.empty()) << read.error;

  RecordingSink after;
  WorkerPool pool(CheckpointPoolOptions(), &after);
  const RestoreReport r = pool.Restore(read.channels);
  EXPECT_EQ(r.channels, channels.size());
  EXPECT_EQ(r.samples, channels.size() * 128);
  EXPECT_EQ(r.channels_refused + r.samples_refused, 0u);
  pool.Start();
  // No new sample: the estimates are due from the refilled windows.
  EXPECT_TRUE(testing::WaitFor([&] { return after.snapshot().size() == channels.size(); }));
  pool.StopAndDrain();
  const auto old_estimates = before.snapshot();  // the drain's final estimates, same windows
  for (const auto& [id, e] : after.snapshot()) {
    ASSERT_TRUE(old_estimates.count(id)) << id;
    const core::BiasEstimate& was = old_estimates.at(id).last;
    EXPECT_EQ(e.last.n_samples, 128) << id;
    EXPECT_EQ(e.last.status, was.status) << id;
    EXPECT_EQ(e.last.s_beta_rad, was.s_beta_rad) << id;
    EXPECT_EQ(e.last.sigma_s_beta_rad, was.sigma_s_beta_rad) << id;
    const std::size_t k = std::stoul(id.substr(1));
    EXPECT_LT(std::abs(e.last.s_beta_rad - channels[k].s_beta_rad), 4.0 * e.last.sigma_s_beta_rad);
  }
  // Counted as nothing received by this instance.
  for (std::uint32_t i = 0; i < pool.registry().size(); ++i) {
    EXPECT_EQ(pool.channel_counters(i).received.load(), 0u);
    EXPECT_EQ(pool.channel_counters(i).accepted.load(), 0u);
  }
}

// A channel fed seq 1..200 and checkpointed, restored into a new pool with `options`, which then
// receives the channel's samples [first, end) (seq first+1 .. end; `edit` may change each) and is
// drained.
struct Restarted {
  std::unique_ptr<RecordingSink> sink = std::make_unique<RecordingSink>();
  std::unique_ptr<WorkerPool> pool;
  [[nodiscard]] const ChannelCounters& counters() const { return pool->channel_counters(0); }
};
Restarted RestoreThenSend(std::uint64_t seed, const PoolOptions& options, int first, int end,
                          const std::function<void(int, InputSample*)>& edit = {}) {
  std::mt19937_64 rng(seed);
  const std::vector<PlanarChannel> channels{MakeChannel(rng)};
  RecordingSink before;
  const std::vector<ChannelCheckpoint> ckpt = FeedAndSnapshot(channels, 200, &before);
  EXPECT_EQ(ckpt.size(), 1u);
  Restarted r;
  r.pool = std::make_unique<WorkerPool>(options, r.sink.get());
  r.pool->Restore(ckpt);
  r.pool->Start();
  for (int i = first; i < end; ++i) {
    InputSample s = channels[0].At(i, rng);
    if (edit) edit(i, &s);
    EXPECT_EQ(r.pool->Submit("S0/T", s, 0), SubmitResult::kQueued);
  }
  r.pool->StopAndDrain();
  return r;
}

// The samples sent while the service was down were never received by it: after a restore they
// show as seq_gaps of their channel (before the restore, the first new sample would have
// started the channel's seq afresh and the outage would be counted nowhere).
TEST(PoolCheckpoint, TheOutageShowsAsSeqGaps) {
  // seq 201..250 were sent during the outage; the publisher goes on at 251.
  const Restarted r = RestoreThenSend(12, CheckpointPoolOptions(), 250, 260);
  const ChannelCounters& cc = r.counters();
  EXPECT_EQ(cc.seq_gaps.load(), 50u);
  EXPECT_EQ(cc.accepted.load(), 10u);
  EXPECT_EQ(cc.received.load(), 10u);
  EXPECT_EQ(r.sink->snapshot().at("S0/T").last.n_samples, 128);
}

// A publisher that keeps its last 150 samples (RELIABLE + TRANSIENT_LOCAL) sends them all to the
// restarted service: seq 101..200 it had before the checkpoint, 201..250 from the outage. With
// refill_samples the old ones are duplicates and the outage is filled (no seq gap). Without it,
// those more than 64 seqs back looked like a publisher starting over: after 16 of them the
// window was restarted (timeline_resets 1) and the checkpointed window was lost.
TEST(PoolCheckpoint, AWritersHistoryRefillsTheOutageWithoutANewTimeline) {
  for (const std::uint32_t refill : {150u, 0u}) {
    SCOPED_TRACE(refill);
    PoolOptions o = CheckpointPoolOptions();
    o.refill_samples = refill;
    o.timeline_reset_after = 16;  // the service's default
    const Restarted r = RestoreThenSend(13, o, 100, 250);
    const ChannelCounters& cc = r.counters();
    EXPECT_EQ(cc.received.load(), 150u);
    EXPECT_EQ(cc.received.load(),
              cc.accepted.load() +
                  cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)].load() +
                  cc.rejected[static_cast<std::size_t>(RejectReason::kTimeBackwards)].load());
    if (refill > 0) {
      EXPECT_EQ(cc.timeline_resets.load(), 0u);
      EXPECT_EQ(cc.accepted.load(), 50u);  // the outage, refilled
      EXPECT_EQ(cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)].load(), 100u);
      EXPECT_EQ(cc.seq_gaps.load(), 0u);
      EXPECT_EQ(r.sink->snapshot().at("S0/T").last.n_samples, 128);
    } else {
      EXPECT_EQ(cc.timeline_resets.load(), 1u);  // the failure refill_samples prevents
    }
  }
}

// The refill rule does not hide a publisher that starts over: seq 1.. with its clock set back is
// out of reach of a 150-sample history that ends at the checkpointed seq 200, so the usual rule
// restarts the window after 16 such samples.
TEST(PoolCheckpoint, APublisherThatStartsOverIsNotTakenForARefill) {
  PoolOptions o = CheckpointPoolOptions();
  o.refill_samples = 150;
  o.timeline_reset_after = 16;
  const Restarted r = RestoreThenSend(14, o, 0, 60, [](int i, InputSample* s) {
    s->sample.t_ns -= 1'000'000'000'000LL;  // 1,000 s earlier than the checkpointed run
    (void)i;
  });
  const ChannelCounters& cc = r.counters();
  EXPECT_EQ(cc.timeline_resets.load(), 1u);
  EXPECT_EQ(cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)].load(), 15u);
  EXPECT_EQ(cc.accepted.load(), 45u);
}

// A publisher that restarts its seq with its clock going on: every sample is new. Before, the
// seen-window stayed on the checkpointed run and seq 137..200 of the new one were refused
// duplicate_seq (64 good samples lost).
TEST(PoolCheckpoint, ARestartedSeqWithTimeGoingOnLosesNothing) {
  const Restarted r = RestoreThenSend(15, CheckpointPoolOptions(), 200, 420,
                                      [](int i, InputSample* s) { s->seq = i - 199; });
  const ChannelCounters& cc = r.counters();
  EXPECT_EQ(cc.accepted.load(), 220u);
  EXPECT_EQ(cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)].load(), 0u);
  EXPECT_EQ(cc.timeline_resets.load(), 0u);
}

TEST(PoolCheckpoint, ChannelsBeyondTheLimitAndRefusedSamplesAreReportedNotRestored) {
  std::vector<ChannelCheckpoint> ckpt(4);
  for (int k = 0; k < 4; ++k) {
    ckpt[k].channel_id = "C" + std::to_string(k);
    for (int i = 0; i < 10; ++i) ckpt[k].window.push_back({i, 0.1, 0.01 * i, 1e-5, 1e-5});
    ckpt[k].sigma_defaulted.assign(10, 0);
  }
  ckpt[1].window[3].beta_rad = 7.0;  // out of range: a corrupt or foreign sample
  ckpt.push_back(ckpt[0]);           // listed twice
  PoolOptions o = CheckpointPoolOptions();
  o.max_channels = 3;
  RecordingSink sink;
  WorkerPool pool(o, &sink);
  const RestoreReport r = pool.Restore(ckpt);
  EXPECT_EQ(r.channels, 3u);
  EXPECT_EQ(r.samples, 29u);
  EXPECT_EQ(r.samples_refused, 1u);
  EXPECT_EQ(r.channels_refused, 2u);  // C3 over the limit, C0 twice
  EXPECT_NE(r.first_refusal.find("C3"), std::string::npos) << r.first_refusal;
  EXPECT_NE(r.first_refusal.find("max_channels"), std::string::npos) << r.first_refusal;
  pool.Start();
  EXPECT_THROW(pool.Restore(ckpt), std::logic_error);
}

}  // namespace
}  // namespace goniobias::service
