#include "goniobias/core/window.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/synthetic.h"

namespace goniobias::core {
namespace {

TEST(WindowEstimator, RecoversBiasExactlyWithoutNoise) {
  const unsigned seed = 3;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    TrackSpec spec;
    spec.inclination_rad = (3.0 + 75.0 * u(rng)) * kDegToRad;
    spec.node_rad = 360.0 * u(rng) * kDegToRad;
    spec.phase_start_rad = 360.0 * u(rng) * kDegToRad;
    spec.arc_rad = (30.0 + 120.0 * u(rng)) * kDegToRad;
    spec.n_samples = 30 + static_cast<int>(200 * u(rng));
    spec.s_beta_rad = (u(rng) - 0.5) * 4.0 * kDegToRad;
    spec.s_alpha_rad = (u(rng) - 0.5) * 10.0 * kDegToRad;
    spec.add_noise = false;
    const auto samples = MakeTrack(spec, rng);
    auto sut = EstimateByTriples(samples);
    ASSERT_TRUE(sut.ok()) << "seed " << seed << " trial " << trial;
    EXPECT_NEAR(sut->s_beta_rad, spec.s_beta_rad, 1e-12) << "seed " << seed << " trial " << trial;
    EXPECT_EQ(sut->n_triples_rejected, 0);
  }
}

struct McResult {
  double rmse_rad, mean_sigma_rad;
};
McResult RunMonteCarlo(TrackSpec spec, int trials, unsigned seed) {
  std::mt19937_64 rng(seed);
  double e2 = 0.0, s2 = 0.0;
  for (int t = 0; t < trials; ++t) {
    const auto samples = MakeTrack(spec, rng);
    auto r = EstimateByTriples(samples);
    if (!r.ok()) ADD_FAILURE() << "seed " << seed << " trial " << t;
    if (!r.ok()) continue;
    const double e = r->s_beta_rad - spec.s_beta_rad;
    e2 += e * e;
    s2 += r->sigma_s_beta_rad * r->sigma_s_beta_rad;
  }
  return {std::sqrt(e2 / trials), std::sqrt(s2 / trials)};
}

TEST(WindowEstimator, ReportedSigmaMatchesMonteCarloWithin20Percent) {
  struct Cell {
    double theta_deg, arc_deg, sigma_arcsec;
    int n;
  };
  for (const Cell c : {Cell{30, 60, 10, 201}, Cell{60, 90, 10, 99}, Cell{10, 120, 10, 150},
                       Cell{45, 40, 60, 201}}) {
    TrackSpec spec;
    spec.inclination_rad = c.theta_deg * kDegToRad;
    spec.arc_rad = c.arc_deg * kDegToRad;
    spec.n_samples = c.n;
    spec.s_beta_rad = 0.3 * kDegToRad;
    spec.s_alpha_rad = 1.0 * kDegToRad;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = c.sigma_arcsec * kArcsecToRad;
    const McResult mc = RunMonteCarlo(spec, 2000, 1234);
    std::printf(
        "[ MC       ] window theta=%g arc=%g N=%d sigma=%g\": reported %.3f\", RMSE %.3f\", "
        "ratio %.3f\n",
        c.theta_deg, c.arc_deg, c.n, c.sigma_arcsec, mc.mean_sigma_rad * kRadToArcsec,
        mc.rmse_rad * kRadToArcsec, mc.mean_sigma_rad / mc.rmse_rad);
    EXPECT_NEAR(mc.mean_sigma_rad / mc.rmse_rad, 1.0, 0.20)
        << "theta " << c.theta_deg << " arc " << c.arc_deg << " rmse_arcsec "
        << mc.rmse_rad * kRadToArcsec << " sigma_arcsec " << mc.mean_sigma_rad * kRadToArcsec;
  }
}

TEST(WindowEstimator, RejectsOutlyingSamplesAndStaysAccurate) {
  TrackSpec spec;
  spec.s_beta_rad = 0.5 * kDegToRad;
  std::mt19937_64 rng(5);
  auto samples = MakeTrack(spec, rng);
  for (std::size_t i = 5; i < samples.size(); i += 37) samples[i].beta_rad += 0.2 * kDegToRad;
  auto sut = EstimateByTriples(samples);
  ASSERT_TRUE(sut.ok());
  EXPECT_GE(sut->n_triples_rejected, 4);
  EXPECT_LT(std::abs(sut->s_beta_rad - spec.s_beta_rad), 4.0 * sut->sigma_s_beta_rad);
}

TEST(WindowEstimator, ReportsTypedErrorsForUnusableWindows) {
  std::mt19937_64 rng(1);
  TrackSpec spec;
  spec.n_samples = 2;
  auto r = EstimateByTriples(MakeTrack(spec, rng));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kTooFewSamples);

