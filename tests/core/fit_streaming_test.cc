// The fit in its streaming form: ChannelEstimator re-estimates on a cadence by count or by time,
// over a window bounded by count and by time, with fixed memory; the window that holds a manoeuvre
// is split and the latest planar segment is reported.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string_view>

#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic_nonplanar.h"

namespace goniobias::core {
namespace {

// The one field Validate reports, or "" when it reports none or several.
std::string_view OnlyBadField(const ChannelConfig& cfg) {
  const auto r = Validate(cfg);
  return !r.ok() && r.error().size() == 1 ? r.error().front().field : std::string_view{};
}

TEST(ChannelFit, ConfigValidationNamesTheBadFitOption) {
  ChannelConfig cfg;
  ASSERT_TRUE(Validate(cfg).ok());
  cfg.estimator.chi2_false_alarm = 0.0;
  EXPECT_EQ(OnlyBadField(cfg), "chi2_false_alarm");
  cfg.estimator.chi2_false_alarm = 1e-3;
  cfg.estimator.plane_turn_prior_rad = -1.0;
  EXPECT_EQ(OnlyBadField(cfg), "plane_turn_prior_rad");
  cfg.estimator.plane_turn_prior_rad = 0.0;
  cfg.estimator.fit.max_iterations = 0;
  EXPECT_EQ(OnlyBadField(cfg), "fit.max_iterations");
}

TEST(ChannelFit, ReestimatesOnTheTimeCadenceWithIrregularSampling) {
  ChannelConfig cfg;
  cfg.window_samples = 200;
  cfg.recompute_every_samples = 0;
  cfg.recompute_every_ns = 30'000'000'000LL;  // every 30 s of sample time
  cfg.min_samples = 60;                       // 9 deg of arc: S_beta observable
  ChannelEstimator sut(cfg);
  TrackSpec spec;
  spec.n_samples = 400;
  spec.s_beta_rad = 0.1 * kDegToRad;
  std::mt19937_64 rng(4);
  auto track = MakeTrack(spec, rng);
  std::uniform_int_distribution<int> jitter_ms(0, 900);
  std::int64_t t_ns = 0;
  std::int64_t last_estimate_t_ns = -1;
  std::vector<Sample> scratch;
  int estimates = 0;
  for (Sample s : track) {
    t_ns += 1'000'000'000LL + jitter_ms(rng) * 1'000'000LL;  // 1.0-1.9 s apart
    s.t_ns = t_ns;
    ASSERT_TRUE(sut.Add(s).ok());
    if (!sut.EstimateDue()) continue;
    if (last_estimate_t_ns >= 0) {
      EXPECT_GE(t_ns - last_estimate_t_ns, cfg.recompute_every_ns);
    }
    const BiasEstimate e = sut.Estimate(scratch);
    ASSERT_TRUE(HasEstimate(e.status)) << ToString(e.status) << " " << e.reason;
    EXPECT_EQ(e.method, EstimateMethod::kFit);
    EXPECT_LT(std::abs(e.s_beta_rad - spec.s_beta_rad), 4.0 * e.sigma_s_beta_rad);
    last_estimate_t_ns = t_ns;
    ++estimates;
  }
  // ~ (total time - time to min_samples) / 30 s
  EXPECT_GE(estimates, static_cast<int>(t_ns / cfg.recompute_every_ns) - 4);
}

TEST(ChannelFit, TimeWindowBoundsTheSamplesTheFitUses) {
  ChannelConfig cfg;
  cfg.window_samples = 500;
  cfg.window_ns = 99'000'000'000LL;  // 100 samples at 1 Hz
  ChannelEstimator sut(cfg);
  TrackSpec spec;
  spec.n_samples = 300;
  std::mt19937_64 rng(5);
  for (const Sample& s : MakeTrack(spec, rng)) ASSERT_TRUE(sut.Add(s).ok());
  std::vector<Sample> scratch;
  const BiasEstimate e = sut.Estimate(scratch);
  EXPECT_EQ(sut.size(), 100u);
  EXPECT_EQ(e.n_samples_window, 100);
  EXPECT_EQ(e.t_last_ns - e.t_first_ns, cfg.window_ns);
  EXPECT_EQ(sut.heap_bytes(), 500 * (sizeof(Sample) + 1));  // fixed at construction
}

TEST(ChannelFit, SlidingWindowSplitsAtAManoeuvreAndRecoversWhenItLeaves) {
  ChannelConfig cfg;
  cfg.window_samples = 200;
  cfg.recompute_every_samples = 25;
  ChannelEstimator sut(cfg);
  NonPlanarSpec spec;
  spec.base.n_samples = 700;
  spec.base.arc_rad = 150.0 * kDegToRad;
  spec.base.inclination_rad = 40.0 * kDegToRad;
  spec.base.s_beta_rad = -0.15 * kDegToRad;
  spec.manoeuvre_fraction = 300.0 / 699.0;  // sample 300
  spec.manoeuvre_turn_rad = 0.5 * kDegToRad;
  const unsigned seed = 6;
  std::mt19937_64 rng(seed);
  const auto track = MakeNonPlanarTrack(spec, rng);
  const std::int64_t t_manoeuvre_ns = track[300].t_ns;
  std::vector<Sample> scratch;
  int segmented = 0, clean_after = 0, violations = 0;
  for (const Sample& s : track) {
    ASSERT_TRUE(sut.Add(s).ok());
    if (!sut.EstimateDue()) continue;
    const BiasEstimate e = sut.Estimate(scratch);
    ASSERT_TRUE(HasEstimate(e.status));
    const bool straddles = e.t_first_ns < t_manoeuvre_ns && e.t_last_ns >= t_manoeuvre_ns;
    const bool flagged =
        e.status != EstimateStatus::kOk && e.status != EstimateStatus::kWeakGeometry;
    if (e.status == EstimateStatus::kSegmented) {
      ++segmented;
      EXPECT_GE(e.t_first_ns, t_manoeuvre_ns - 5'000'000'000LL) << "segment starts before the turn";
      EXPECT_LT(e.n_samples, e.n_samples_window);
    }
    if (!straddles && e.t_first_ns >= t_manoeuvre_ns)
      clean_after += e.status == EstimateStatus::kOk;
    violations +=
        !flagged && std::abs(e.s_beta_rad - spec.base.s_beta_rad) > 4.0 * e.sigma_s_beta_rad;
  }
  std::printf(
      "[ STREAM   ] manoeuvre 0.5 deg: %d segmented windows, %d clean windows after it, "
      "%d violations\n",
      segmented, clean_after, violations);
  EXPECT_GE(segmented, 4) << "seed " << seed;
  EXPECT_GE(clean_after, 4) << "seed " << seed;
  EXPECT_EQ(violations, 0) << "seed " << seed;
}

}  // namespace
}  // namespace goniobias::core
