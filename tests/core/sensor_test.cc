// Sensors: the channel -> sensor rule, and the sensor estimate that combines the passes of all a
// sensor's channels (local-level Kalman filter, consistency test, disagreeing passes, steps).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "goniobias/core/fit.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/sensor_id.h"
#include "goniobias/core/synthetic.h"
#include "test_units.h"

namespace goniobias::core {
namespace {

using test_units::kHourNs;
using test_units::kSecondNs;

TEST(SensorId, DefaultIsThePrefixBeforeTheFirstSlash) {
  EXPECT_EQ(DefaultSensorId("THEO-2/FLIGHT-17"), "THEO-2");
  EXPECT_EQ(DefaultSensorId("THEO-2/FLIGHT-17/LEG-2"), "THEO-2");
  EXPECT_EQ(DefaultSensorId("RADAR-1"), "RADAR-1");
  EXPECT_EQ(DefaultSensorId("/X"), "");
  static_assert(DefaultSensorId("A/B") == "A");
}

TEST(SensorId, AnExplicitMapWinsOverTheRule) {
  const SensorMap map = {{"THEO-2/FLIGHT-17", "THEO-9"}, {"cam_east", "MOUNT-1"}};
  EXPECT_EQ(SensorIdOf("THEO-2/FLIGHT-17", map), "THEO-9");
  EXPECT_EQ(SensorIdOf("cam_east", map), "MOUNT-1");
  EXPECT_EQ(SensorIdOf("THEO-2/FLIGHT-18", map), "THEO-2");
  EXPECT_EQ(SensorIdOf("cam_west", map), "cam_west");
}

// Pass k of a sensor: its own plane (inclination, node, arc, noise vary with k), 4-6 min at 1 Hz,
// three hours after pass k - 1.
TrackSpec PassSpec(int k, double s_beta_rad, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> incl_deg(25.0, 65.0), node_deg(-90.0, 90.0),
      minutes(4.0, 6.0), noise_arcsec(3.0, 5.0);
  TrackSpec spec;
  spec.inclination_rad = incl_deg(rng) * kDegToRad;
  spec.node_rad = node_deg(rng) * kDegToRad;
  spec.phase_start_rad = -15.0 * kDegToRad;
  const double duration_s = 60.0 * minutes(rng);
  spec.n_samples = static_cast<int>(duration_s) + 1;
  spec.arc_rad = duration_s * 0.25 * kDegToRad;
  spec.s_beta_rad = s_beta_rad;
  spec.sigma_beta_rad = spec.sigma_alpha_rad = noise_arcsec(rng) * kArcsecToRad;
  spec.t0_ns = 3 * k * kHourNs;
  return spec;
}

double Crlb(const TrackSpec& spec) {
  PassGeometry g;
  g.inclination_rad = spec.inclination_rad;
  g.node_rad = spec.node_rad;
  g.phase_start_rad = spec.phase_start_rad;
  g.arc_rad = spec.arc_rad;
  g.n_samples = spec.n_samples;
  g.sigma_beta_rad = spec.sigma_beta_rad;
  g.sigma_alpha_rad = spec.sigma_alpha_rad;
  return CrlbSigmaSBetaRad(g);
}

// Estimates one pass through the pass pipeline (the same as the service and the CLI).
PassEstimate EstimateOnePass(const TrackSpec& spec, std::mt19937_64& rng) {
  const std::vector<PassEstimate> p = EstimatePasses(MakeTrack(spec, rng));
  EXPECT_EQ(p.size(), 1u);
  return p.front();
}

TEST(SensorEstimate, ConstantBiasMonteCarloIsAtTheJointCrlbWithHonestSigma) {
  // Three sensors x 8 passes of different geometry, q = 0.
  const double biases_rad[3] = {-75.0 * kArcsecToRad, 20.0 * kArcsecToRad, 140.0 * kArcsecToRad};
  constexpr int kTrials = 150;
  constexpr int kPasses = 8;
  std::mt19937_64 rng(11);
  double sum_sq_err = 0.0, sum_crlb_var = 0.0, sum_nees = 0.0;
  int n = 0, not_ok = 0;
  for (int t = 0; t < kTrials; ++t) {
    for (double bias : biases_rad) {
      SensorCombiner sut;
      double info = 0.0;
      for (int k = 0; k < kPasses; ++k) {
        const TrackSpec spec = PassSpec(k, bias, rng);
        const double c = Crlb(spec);
        info += 1.0 / (c * c);
        sut.Add(EstimateOnePass(spec, rng), k);
      }
      const SensorEstimate e = sut.Estimate();
      ASSERT_TRUE(std::isfinite(e.s_beta_rad)) << ToString(e.status);
      not_ok += e.status != SensorStatus::kOk;
      const double err = e.s_beta_rad - bias;
      sum_sq_err += err * err;
      sum_crlb_var += 1.0 / info;
      sum_nees += err * err / (e.sigma_s_beta_rad * e.sigma_s_beta_rad);
      ++n;
    }
  }
  const double rmse_over_crlb = std::sqrt(sum_sq_err / sum_crlb_var);
  const double nees = sum_nees / n;
  std::printf(
      "[ SENSOR   ] q = 0, %d sensors x %d passes: RMSE / CRLB(all passes) = %.3f, NEES "
      "= %.3f, %d of %d not ok\n",
      3, kPasses, rmse_over_crlb, nees, not_ok, n);
  EXPECT_LE(rmse_over_crlb, 1.2);
  EXPECT_GE(nees, 0.8);
  EXPECT_LE(nees, 1.25);
  EXPECT_LE(not_ok, n / 20);  // false alarms of the two tests (1e-3 per pass, 1e-3 per sensor)
}

TEST(SensorEstimate, ConstantBiasIsTheInverseVarianceMean) {
  SensorCombiner sut;
  const double z[3] = {1e-4, 1.2e-4, 0.9e-4}, s[3] = {1e-5, 2e-5, 1.5e-5};
  double w = 0.0, wz = 0.0;
  for (int k = 0; k < 3; ++k) {
    sut.Add(PassObservation{k, k * kHourNs, k * kHourNs + 300 * kSecondNs, z[k], s[k]});
    w += 1.0 / (s[k] * s[k]);
    wz += z[k] / (s[k] * s[k]);
  }
  const SensorEstimate e = sut.Estimate();
  EXPECT_NEAR(e.s_beta_rad, wz / w, 1e-15);
  EXPECT_NEAR(e.sigma_s_beta_rad, 1.0 / std::sqrt(w), 1e-15);
  EXPECT_EQ(e.passes_used, 3);
  EXPECT_EQ(e.consistency_dof, 2);
}

TEST(SensorEstimate, OnePassOfAnotherBiasIsNamedAndTheSensorInconsistent) {
  const double bias = -75.0 * kArcsecToRad;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(seed);
    SensorCombiner sut;
    double info = 0.0;
    constexpr int kOdd = 4;
    for (int k = 0; k < 9; ++k) {
      const TrackSpec spec = PassSpec(k, k == kOdd ? bias + 60.0 * kArcsecToRad : bias, rng);
      if (k != kOdd) info += 1.0 / (Crlb(spec) * Crlb(spec));
      sut.Add(EstimateOnePass(spec, rng), k);
    }
    const SensorEstimate e = sut.Estimate();
    EXPECT_EQ(e.status, SensorStatus::kInconsistent) << "seed " << seed;
    ASSERT_EQ(e.disagreeing_pass_ids.size(), 1u) << "seed " << seed;
    EXPECT_EQ(e.disagreeing_pass_ids[0], kOdd);
    EXPECT_EQ(e.passes_used, 8);
    EXPECT_GT(e.consistency_chi2, e.consistency_threshold);
    // Not averaged in, and the widened sigma still covers the (clean) estimate.
    EXPECT_LT(std::abs(e.s_beta_rad - bias), 4.0 / std::sqrt(info)) << "seed " << seed;
    EXPECT_GT(e.sigma_s_beta_rad, e.filter_sigma_s_beta_rad);
  }
}

TEST(SensorEstimate, AStepBetweenDaysIsFoundWithinTwoPassesAndTheEstimateRestarts) {
  const double before = -75.0 * kArcsecToRad, after = -20.0 * kArcsecToRad;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(100 + seed);
    SensorCombiner sut;
    constexpr int kStep = 6;  // passes 0..5 before (two days), 6.. after
    std::int64_t step_t_ns = 0;
    for (int k = 0; k < kStep + 2; ++k) {
      const TrackSpec spec = PassSpec(k, k < kStep ? before : after, rng);
      if (k == kStep) step_t_ns = spec.t0_ns;
      sut.Add(EstimateOnePass(spec, rng), k);
    }
    const SensorEstimate e = sut.Estimate();  // two passes after the step
    EXPECT_EQ(e.status, SensorStatus::kStepDetected) << "seed " << seed << " " << e.reason;
    EXPECT_EQ(e.steps_detected, 1);
    EXPECT_EQ(e.step_t_ns, step_t_ns);
    EXPECT_EQ(e.passes_used, 2);
    EXPECT_LT(std::abs(e.s_beta_rad - after), 4.0 * e.sigma_s_beta_rad) << "seed " << seed;
  }
}

