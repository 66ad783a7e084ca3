// The workers' side of the joint tracks (PassOptions::joint_sensors): a channel of a station
// sensor hands over every closed pass with exactly that pass's samples (resolved sigmas, alpha
// normalised, time order), after the pass's own OnPass and OnSensor; recording stops at
// max_pass_samples and the pass says so; channels of other sensors hand over nothing.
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
using testing::RecordingSink;

class JointSink : public RecordingSink {
 public:
  struct Handed {
    std::string channel, sensor;
    core::PassEstimate pass;
    std::vector<core::Sample> samples;
    bool truncated = false;
    int sensor_updates_before = 0;  // OnSensor calls of its sensor before this hand-over
  };
  void OnSensor(std::string_view sensor, std::uint32_t, const core::SensorEstimate&,
                std::uint64_t) noexcept override {
    const std::lock_guard<std::mutex> lock(m_);
    ++sensor_updates_[std::string(sensor)];
  }
  void OnPassSamples(std::string_view channel, std::string_view sensor,
                     const core::PassEstimate& pass, std::span<const core::Sample> samples,
                     bool truncated) noexcept override {
    const std::lock_guard<std::mutex> lock(m_);
    handed_.push_back({std::string(channel), std::string(sensor), pass,
                       std::vector<core::Sample>(samples.begin(), samples.end()), truncated,
                       sensor_updates_[std::string(sensor)]});
  }
  std::vector<Handed> handed() {
    const std::lock_guard<std::mutex> lock(m_);
    return handed_;
  }

 private:
  std::mutex m_;
  std::vector<Handed> handed_;
  std::map<std::string, int> sensor_updates_;
};

PoolOptions JointOptions() {
  PoolOptions o;
  o.workers = 2;
  o.queue_capacity = 1 << 14;
  o.max_channels = 64;
  o.estimate_period_ms = 0;
  o.idle_wait_us = 1000;
  o.passes.enabled = true;
  o.passes.config.gap_ns = 60'000'000'000LL;
  o.passes.idle_timeout_ms = 3'600'000;
  o.passes.joint_sensors = {"A", "B"};
  o.passes.max_pass_samples = 300;
  return o;
}

// Sample i of pass `pass`: passes an hour apart in sample time; sigma 0 on odd samples (the
// channel's default fills it in), alpha a turn away from the principal value.
InputSample StationPassSample(const PlanarChannel& c, int pass, std::uint64_t i,
                              std::mt19937_64& rng) {
  InputSample s = c.At(i, rng);
  s.seq = static_cast<std::uint64_t>(pass) * 1'000'000 + i + 1;
  s.sample.t_ns += static_cast<std::int64_t>(pass) * 3'600'000'000'000LL;
  s.sample.alpha_rad += 2.0 * core::kPi;
  if (i % 2 == 1) s.sample.sigma_beta_rad = s.sample.sigma_alpha_rad = 0.0;
  return s;
}

TEST(WorkerPoolJoint, StationChannelsHandOverEachClosedPassWithItsSamples) {
  const PoolOptions o = JointOptions();
  JointSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(21);
  const PlanarChannel c = MakeChannel(rng);
  // A/T1: two passes of 120 samples (the gap closes the first, the drain the second);
  // B/T1: one pass of 400 samples, beyond max_pass_samples; C/T1: not a station sensor.
  for (int pass = 0; pass < 2; ++pass) {
    for (std::uint64_t i = 0; i < 120; ++i) {
      ASSERT_EQ(sut.Submit("A/T1", StationPassSample(c, pass, i, rng), 1), SubmitResult::kQueued);
    }
  }
  for (std::uint64_t i = 0; i < 400; ++i) {
    ASSERT_EQ(sut.Submit("B/T1", StationPassSample(c, 0, i, rng), 1), SubmitResult::kQueued);
    ASSERT_EQ(sut.Submit("C/T1", StationPassSample(c, 0, i, rng), 1), SubmitResult::kQueued);
  }
  sut.StopAndDrain();

  const std::vector<JointSink::Handed> handed = sink.handed();
  ASSERT_EQ(handed.size(), 3u);  // A's two passes, B's one; nothing of C
  int a_passes = 0;
  for (const JointSink::Handed& h : handed) {
    SCOPED_TRACE(h.channel + " pass " + std::to_string(h.pass.index));
    EXPECT_NE(h.sensor, "C");
    EXPECT_GE(h.sensor_updates_before, 1) << "handed over before its sensor estimate";
    if (h.sensor == "A") {
      ++a_passes;
      ASSERT_EQ(h.samples.size(), 120u);
      EXPECT_FALSE(h.truncated);
      EXPECT_EQ(h.pass.n_raw_samples, 120);
      EXPECT_EQ(h.samples.front().t_ns, h.pass.t_first_ns);
      EXPECT_EQ(h.samples.back().t_ns, h.pass.t_last_ns);
    } else {
      EXPECT_EQ(h.samples.size(), 300u);  // recording stopped at max_pass_samples
      EXPECT_TRUE(h.truncated);
      EXPECT_EQ(h.pass.n_raw_samples, 400);  // the pass itself saw every sample
    }
    for (std::size_t i = 0; i < h.samples.size(); ++i) {
      const core::Sample& s = h.samples[i];
      EXPECT_GT(s.sigma_beta_rad, 0.0);  // zero sigmas resolved to the channel's default
      EXPECT_GT(s.sigma_alpha_rad, 0.0);
      EXPECT_LE(std::abs(s.alpha_rad), core::kPi);  // normalised
      if (i > 0) {
        EXPECT_GT(s.t_ns, h.samples[i - 1].t_ns);
      }
    }
  }
  EXPECT_EQ(a_passes, 2);
}

}  // namespace
}  // namespace goniobias::service