  // A plane through the pole axis: every alpha equal (mod 180 deg); S_beta unobservable.
  spec.n_samples = 60;
  spec.inclination_rad = 90.0 * kDegToRad;
  spec.phase_start_rad = 10.0 * kDegToRad;
  spec.arc_rad = 60.0 * kDegToRad;
  spec.add_noise = false;
  r = EstimateByTriples(MakeTrack(spec, rng));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDegenerateGeometry);

  // A 4 deg bias with a 1 deg prior bound.
  spec = TrackSpec{};
  spec.s_beta_rad = 4.0 * kDegToRad;
  WindowOptions opt;
  opt.max_abs_bias_rad = 1.0 * kDegToRad;
  const auto samples = MakeTrack(spec, rng);
  r = EstimateByTriples(samples, opt);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNoRootInBound);
}

TEST(EstimateBias, MapsErrorsToStatusesWithAReasonAndNoNumbers) {
  const BiasEstimate sut = EstimateBias({});
  EXPECT_EQ(sut.status, EstimateStatus::kTooFewSamples);
  EXPECT_FALSE(HasEstimate(sut.status));
  EXPECT_FALSE(sut.reason.empty());
  EXPECT_TRUE(std::isnan(sut.s_beta_rad));
}

TEST(EstimateBias, FlagsWeakGeometryWhenPredictedSigmaExceedsTheLimit) {
  TrackSpec spec;
  spec.arc_rad = 20.0 * kDegToRad;  // short arc: small and great circles look alike
  spec.n_samples = 60;
  std::mt19937_64 rng(8);
  EstimatorOptions opt;
  opt.max_sigma_rad = 100 * kArcsecToRad;
  const BiasEstimate sut = EstimateBias(MakeTrack(spec, rng), opt);
  EXPECT_EQ(sut.status, EstimateStatus::kWeakGeometry);
  EXPECT_GT(sut.sigma_s_beta_rad, opt.max_sigma_rad);
  EXPECT_FALSE(sut.reason.empty());
}

TEST(EstimateBias, CallsAWindowWhoseSigmaExceedsThePriorBoundUnobservable) {
  TrackSpec spec;  // a plane through the pole axis, with noise: alphas differ only by noise
  spec.inclination_rad = 90.0 * kDegToRad;
  spec.phase_start_rad = 10.0 * kDegToRad;
  spec.n_samples = 100;
  std::mt19937_64 rng(9);
  const BiasEstimate sut = EstimateBias(MakeTrack(spec, rng));
  EXPECT_EQ(sut.status, EstimateStatus::kDegenerateGeometry);
  EXPECT_TRUE(std::isnan(sut.s_beta_rad));
}

// Samples out of time order break a stated precondition (a caller's bug, not bad data): a debug
// build stops at the check with its file:line and condition; a release build has no check.
TEST(EstimateBiasDeathTest, SamplesOutOfTimeOrderTripThePreconditionInDebugBuilds) {
#ifdef NDEBUG
  GTEST_SKIP() << "preconditions are checked only when NDEBUG is not defined (Debug builds)";
#else
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  std::mt19937_64 rng(5);
  std::vector<Sample> samples = MakeTrack(TrackSpec{}, rng);
  std::swap(samples[10], samples[11]);
  EXPECT_DEATH((void)EstimateBias(samples),
               "estimator\\.cc:[0-9]+: goniobias precondition failed: .*IsTimeOrdered");
  EXPECT_DEATH((void)EstimateByTriples(samples),
               "window\\.cc:[0-9]+: goniobias precondition failed: .*IsTimeOrdered");
#endif
}

}  // namespace
}  // namespace goniobias::core
