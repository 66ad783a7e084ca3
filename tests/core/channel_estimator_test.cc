#include "goniobias/core/channel_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "goniobias/core/synthetic.h"

namespace goniobias::core {
namespace {

TEST(ChannelEstimator, RefusesBadSamplesWithTheirReasonAndKeepsTheWindow) {
  ChannelEstimator sut(ChannelConfig{});
  ASSERT_FALSE(sut.Add({100, 0.1, 0.2, 0, 0}).has_value());
  EXPECT_EQ(sut.Add({101, NAN, 0.2, 0, 0}), ErrorCode::kNonFinite);
  EXPECT_EQ(sut.Add({102, 2.0, 0.2, 0, 0}), ErrorCode::kBetaOutOfRange);
  EXPECT_EQ(sut.Add({103, 0.1, 0.2, -1, 0}), ErrorCode::kInvalidSigma);
  EXPECT_EQ(sut.Add({99, 0.1, 0.2, 0, 0}), ErrorCode::kTimeBackwards);
  EXPECT_EQ(sut.size(), 1u);
  EXPECT_EQ(sut.accepted(), 1u);
}

TEST(ChannelEstimator, SlidesByCountAndByTime) {
  ChannelConfig cfg;
  cfg.window_samples = 10;
  cfg.min_samples = 3;
  cfg.window_ns = 5;
  ChannelEstimator sut(cfg);
  for (int t = 0; t < 4; ++t) ASSERT_FALSE(sut.Add({t, 0.1, 0.1 * t, 0, 0}).has_value());
  EXPECT_EQ(sut.size(), 4u);
  ASSERT_FALSE(sut.Add({20, 0.1, 1.0, 0, 0}).has_value());  // all older ones leave the window
  EXPECT_EQ(sut.size(), 1u);
  cfg.window_ns = 0;
  ChannelEstimator by_count(cfg);
  for (int t = 0; t < 25; ++t) ASSERT_FALSE(by_count.Add({t, 0.1, 0.01 * t, 0, 0}).has_value());
  EXPECT_EQ(by_count.size(), 10u);
  EXPECT_EQ(by_count.heap_bytes(), 10 * sizeof(Sample));
}

TEST(ChannelEstimator, EstimatesOnTheCadenceAndConvergesToTheTruth) {
  ChannelConfig cfg;
  cfg.window_samples = 256;
  cfg.recompute_every_samples = 50;
  ChannelEstimator sut(cfg);
  TrackSpec spec;
  spec.n_samples = 300;
  spec.s_beta_rad = -0.25 * kDegToRad;
  spec.s_alpha_rad = 3.0 * kDegToRad;
  std::mt19937_64 rng(21);
  const auto track = MakeTrack(spec, rng);
  std::vector<Sample> scratch;
  int estimates = 0;
  BiasEstimate last;
  for (Sample s : track) {
    s.sigma_beta_rad = s.sigma_alpha_rad = 0.0;  // 0 = the channel's default (10 arcsec)
    ASSERT_FALSE(sut.Add(s).has_value());
    if (sut.EstimateDue()) {
      last = sut.Estimate(scratch);
      ++estimates;
      EXPECT_FALSE(sut.EstimateDue());
    }
  }
  EXPECT_EQ(estimates, 6);
  ASSERT_TRUE(HasEstimate(last.status));
  EXPECT_EQ(last.n_samples, 256);
  EXPECT_LT(std::abs(last.s_beta_rad - spec.s_beta_rad), 4.0 * last.sigma_s_beta_rad);
}

TEST(ChannelEstimator, ConfigValidationNamesTheBadField) {
  ChannelConfig cfg;
  const char* field = nullptr;
  EXPECT_TRUE(IsValid(cfg, &field));
  cfg.min_samples = 1000;
  EXPECT_FALSE(IsValid(cfg, &field));
  EXPECT_STREQ(field, "min_samples");
}

}  // namespace
}  // namespace goniobias::core

namespace goniobias::core {
namespace {

TEST(ChannelEstimator, StaggeredCadenceDelaysTheFirstEstimateBeyondMinSamples) {
  ChannelConfig cfg;
  cfg.min_samples = 3;
  cfg.recompute_every_samples = 10;
  ChannelEstimator sut(cfg);
  sut.StaggerCadence(23);  // 23 mod 10 = 3: the first estimate after 3 + 3 samples, then every 10
  std::vector<Sample> scratch;
  std::vector<int> due_at;
  for (int t = 0; t < 30; ++t) {
    ASSERT_FALSE(sut.Add({t, 0.1, 0.05 * t, 0, 0}).has_value());
    if (sut.EstimateDue()) {
      due_at.push_back(t + 1);
      sut.Estimate(scratch);
    }
  }
  EXPECT_EQ(due_at, (std::vector<int>{6, 16, 26}));
  // Without the stagger the first estimate comes once min_samples and the count cadence agree.
  ChannelEstimator plain(cfg);
  due_at.clear();
  for (int t = 0; t < 30; ++t) {
    ASSERT_FALSE(plain.Add({t, 0.1, 0.05 * t, 0, 0}).has_value());
    if (plain.EstimateDue()) {
      due_at.push_back(t + 1);
      plain.Estimate(scratch);
    }
  }
  EXPECT_EQ(due_at, (std::vector<int>{10, 20, 30}));
}

}  // namespace
}  // namespace goniobias::core
