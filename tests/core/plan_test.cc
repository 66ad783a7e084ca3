#include "goniobias/core/plan.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "goniobias/core/estimator.h"
#include "goniobias/core/synthetic.h"

namespace goniobias::core {
namespace {

PlanGeometry MakePlanGeometry(double theta_deg, double arc_deg, int n) {
  PlanGeometry g;
  g.inclination_rad = theta_deg * kDegToRad;
  g.arc_rad = arc_deg * kDegToRad;
  g.n_samples = n;
  return g;
}

TEST(Plan, AchievableSigmaIsTheBoundAndScalesWithTheNoise) {
  const PlanGeometry g = MakePlanGeometry(30, 60, 201);
  auto sut = PlanAchievableSigma(g, 10 * kArcsecToRad, 10 * kArcsecToRad);
  ASSERT_TRUE(sut.ok());
  PassGeometry pass;
  pass.inclination_rad = g.inclination_rad;
  pass.arc_rad = g.arc_rad;
  pass.n_samples = 201;
  EXPECT_NEAR(sut->crlb_sigma_s_beta_rad / CrlbSigmaSBetaRad(pass), 1.0, 1e-9);
  auto twice = PlanAchievableSigma(g, 20 * kArcsecToRad, 20 * kArcsecToRad);
  EXPECT_NEAR(twice->crlb_sigma_s_beta_rad / sut->crlb_sigma_s_beta_rad, 2.0, 1e-9);
  EXPECT_TRUE(sut->weak_reason.empty());
}

TEST(Plan, MaxSensorNoiseInvertsTheAchievableSigma) {
  const PlanGeometry g = MakePlanGeometry(45, 40, 300);
  auto sut = PlanMaxSensorNoise(g, 5 * kArcsecToRad, 3.0);
  ASSERT_TRUE(sut.ok());
  EXPECT_NEAR(sut->sigma_alpha_rad / sut->sigma_beta_rad, 3.0, 1e-12);
  auto back = PlanAchievableSigma(g, sut->sigma_beta_rad, sut->sigma_alpha_rad);
  EXPECT_NEAR(back->crlb_sigma_s_beta_rad / (5 * kArcsecToRad), 1.0, 1e-9);
}

TEST(Plan, RateAndDurationGiveTheSampleCount) {
  PlanGeometry g = MakePlanGeometry(30, 60, 0);
  g.rate_hz = 2.0;
  g.duration_s = 100.0;
  EXPECT_EQ(PlanSamples(g), 201);
  g.rate_hz = 0.0;
  EXPECT_EQ(PlanSamples(g), 0);
  EXPECT_EQ(PlanAchievableSigma(g, 1e-5, 1e-5).error().code, ErrorCode::kTooFewSamples);
}

TEST(Plan, NamesWeakGeometryAndRefusesTheUnobservable) {
  EXPECT_FALSE(PlanAchievableSigma(MakePlanGeometry(1, 60, 200), 1e-5, 1e-5)->weak_reason.empty());
  EXPECT_FALSE(PlanAchievableSigma(MakePlanGeometry(30, 2, 200), 1e-5, 1e-5)->weak_reason.empty());
  EXPECT_EQ(PlanAchievableSigma(MakePlanGeometry(90, 60, 200), 1e-5, 1e-5).error().code,
            ErrorCode::kDegenerateGeometry);
  EXPECT_EQ(PlanAchievableSigma(MakePlanGeometry(30, 60, 200), -1.0, 1e-5).error().code,
            ErrorCode::kInvalidSigma);
  EXPECT_EQ(PlanMaxSensorNoise(MakePlanGeometry(30, 60, 200), 0.0).error().code,
            ErrorCode::kInvalidSigma);
}

TEST(Plan, SensorAtTheMaximumNoiseMeetsTheTargetInMonteCarlo) {
  // The engineering promise: a sensor with the planned noise gives the target sigma with the fit.
  const PlanGeometry g = MakePlanGeometry(35, 70, 150);
  const double target_rad = 20 * kArcsecToRad;
  auto plan = PlanMaxSensorNoise(g, target_rad, 2.0);
  ASSERT_TRUE(plan.ok());
  TrackSpec spec;
  spec.inclination_rad = g.inclination_rad;
  spec.arc_rad = g.arc_rad;
  spec.n_samples = plan->n_samples;
  spec.s_beta_rad = 0.1 * kDegToRad;
  spec.sigma_beta_rad = plan->sigma_beta_rad;
  spec.sigma_alpha_rad = plan->sigma_alpha_rad;
  const unsigned seed = 31;
  std::mt19937_64 rng(seed);
  double e2 = 0.0;
  constexpr int kTrials = 600;
  for (int t = 0; t < kTrials; ++t) {
    const BiasEstimate e = EstimateBias(MakeTrack(spec, rng));
    ASSERT_TRUE(HasEstimate(e.status)) << "seed " << seed << " trial " << t;
    e2 += (e.s_beta_rad - spec.s_beta_rad) * (e.s_beta_rad - spec.s_beta_rad);
  }
  const double rmse = std::sqrt(e2 / kTrials);
  std::printf(
      "[ MC       ] plan: sigma_beta %.2f\" sigma_alpha %.2f\" -> fit RMSE %.2f\" (target "
      "%.2f\")\n",
      plan->sigma_beta_rad * kRadToArcsec, plan->sigma_alpha_rad * kRadToArcsec,
      rmse * kRadToArcsec, target_rad * kRadToArcsec);
  EXPECT_LE(rmse / target_rad, 1.10) << "seed " << seed;
}

}  // namespace
}  // namespace goniobias::core