TEST(SensorEstimate, ADriftingBiasIsFollowedWithHonestSigma) {
  // Truth: a random walk of q = (10 arcsec)^2 per day; passes every 3 h for 4 days, each with a
  // 2-4 arcsec sigma (pass estimates drawn from their sigma: this tests the filter, the pass
  // estimates' honesty is tested above).
  const double q = std::pow(10.0 * kArcsecToRad, 2) / 86400.0;
  SensorCombinerConfig cfg;
  cfg.process_noise_rad2_per_s = q;
  std::mt19937_64 rng(21);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> sigma_arcsec(2.0, 4.0);
  constexpr int kTrials = 2000;
  double sum_nees = 0.0, sum_nees_const = 0.0, sum_sq = 0.0, sum_var = 0.0;
  for (int t = 0; t < kTrials; ++t) {
    SensorCombiner sut(cfg), constant;
    double truth = 0.0;
    for (int k = 0; k < 32; ++k) {
      if (k > 0) truth += std::sqrt(q * 3 * 3600.0) * unit(rng);
      const double s = sigma_arcsec(rng) * kArcsecToRad;
      const PassObservation obs{k, 3 * k * kHourNs - 150 * kSecondNs,
                                3 * k * kHourNs + 150 * kSecondNs, truth + s * unit(rng), s};
      sut.Add(obs);
      constant.Add(obs);
    }
    const SensorEstimate e = sut.Estimate(), c = constant.Estimate();
    const double err = e.s_beta_rad - truth;
    sum_nees += err * err / (e.sigma_s_beta_rad * e.sigma_s_beta_rad);
    sum_nees_const += std::pow((c.s_beta_rad - truth) / c.filter_sigma_s_beta_rad, 2);
    sum_sq += err * err;
    sum_var += e.filter_sigma_s_beta_rad * e.filter_sigma_s_beta_rad;
  }
  const double nees = sum_nees / kTrials;
  std::printf(
      "[ SENSOR   ] drift q = (10 arcsec)^2/day: NEES %.3f (q = 0 model: %.2f), RMSE "
      "%.2f arcsec, filter sigma %.2f arcsec\n",
      nees, sum_nees_const / kTrials, std::sqrt(sum_sq / kTrials) * kRadToArcsec,
      std::sqrt(sum_var / kTrials) * kRadToArcsec);
  EXPECT_GE(nees, 0.8);
  EXPECT_LE(nees, 1.25);
  // The constant model is overconfident on the same data (what the process noise is for).
  EXPECT_GT(sum_nees_const / kTrials, 2.0);
}

TEST(SensorEstimate, NoOkPassGivesNoPasses) {
  SensorCombiner sut;
  PassEstimate p;
  p.estimate.status = EstimateStatus::kFitDiverged;
  sut.Add(p, 0);
  const SensorEstimate e = sut.Estimate();
  EXPECT_EQ(e.status, SensorStatus::kNoPasses);
  EXPECT_EQ(e.passes_seen, 1);
  EXPECT_EQ(e.passes_used, 0);
  EXPECT_TRUE(std::isnan(e.s_beta_rad));
}

}  // namespace
}  // namespace goniobias::core
