// Compensation on the workers (PoolOptions::compensation): every accepted sample reaches
// EstimateSink::OnCorrected once, in order, corrected by the estimate the worker held at the
// time: none before any, the channel's ok estimate while its sensor has none, the sensor's once a
// pass finished. No DDS.
#include <gtest/gtest.h>

#include <cmath>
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

class CorrectionSink : public ForwardingSink {
 public:
  struct Got {
    std::string channel, sensor;
    CorrectedSample sample;
  };
  void OnEstimate(std::string_view /*channel*/, std::uint32_t /*worker*/,
                  const core::BiasEstimate& e, std::uint64_t seq,
                  bool /*final_estimate*/) noexcept override {
    std::lock_guard<std::mutex> lock(m_);
    estimates_[seq] = e.s_beta_rad;
  }
  void OnSensor(std::string_view /*sensor*/, std::uint32_t /*worker*/,
                const core::SensorEstimate& e, std::uint64_t seq) noexcept override {
    std::lock_guard<std::mutex> lock(m_);
    sensor_estimates_[seq] = e.s_beta_rad;
  }
  void OnCorrected(std::string_view channel, std::string_view sensor, std::uint32_t /*worker*/,
                   std::span<const CorrectedSample> samples) noexcept override {
    std::lock_guard<std::mutex> lock(m_);
    ++calls_;
    max_batch_ = std::max(max_batch_, samples.size());
    for (const CorrectedSample& s : samples) {
      got_.push_back({std::string(channel), std::string(sensor), s});
    }
  }
  std::vector<Got> got() {
    std::lock_guard<std::mutex> lock(m_);
    return got_;
  }
  std::map<std::uint64_t, double> estimates() {
    std::lock_guard<std::mutex> lock(m_);
    return estimates_;
  }
  std::map<std::uint64_t, double> sensor_estimates() {
    std::lock_guard<std::mutex> lock(m_);
    return sensor_estimates_;
  }
  std::size_t calls() {
    std::lock_guard<std::mutex> lock(m_);
    return calls_;
  }
  std::size_t max_batch() {
    std::lock_guard<std::mutex> lock(m_);
    return max_batch_;
  }

 private:
  std::mutex m_;
  std::vector<Got> got_;
  std::map<std::uint64_t, double> estimates_, sensor_estimates_;
  std::size_t calls_ = 0, max_batch_ = 0;
};

PoolOptions CompensationOptions() {
  PoolOptions o;
  o.workers = 1;
  o.queue_capacity = 1 << 14;
  o.max_channels = 16;
  o.estimate_period_ms = 0;  // estimates by count only: deterministic
  o.idle_wait_us = 1000;
  o.compensation = true;
  return o;
}

std::uint64_t Accepted(const WorkerPool& pool) {
  std::uint64_t n = 0;
  for (std::uint32_t i = 0; i < pool.registry().size(); ++i) {
    n += pool.channel_counters(i).accepted.load(std::memory_order_relaxed);
  }
  return n;
}

TEST(WorkerPoolCompensation, EveryAcceptedSampleIsCorrectedOnceByTheChannelsOkEstimate) {
  const PoolOptions o = CompensationOptions();
  CorrectionSink sink;
  WorkerPool sut(o, &sink);
  std::mt19937_64 rng(21);
  PlanarChannel c = MakeChannel(rng);
  c.s_beta_rad = 60.0 * core::kArcsecToRad;
  // Queued before Start: the worker takes them in rounds of 64 and estimates between rounds.
  for (std::uint64_t i = 0; i < 400; ++i) {
    InputSample s = c.At(i, rng);
    if (i == 5) s.sample.sigma_beta_rad = 0.0;  // the channel's default sigma
    ASSERT_EQ(sut.Submit("T/1", s, 1), SubmitResult::kQueued);
    if (i == 7) {  // again: the worker refuses it duplicate_seq, so it is not corrected
      ASSERT_EQ(sut.Submit("T/1", s, 1), SubmitResult::kQueued);
    }
  }
  sut.Start();
  sut.StopAndDrain();
  const auto got = sink.got();
  ASSERT_EQ(got.size(), Accepted(sut));
  ASSERT_EQ(got.size(), 400U);
  const auto estimates = sink.estimates();
  ASSERT_FALSE(estimates.empty());
  core::CorrectionSource previous = core::CorrectionSource::kNone;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const CorrectedSample& s = got[i].sample;
    SCOPED_TRACE("sample " + std::to_string(i));
    EXPECT_EQ(s.seq, i + 1);  // in order, once
    EXPECT_EQ(got[i].channel, "T/1");
    EXPECT_EQ(got[i].sensor, "T");
    // Without passes there is no sensor estimate: the channel's, once it has one.
    EXPECT_NE(s.applied.source, core::CorrectionSource::kSensor);
    if (previous == core::CorrectionSource::kChannel) {
      EXPECT_EQ(s.applied.source, core::CorrectionSource::kChannel);
    }
    previous = s.applied.source;
    if (s.applied.source == core::CorrectionSource::kChannel) {
      ASSERT_TRUE(estimates.count(s.applied.estimate.seq));
      EXPECT_EQ(estimates.at(s.applied.estimate.seq), s.applied.estimate.s_beta_rad);
    }
    const core::CorrectedBeta want =
        core::ApplyCorrection(s.sample.beta_rad, s.sample.sigma_beta_rad, s.applied);
    EXPECT_EQ(s.corrected.beta_corrected_rad, want.beta_corrected_rad);
    EXPECT_EQ(s.corrected.sigma_beta_corrected_rad, want.sigma_beta_corrected_rad);
  }
  EXPECT_EQ(got[0].sample.applied.source, core::CorrectionSource::kNone);
  EXPECT_EQ(got[5].sample.sample.sigma_beta_rad, o.channel.default_sigma_beta_rad);
  EXPECT_EQ(got.back().sample.applied.source, core::CorrectionSource::kChannel);
  EXPECT_NEAR(got.back().sample.applied.estimate.s_beta_rad, c.s_beta_rad,
              5.0 * got.back().sample.applied.estimate.sigma_s_beta_rad);
  // Batched per channel and worker round: far fewer calls than samples, none beyond the bound.
  EXPECT_LT(sink.calls(), got.size() / 8);
  EXPECT_LE(sink.max_batch(), kMaxCorrectedBatch);
  EXPECT_EQ(sut.worker_counters(0).corrected_samples.load(), 400U);
}

