// Mis-declared and unknown noise (docs/method.md, noise level from the residuals): the validity
// tests must keep their false-alarm rate when a declared sigma is off by 2x either way per axis,
// and with sigma_source residuals the reported sigma must match the real error (NEES near 1)
// whatever the placeholder weight was.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/synthetic.h"

namespace goniobias::core {
namespace {

bool IsFlagged(EstimateStatus s) {
  return s == EstimateStatus::kNonPlanar || s == EstimateStatus::kSegmented ||
         s == EstimateStatus::kModelSensitive;
}

// A clean planar track with true noise (true_beta, true_alpha) whose samples declare
// (declared_beta, declared_alpha) instead.
std::vector<Sample> MisDeclaredTrack(TrackSpec spec, double true_beta_rad, double true_alpha_rad,
                                     double declared_beta_rad, double declared_alpha_rad,
                                     std::mt19937_64& rng) {
  spec.sigma_beta_rad = true_beta_rad;
  spec.sigma_alpha_rad = true_alpha_rad;
  spec.add_noise = true;
  std::vector<Sample> samples = MakeTrack(spec, rng);
  for (Sample& s : samples) {
    s.sigma_beta_rad = declared_beta_rad;
    s.sigma_alpha_rad = declared_alpha_rad;
  }
  return samples;
}

TEST(Noise, DeclaredAlphaNoiseFarAboveTheRealOneDoesNotFlagCleanPlanarChannels) {
  // As measured on recorded channels: 3.6" declared on alpha where there is (almost) none, a few
  // arcsec on beta, 2k to 200k samples. The planar estimates are right; none may be flagged.
  const unsigned seed = 2026;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int flagged = 0, trials = 0;
  for (const int n : {2000, 20000, 200000}) {
    for (int c = 0; c < 10; ++c) {
      TrackSpec spec;
      spec.inclination_rad = (20.0 + 50.0 * u(rng)) * kDegToRad;
      spec.node_rad = 360.0 * u(rng) * kDegToRad;
      spec.arc_rad = (40.0 + 80.0 * u(rng)) * kDegToRad;
      spec.n_samples = n;
      spec.s_beta_rad = 30.0 * kArcsecToRad;
      spec.dt_ns = 100'000'000;
      const auto samples = MisDeclaredTrack(spec, 3.0 * kArcsecToRad, 1e-3 * kArcsecToRad,
                                            3.0 * kArcsecToRad, 3.6 * kArcsecToRad, rng);
      const BiasEstimate e = EstimateBias(samples);
      ASSERT_TRUE(HasEstimate(e.status)) << "n " << n << " channel " << c;
      ++trials;
      if (IsFlagged(e.status)) {
        ++flagged;
        std::printf(
            "[ flagged  ] n %d channel %d: %s chi2/dof %.3f (thr %.3f) score %.2f lr %.2f "
            "shift %.2f (thr %.2f) sigma %.4g\" fit sigma %.4g\"\n",
            n, c, std::string(ToString(e.status)).c_str(), e.chi2 / e.dof, e.chi2_threshold / e.dof,
            e.drift_score_chi2, e.drift_lr_chi2, e.drift_shift_chi2, e.drift_shift_threshold,
            e.sigma_s_beta_rad * kRadToArcsec, e.fit_sigma_s_beta_rad * kRadToArcsec);
      }
      EXPECT_LT(std::abs(e.s_beta_rad - spec.s_beta_rad),
                5.0 * e.fit_sigma_s_beta_rad + 0.3 * kArcsecToRad)
          << "n " << n << " channel " << c;
    }
  }
  std::printf("[ MC       ] declared alpha 3.6\", true ~0: %d of %d clean channels flagged\n",
              flagged, trials);
  EXPECT_EQ(flagged, 0) << "seed " << seed;
}

TEST(Noise, FalseAlarmRateHoldsWhenTheDeclaredSigmaIsOffByTwoPerAxis) {
  // The grid of docs/accuracy.md (false alarms with mis-declared noise): declared sigma 0.5x, 1x
  // and 2x the true one on each axis, planar windows of 50 to 2,000 samples, random geometry.
  const unsigned seed = 41;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  constexpr int kTrialsPerCell = 250;
  int total_flagged = 0, total = 0;
  for (const double kb : {0.5, 1.0, 2.0}) {
    for (const double ka : {0.5, 1.0, 2.0}) {
      int flagged = 0;
      for (int t = 0; t < kTrialsPerCell; ++t) {
        TrackSpec spec;
        spec.inclination_rad = (10.0 + 60.0 * u(rng)) * kDegToRad;
        spec.node_rad = 360.0 * u(rng) * kDegToRad;
        spec.arc_rad = (20.0 + 100.0 * u(rng)) * kDegToRad;
        spec.n_samples = 50 + static_cast<int>(1950.0 * u(rng) * u(rng));
        spec.s_beta_rad = 0.2 * kDegToRad;
        const double true_beta = (1.0 + 29.0 * u(rng)) * kArcsecToRad;
        const double true_alpha = true_beta * (0.3 + 2.7 * u(rng));
        const auto samples =
            MisDeclaredTrack(spec, true_beta, true_alpha, kb * true_beta, ka * true_alpha, rng);
        const BiasEstimate e = EstimateBias(samples);
        ASSERT_TRUE(HasEstimate(e.status)) << "seed " << seed << " cell " << kb << "," << ka;
        flagged += IsFlagged(e.status);
      }
      std::printf("[ MC       ] declared/true beta %.1f alpha %.1f: %d of %d flagged\n", kb, ka,
                  flagged, kTrialsPerCell);
      // Measured 0 per cell (docs/accuracy.md); 0.75 expected at the design rate, 5 is its
      // Poisson 99.9 % point. Before the drift tests were put to every axis ratio the window
      // cannot exclude, 0 to 17 per cell (the most at declared/true 2 and 0.5, where short
      // windows cannot separate the axes); before the per-axis noise estimate, 7 to 250.
      EXPECT_LE(flagged, 5) << "declared/true beta " << kb << " alpha " << ka << ", seed " << seed;
      total_flagged += flagged;
      total += kTrialsPerCell;
    }
  }
  std::printf("[ MC       ] mis-declared grid: false-alarm rate %.4f (%d of %d), design <= 0.003\n",
              static_cast<double>(total_flagged) / total, total_flagged, total);
  // The design: at most 3e-3 (6.75 windows); 15 is beyond its Poisson 99.9 % point. Measured 0;
  // before the axis-ratio hypotheses 31 (1.4 %), before the per-axis noise estimate 792 (35 %).
  EXPECT_LE(total_flagged, 15) << "seed " << seed;
}

struct NeesStats {
  int trials = 0;
  double nees = 0.0;           // mean (error / reported sigma)^2
  double rmse_rad = 0.0;       // root mean square error
  double rms_sigma_rad = 0.0;  // root mean square reported sigma
};

// Monte Carlo of sigma_source residuals: the samples carry the guessed sigma, the noise is
// (true_over_guess_beta, true_over_guess_alpha) times it.
NeesStats RunResidualScaled(double true_over_guess_beta, double true_over_guess_alpha, int trials,
                            unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  EstimatorOptions options;
  options.sigma_source = SigmaSource::kResiduals;
  NeesStats st;
  double sum_e2 = 0.0, sum_sigma = 0.0;
  for (int t = 0; t < trials; ++t) {
    TrackSpec spec;
    spec.inclination_rad = (25.0 + 40.0 * u(rng)) * kDegToRad;
    spec.node_rad = 360.0 * u(rng) * kDegToRad;
    spec.arc_rad = (50.0 + 70.0 * u(rng)) * kDegToRad;
    spec.n_samples = 100 + static_cast<int>(400.0 * u(rng));
    spec.s_beta_rad = 0.1 * kDegToRad;
    const double guess = 10.0 * kArcsecToRad;
    const auto samples = MisDeclaredTrack(spec, true_over_guess_beta * guess,
                                          true_over_guess_alpha * guess, guess, guess, rng);
    const BiasEstimate e = EstimateBias(samples, options);
    EXPECT_EQ(e.sigma_source, SigmaSource::kResiduals);
    EXPECT_FALSE(e.chi2_test_applied);
    EXPECT_TRUE(std::isnan(e.chi2_threshold));
    if (!HasEstimate(e.status) || e.method != EstimateMethod::kFit) {
      ADD_FAILURE() << "seed " << seed << " trial " << t << ": " << ToString(e.status);
      continue;
    }
    const double err = e.s_beta_rad - spec.s_beta_rad;
    st.nees += err * err / (e.sigma_s_beta_rad * e.sigma_s_beta_rad);
    sum_e2 += err * err;
    sum_sigma += e.sigma_s_beta_rad * e.sigma_s_beta_rad;
    ++st.trials;
  }
  st.nees /= std::max(1, st.trials);
  st.rmse_rad = std::sqrt(sum_e2 / std::max(1, st.trials));
  st.rms_sigma_rad = std::sqrt(sum_sigma / std::max(1, st.trials));
  std::printf(
      "[ MC       ] residual-scaled sigma, true/guessed noise beta %.1f alpha %.1f: %d trials, "
      "NEES %.3f, RMSE %.3f\" / RMS sigma %.3f\" = %.3f\n",
      true_over_guess_beta, true_over_guess_alpha, st.trials, st.nees, st.rmse_rad * kRadToArcsec,
      st.rms_sigma_rad * kRadToArcsec, st.rmse_rad / st.rms_sigma_rad);
  return st;
}

TEST(Noise, ResidualScaledSigmaMatchesTheRealErrorWhenTheGuessIsHalfOrTwiceTheNoise) {
  // 500 trials: the NEES of a right sigma is 1 +- 0.063 (sqrt(2 / 500)), so [0.8, 1.25] is more
  // than 3 of its sigmas from 1 on either side and a sigma 12 % off fails.
  for (const auto& [kb, ka, seed] : {std::tuple{0.5, 0.5, 501u}, std::tuple{2.0, 2.0, 502u},
                                     std::tuple{0.5, 2.0, 503u}, std::tuple{2.0, 0.5, 504u}}) {
    const NeesStats st = RunResidualScaled(kb, ka, 500, seed);
    EXPECT_EQ(st.trials, 500);
    EXPECT_GE(st.nees, 0.8) << "true/guess " << kb << "," << ka << " seed " << seed;
    EXPECT_LE(st.nees, 1.25) << "true/guess " << kb << "," << ka << " seed " << seed;
  }
}

TEST(Noise, ChannelEstimatorUsesTheResidualsWhenASampleHasNoSigmaOfItsOwn) {
  std::mt19937_64 rng(77);
  TrackSpec spec;
  spec.n_samples = 200;
  const std::vector<Sample> track = MakeTrack(spec, rng);
  std::vector<Sample> scratch;
  const auto run = [&](const ChannelConfig& config, bool drop_sigmas) {
    ChannelEstimator ch(config);
    for (Sample s : track) {
      if (drop_sigmas) s.sigma_beta_rad = s.sigma_alpha_rad = 0.0;
      EXPECT_TRUE(ch.Add(s).ok());
    }
    return ch.Estimate(scratch);
  };
  ChannelConfig config;
  config.window_samples = 256;
  EXPECT_EQ(run(config, false).sigma_source, SigmaSource::kDeclared);
  const BiasEstimate unknown = run(config, true);
  EXPECT_EQ(unknown.sigma_source, SigmaSource::kResiduals);
  EXPECT_FALSE(unknown.chi2_test_applied);
  config.sigma_source = SigmaSource::kDeclared;
  EXPECT_EQ(run(config, true).sigma_source, SigmaSource::kDeclared);
  config.sigma_source = SigmaSource::kResiduals;
  EXPECT_EQ(run(config, false).sigma_source, SigmaSource::kResiduals);
  // A window that slid past its last sigma-less sample is declared again.
  ChannelConfig small;
  small.window_samples = 50;
  ChannelEstimator ch(small);
  for (std::size_t i = 0; i < track.size(); ++i) {
    Sample s = track[i];
    if (i < 100) s.sigma_beta_rad = 0.0;
    ASSERT_TRUE(ch.Add(s).ok());
    if (i == 120) {
      EXPECT_EQ(ch.Estimate(scratch).sigma_source, SigmaSource::kResiduals);
    }
  }
  EXPECT_EQ(ch.Estimate(scratch).sigma_source, SigmaSource::kDeclared);
}

}  // namespace
}  // namespace goniobias::core
