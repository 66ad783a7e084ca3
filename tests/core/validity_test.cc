// Model validity: the quantiles of the tests (against tables and against Boost.Math evaluated in
// long double), false alarms on planar data, and the non-planar motions of docs/method.md,
// validity tests, where the planar fit is confidently wrong: every such estimate must be flagged
// (non_planar, segmented, model_sensitive) or carry a sigma with |error| <= 4 sigma.
#include "internal/validity.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic_nonplanar.h"

namespace goniobias::core {
namespace {

using internal::ChiSquareUpperQuantile;
using internal::NormalUpperQuantile;

bool Flagged(EstimateStatus s) {
  return s == EstimateStatus::kNonPlanar || s == EstimateStatus::kSegmented ||
         s == EstimateStatus::kModelSensitive;
}

struct ScenarioStats {
  int trials = 0;
  int planar_confidently_wrong = 0;  // |fit error| > 4 fit sigma
  int flagged = 0;
  int segmented = 0;
  int violations = 0;  // not flagged and |error| > 4 reported sigma
  int covered = 0;     // |error| <= 4 reported sigma
  double mean_samples_kept = 0.0;
};

ScenarioStats RunScenario(const char* name, const NonPlanarSpec& spec, int trials, unsigned seed,
                          const EstimatorOptions& options = {}) {
  std::mt19937_64 rng(seed);
  FitWorkspace ws;
  ScenarioStats st;
  for (int t = 0; t < trials; ++t) {
    const auto samples = MakeNonPlanarTrack(spec, rng);
    const BiasEstimate e = EstimateBias(samples, options);
    if (!HasEstimate(e.status)) {
      ADD_FAILURE() << name << ": no estimate, seed " << seed << " trial " << t << " "
                    << ToString(e.status);
      continue;
    }
    ++st.trials;
    // The one-plane fit of the whole window, as the pipeline without validity checks reports it.
    auto whole = FitPlane(samples, e.triple_s_beta_rad,
                          AlgebraicPlaneNormal(samples, e.triple_s_beta_rad), FitOptions{}, ws);
    const double fit_err = whole ? whole->s_beta_rad - spec.base.s_beta_rad : 0.0;
    const double fit_sigma = whole ? whole->sigma_s_beta_rad : 1.0;
    const double err = e.s_beta_rad - spec.base.s_beta_rad;
    st.planar_confidently_wrong += std::abs(fit_err) > 4.0 * fit_sigma;
    st.flagged += Flagged(e.status);
    st.segmented += e.status == EstimateStatus::kSegmented;
    const bool covered = std::abs(err) <= 4.0 * e.sigma_s_beta_rad;
    st.covered += covered;
    st.violations += !Flagged(e.status) && !covered;
    st.mean_samples_kept += e.n_samples;
  }
  st.mean_samples_kept /= std::max(1, st.trials);
  std::printf(
      "[ MC       ] %-34s trials %d: planar fit confidently wrong %5.1f %%, flagged %5.1f %%, "
      "segmented %5.1f %%, |err| <= 4 sigma %5.1f %%, violations %d, samples kept %.1f\n",
      name, st.trials, 100.0 * st.planar_confidently_wrong / st.trials,
      100.0 * st.flagged / st.trials, 100.0 * st.segmented / st.trials,
      100.0 * st.covered / st.trials, st.violations, st.mean_samples_kept);
  return st;
}

TrackSpec Base(double theta_deg, double arc_deg, int n, double sigma_arcsec) {
  TrackSpec b;
  b.inclination_rad = theta_deg * kDegToRad;
  b.node_rad = 20.0 * kDegToRad;
  b.arc_rad = arc_deg * kDegToRad;
  b.n_samples = n;
  b.s_beta_rad = 0.2 * kDegToRad;
  b.s_alpha_rad = -0.5 * kDegToRad;
  b.sigma_beta_rad = b.sigma_alpha_rad = sigma_arcsec * kArcsecToRad;
  return b;
}

TEST(ChiSquareQuantile, MatchesTabulatedValues) {
  // Tables: chi2(1) 10.828, chi2(2) 13.816, chi2(3) 16.266 at 1e-3; chi2(100) 149.449 at 1e-3;
  // chi2(3) 25.902 at 1e-5.
  EXPECT_NEAR(ChiSquareUpperQuantile(1, 1e-3), 10.828, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(2, 1e-3), 13.816, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(3, 1e-3), 16.266, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(100, 1e-3), 149.449, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(3, 1e-5), 25.902, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(197, 0.5), 196.334, 1e-2);
  EXPECT_NEAR(NormalUpperQuantile(0.025), 1.959964, 1e-6);
}

TEST(ChiSquareQuantile, MatchesLongDoubleEvaluationTo1e12OverTheRangeUsed) {
  // The thresholds are evaluated in double (promote_double<false>, for speed); the oracle is the
  // same Boost.Math inversion with its default promotion to long double. Range: every dof a
  // window can have (1..1e5) and every false-alarm probability a config can ask for.
  namespace bm = boost::math;
  using Oracle = bm::policies::policy<bm::policies::promote_double<true>>;
  std::vector<int> dofs;
  for (int d = 1; d <= 300; ++d) dofs.push_back(d);
  for (int d = 301; d < 100000; d += d / 7) dofs.push_back(d);
  dofs.push_back(100000);
  double worst = 0.0;
  for (const double p : {1e-12, 1e-9, 1e-7, 1e-5, 1e-3, 1e-2, 0.05, 0.1, 0.25, 0.5}) {
    const double z = bm::quantile(bm::complement(bm::normal_distribution<double, Oracle>(), p));
    EXPECT_NEAR(NormalUpperQuantile(p), z, 1e-12 * std::max(1.0, std::abs(z))) << "p " << p;
    for (const int dof : dofs) {
      const double want =
          bm::quantile(bm::complement(bm::chi_squared_distribution<double, Oracle>(dof), p));
      const double rel = std::abs(ChiSquareUpperQuantile(dof, p) - want) / want;
      worst = std::max(worst, rel);
      ASSERT_LT(rel, 1e-12) << "dof " << dof << " p " << p;
    }
  }
  std::printf("[ quantile ] worst relative difference to the long-double evaluation: %.2g\n",
              worst);
}

TEST(Validity, FalseAlarmRateOnPlanarDataIsNearTheDesign) {
  // Three tests at 1e-3 each: at most 3e-3 per window by the union bound.
  const unsigned seed = 99;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  constexpr int kTrials = 3000;
  int flagged = 0;
  for (int t = 0; t < kTrials; ++t) {
    TrackSpec spec = Base(10.0 + 60.0 * u(rng), 20.0 + 100.0 * u(rng),
                          50 + static_cast<int>(250 * u(rng)), 1.0 + 59.0 * u(rng));
    spec.sigma_alpha_rad *= 0.3 + 2.7 * u(rng);
    const auto samples = MakeTrack(spec, rng);
    const BiasEstimate e = EstimateBias(samples);
    ASSERT_TRUE(HasEstimate(e.status)) << "seed " << seed << " trial " << t;
    flagged += Flagged(e.status);
  }
  const double rate = static_cast<double>(flagged) / kTrials;
  std::printf("[ MC       ] planar false-alarm rate %.4f (%d of %d windows), design <= 0.003\n",
              rate, flagged, kTrials);
  EXPECT_LE(flagged, 20) << "seed " << seed;  // expected <= 9; 20 is beyond its Poisson 99.9 %
}

// Amplitudes here are where the tests have (nearly) full power; the marginal amplitudes, where a
// confidently wrong planar fit can pass every test, are measured in bench/accuracy_grid.cc
// (docs/accuracy.md, "validity" table).
TEST(Validity, TurningNodeIsDetectedOrCovered) {
  NonPlanarSpec spec;
  spec.base = Base(40, 120, 300, 10);
  spec.node_turn_rad = 300.0 * kArcsecToRad;  // slow precession of the node
  const ScenarioStats st = RunScenario("node turns 300\" over the window", spec, 200, 7);
  EXPECT_GT(st.planar_confidently_wrong, st.trials / 2) << "scenario does not bite";
  EXPECT_EQ(st.violations, 0);
}

TEST(Validity, TurnConfoundedWithTheBiasIsCoveredByThePlaneTurnPrior) {
  // Theta turning over a 60 deg arc is almost a pure S_beta signature (docs/method.md, validity
  // tests): no test on the residuals can see it. Only a prior on the turn makes the sigma honest.
  NonPlanarSpec spec;
  spec.base = Base(30, 60, 200, 10);
  spec.inclination_turn_rad = 60.0 * kArcsecToRad;
  const ScenarioStats blind = RunScenario("theta turns 60\", no prior", spec, 200, 8);
  EXPECT_GT(blind.planar_confidently_wrong, blind.trials / 2) << "scenario does not bite";
  EXPECT_GT(blind.violations, blind.trials / 2) << "undetectable without a prior (documented)";
  EstimatorOptions with_prior;
  with_prior.plane_turn_prior_rad = 60.0 * kArcsecToRad;
  const ScenarioStats st = RunScenario("theta turns 60\", prior 60\"", spec, 200, 8, with_prior);
  EXPECT_EQ(st.violations, 0);
}

TEST(Validity, OutOfPlaneWobbleIsDetectedOrCovered) {
  NonPlanarSpec spec;
  spec.base = Base(35, 90, 250, 10);
  spec.wobble_amplitude_rad = 40.0 * kArcsecToRad;
  spec.wobble_cycles = 0.75;
  const ScenarioStats st = RunScenario("wobble 40\", 0.75 cycle", spec, 200, 9);
  EXPECT_GT(st.planar_confidently_wrong, st.trials / 4) << "scenario does not bite";
  EXPECT_EQ(st.violations, 0);
}

TEST(Validity, ManoeuvreMidwaySplitsTheWindowAndKeepsTheLatestSegment) {
  NonPlanarSpec spec;
  spec.base = Base(45, 80, 240, 10);
  spec.manoeuvre_fraction = 0.5;
  spec.manoeuvre_turn_rad = 0.3 * kDegToRad;
  const ScenarioStats st = RunScenario("manoeuvre 0.3 deg at 50 %", spec, 200, 10);
  EXPECT_GT(st.planar_confidently_wrong, st.trials / 2) << "scenario does not bite";
  EXPECT_GE(st.segmented, st.trials * 95 / 100);
  EXPECT_EQ(st.violations, 0);
  EXPECT_NEAR(st.mean_samples_kept, 120.0, 6.0);
}

TEST(Validity, SegmentedReportNamesTheChangePointAndTheSamplesKept) {
  NonPlanarSpec spec;
  spec.base = Base(45, 80, 240, 10);
  spec.manoeuvre_fraction = 0.7;
  spec.manoeuvre_turn_rad = 1.0 * kDegToRad;
  std::mt19937_64 rng(12);
  const auto samples = MakeNonPlanarTrack(spec, rng);
  const BiasEstimate sut = EstimateBias(samples);
  ASSERT_EQ(sut.status, EstimateStatus::kSegmented) << sut.reason;
  EXPECT_EQ(sut.n_samples_window, 240);
  EXPECT_NEAR(sut.n_samples, 72, 3);
  EXPECT_EQ(sut.change_point_t_ns, samples[samples.size() - sut.n_samples].t_ns);
  EXPECT_EQ(sut.t_first_ns, sut.change_point_t_ns);
  EXPECT_LT(std::abs(sut.s_beta_rad - spec.base.s_beta_rad), 4.0 * sut.sigma_s_beta_rad);
  EXPECT_FALSE(sut.reason.empty());
}

}  // namespace
}  // namespace goniobias::core
