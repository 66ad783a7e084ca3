// One channel's pipeline driven by hand, without a pool or a thread: what it hands out, in which
// order, and the correction its samples are given.
#include "pipeline/channel_pipeline.h"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "service/pool/pool_test_util.h"

namespace goniobias::service {
namespace {

// Records the calls in their order, as "kind:detail".
class OrderSink final : public ForwardingSink {
 public:
  void OnEstimate(std::string_view, std::uint32_t, const core::BiasEstimate&, std::uint64_t seq,
                  bool) noexcept override {
    calls.push_back("estimate:" + std::to_string(seq));
  }
  void OnPass(std::string_view channel, std::string_view sensor, std::uint32_t,
              const core::PassEstimate& p) noexcept override {
    calls.push_back("pass:" + std::string(channel) + "@" + std::string(sensor) + "#" +
                    std::to_string(p.index));
  }
  void OnSensor(std::string_view sensor, std::uint32_t, const core::SensorEstimate&,
                std::uint64_t seq) noexcept override {
    calls.push_back("sensor:" + std::string(sensor) + "#" + std::to_string(seq));
  }
  void OnPassSamples(std::string_view, std::string_view, const core::PassEstimate&,
                     std::span<const core::Sample> samples, bool) noexcept override {
    calls.push_back("samples:" + std::to_string(samples.size()));
  }
  std::vector<std::string> calls;
};

struct Fixture {
  core::ChannelConfig channel;
  SeqRules seq{16, 0};
  PassRules rules;
  SensorPipeline sensor{core::SensorCombinerConfig{}};
  OrderSink sink;
  PipelineOutput out;
  ChannelCounters cc;
  Fixture(bool record) {
    rules.config.gap_ns = 60'000'000'000LL;
    rules.config.estimator = channel.estimator;
    rules.record_samples = record;
    channel.pass_gap_ns = rules.config.gap_ns;
    out.sink = &sink;
    out.finished.reserve(8);
  }
};

TEST(ChannelPipeline, AGapPublishesThePassThenItsSensorThenItsSamplesBeforeTheNextSample) {
  Fixture f(/*record=*/true);
  ChannelPipeline sut("T/1", f.channel, f.seq, 0);
  sut.StartPasses(f.rules, &f.sensor, "T", 4);
  std::mt19937_64 rng(5);
  const testing::PlanarChannel c = testing::MakeChannel(rng);
  for (std::uint64_t i = 0; i < 40; ++i) {
    ASSERT_TRUE(sut.Add(c.At(i, rng), 0, f.cc, f.out).has_value()) << i;
  }
  EXPECT_TRUE(f.sink.calls.empty()) << "the pass is open";
  InputSample later = c.At(40, rng);
  later.sample.t_ns += 3'600'000'000'000LL;  // an hour later: a new pass
  const std::optional<core::Sample> taken = sut.Add(later, 0, f.cc, f.out);
  ASSERT_TRUE(taken.has_value());
  EXPECT_EQ(f.sink.calls, (std::vector<std::string>{"pass:T/1@T#4", "sensor:T#1", "samples:40"}));
  EXPECT_EQ(f.sensor.seq(), 1u);
  EXPECT_EQ(f.sensor.next_pass_id(), 1);
  EXPECT_EQ(f.cc.accepted.load(), 41u);
  sut.ClosePass(core::PassEnd::kOpen, f.out);
  ASSERT_EQ(f.sink.calls.size(), 6u);
  EXPECT_EQ(f.sink.calls[3], "pass:T/1@T#5") << "the channel's pass index counts on";
  EXPECT_EQ(f.sink.calls[5], "samples:1");
}

TEST(ChannelPipeline, SamplesAreCorrectedByTheSensorOnceItHasAnEstimateElseByTheChannel) {
  Fixture f(/*record=*/false);
  ChannelPipeline sut("T/1", f.channel, f.seq, 0);
  sut.StartPasses(f.rules, &f.sensor, "T", 0);
  std::mt19937_64 rng(8);
  const testing::PlanarChannel c = testing::MakeChannel(rng);
  InputSample first = c.At(0, rng);
  first.sample.sigma_beta_rad = 0.0;  // takes the channel's default
  const std::optional<core::Sample> r0 = sut.Add(first, 0, f.cc, f.out);
  ASSERT_TRUE(r0.has_value());
  const CorrectedSample none = sut.Correct(first, *r0);
  EXPECT_EQ(none.sample.sigma_beta_rad, f.channel.default_sigma_beta_rad);
  EXPECT_EQ(none.sample.alpha_rad, first.sample.alpha_rad) << "as received, not normalised";
  EXPECT_EQ(none.applied.source, core::CorrectionSource::kNone);
  for (std::uint64_t i = 1; i < 60; ++i) ASSERT_TRUE(sut.Add(c.At(i, rng), 0, f.cc, f.out));
  std::vector<core::Sample> scratch;
  sut.Estimate(scratch, 1, false, f.cc, f.out);
  ASSERT_EQ(f.sink.calls.back(), "estimate:1");
  const InputSample next = c.At(60, rng);
  const CorrectedSample by_channel = sut.Correct(next, *sut.Add(next, 2, f.cc, f.out));
  EXPECT_EQ(by_channel.applied.source, core::CorrectionSource::kChannel);
  sut.ClosePass(core::PassEnd::kOpen, f.out);
  ASSERT_TRUE(f.sensor.correction().valid);
  InputSample after = c.At(61, rng);
  after.sample.t_ns += 3'600'000'000'000LL;
  const CorrectedSample by_sensor = sut.Correct(after, *sut.Add(after, 3, f.cc, f.out));
  EXPECT_EQ(by_sensor.applied.source, core::CorrectionSource::kSensor);
}

TEST(ChannelPipeline, RefusalsAreCountedByReasonAndChangeNothing) {
  Fixture f(/*record=*/false);
  ChannelPipeline sut("T/1", f.channel, f.seq, 0);
  std::mt19937_64 rng(9);
  const testing::PlanarChannel c = testing::MakeChannel(rng);
  ASSERT_TRUE(sut.Add(c.At(0, rng), 0, f.cc, f.out));
  EXPECT_FALSE(sut.Add(c.At(0, rng), 0, f.cc, f.out)) << "the same seq again";
  InputSample nan = c.At(1, rng);
  nan.sample.beta_rad = std::nan("");
  EXPECT_FALSE(sut.Add(nan, 0, f.cc, f.out));
  EXPECT_EQ(f.cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)].load(), 1u);
  EXPECT_EQ(f.cc.rejected[static_cast<std::size_t>(RejectReason::kNonFinite)].load(), 1u);
  EXPECT_EQ(f.cc.accepted.load(), 1u);
  EXPECT_EQ(sut.estimator().size(), 1u);
}

}  // namespace
}  // namespace goniobias::service