TEST(WorkerPoolCompensation, TheSensorEstimateTakesOverOnceAPassFinished) {
  PoolOptions o = CompensationOptions();
  o.passes.enabled = true;
  o.passes.config.gap_ns = 60'000'000'000LL;
  o.passes.idle_timeout_ms = 3'600'000;
  CorrectionSink sink;
  WorkerPool sut(o, &sink);
  std::mt19937_64 rng(22);
  PlanarChannel c = MakeChannel(rng);
  c.s_beta_rad = -40.0 * core::kArcsecToRad;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {  // the target came back on another plane; the sensor's bias is the same
      c = MakeChannel(rng);
      c.s_beta_rad = -40.0 * core::kArcsecToRad;
    }
    for (std::uint64_t i = 0; i < 200; ++i) {
      InputSample s = c.At(i, rng);
      s.seq = static_cast<std::uint64_t>(pass) * 1000 + i + 1;
      s.sample.t_ns += static_cast<std::int64_t>(pass) * 3'600'000'000'000LL;
      ASSERT_EQ(sut.Submit("S/1", s, 1), SubmitResult::kQueued);
    }
  }
  sut.Start();
  sut.StopAndDrain();
  const auto got = sink.got();
  ASSERT_EQ(got.size(), 400U);
  const auto sensor_estimates = sink.sensor_estimates();
  ASSERT_FALSE(sensor_estimates.empty());
  // Pass 1 is corrected by no estimate or the channel's; the first sample of pass 2 closed pass
  // 1, so from it on the sensor's estimate applies (the one published for that pass).
  for (std::size_t i = 0; i < 200; ++i) {
    EXPECT_NE(got[i].sample.applied.source, core::CorrectionSource::kSensor) << i;
  }
  for (std::size_t i = 200; i < 400; ++i) {
    const CorrectedSample& s = got[i].sample;
    ASSERT_EQ(s.applied.source, core::CorrectionSource::kSensor) << i;
    ASSERT_TRUE(sensor_estimates.count(s.applied.estimate.seq)) << i;
    EXPECT_EQ(sensor_estimates.at(s.applied.estimate.seq), s.applied.estimate.s_beta_rad);
    EXPECT_EQ(s.applied.estimate.seq, 1U) << "pass 2 is still open until the drain";
  }
  EXPECT_NEAR(got.back().sample.applied.estimate.s_beta_rad, c.s_beta_rad,
              5.0 * got.back().sample.applied.estimate.sigma_s_beta_rad);
}

TEST(WorkerPoolCompensation, OffByDefaultNothingIsCorrected) {
  PoolOptions o = CompensationOptions();
  o.compensation = false;
  CorrectionSink sink;
  WorkerPool sut(o, &sink);
  std::mt19937_64 rng(23);
  const PlanarChannel c = MakeChannel(rng);
  for (std::uint64_t i = 0; i < 100; ++i)
    ASSERT_EQ(sut.Submit("T/1", c.At(i, rng), 1), SubmitResult::kQueued);
  sut.Start();
  sut.StopAndDrain();
  EXPECT_EQ(Accepted(sut), 100U);
  EXPECT_TRUE(sink.got().empty());
  EXPECT_EQ(sut.worker_counters(0).corrected_samples.load(), 0U);
}

}  // namespace
}  // namespace goniobias::service
