// The pointing model (pointing_model.h, docs/method.md §10): its map and its inverse, the
// kernel's exact derivatives, exact recovery on noise-free passes, rotations left unseen, the
// observability rule, the selection test, and a Monte Carlo of the five-term fit against its
// Cramer-Rao bound. Fixed seeds throughout.
#include "goniobias/core/pointing_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <span>
#include <vector>

#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/synthetic_leg.h"
#include "internal/fit.h"
#include "internal/pointing_kernel.h"
#include "internal/sampson_kernel.h"

namespace goniobias::core {
namespace {

constexpr double kAs = kArcsecToRad;

PointingTerms FiveTerms() {
  PointingTerms t;
  t[PointingTerm::kSBeta] = 60.0 * kAs;
  t[PointingTerm::kRefraction] = 20.0 * kAs;
  t[PointingTerm::kFlexure] = -40.0 * kAs;
  t[PointingTerm::kCollimation] = 30.0 * kAs;
  t[PointingTerm::kAxisSkew] = -25.0 * kAs;
  return t;
}

// Straight legs of varied geometry, as a station sees them (RandomStationLeg), at `rate_hz`.
std::vector<StraightLegSpec> StationLegs(int n, std::uint64_t seed, double rate_hz = 10.0) {
  std::mt19937_64 rng(seed);
  std::vector<StraightLegSpec> legs;
  for (int i = 0; i < n; ++i) {
    StraightLegSpec s = RandomStationLeg(rng);
    s.dt_ns = static_cast<std::int64_t>(1e9 / rate_hz);
    s.t0_ns = static_cast<std::int64_t>(i) * 3'600'000'000'000LL;
    legs.push_back(s);
  }
  return legs;
}

std::vector<std::vector<Sample>> Measure(std::vector<StraightLegSpec> legs, const PointingTerms& t,
                                         bool noise, std::mt19937_64& rng) {
  std::vector<std::vector<Sample>> out;
  for (StraightLegSpec& s : legs) {
    s.pointing = t;
    s.add_noise = noise;
    out.push_back(MakeStraightLeg(s, rng));
  }
  return out;
}

PointingFit Fit(const std::vector<std::vector<Sample>>& passes, const PointingFitConfig& config) {
  std::vector<std::span<const Sample>> spans(passes.begin(), passes.end());
  return FitPointingModel(spans, config);
}

TEST(PointingModel, ApplyIsTheInverseOfCorrectUpToTheZenith) {
  const PointingTerms t = FiveTerms();
  for (const double el_deg : {0.1, 0.3, 2.0, 10.0, 45.0, 80.0, 88.0, 89.5}) {
    for (const double az_deg : {-170.0, 0.0, 33.0, 179.9}) {
      const double el = el_deg * kDegToRad, az = az_deg * kDegToRad;
      const PointingDirection m = ApplyPointing(t, el, az);
      const PointingDirection c = CorrectPointing(t, m.beta_rad, m.alpha_rad);
      EXPECT_NEAR(c.beta_rad, el, 1e-13) << el_deg << " " << az_deg;
      EXPECT_NEAR(NormalizeAlphaRad(c.alpha_rad - az) * std::cos(el), 0.0, 1e-13);
      // The classical angle form to first order: elevation S + R cot + F cos, azimuth
      // (C + N sin) / cos.
      const double d_el = t[PointingTerm::kSBeta] + t[PointingTerm::kRefraction] / std::tan(el) +
                          t[PointingTerm::kFlexure] * std::cos(el);
      // (Not exactly: the terms are taken at the measured elevation, the classical form at the
      // true one; the difference is of second order, largest near the horizon.)
      if (el_deg < 10.0 || el_deg > 80.0) continue;
      EXPECT_NEAR(m.beta_rad - el, d_el, 1e-3 * kAs + 1e-2 * std::abs(d_el));
      {
        const double d_az =
            (t[PointingTerm::kCollimation] + t[PointingTerm::kAxisSkew] * std::sin(el)) /
            std::cos(el);
        EXPECT_NEAR(NormalizeAlphaRad(m.alpha_rad - az), d_az, 1e-3 * kAs + 1e-2 * std::abs(d_az));
      }
    }
  }
}

TEST(PointingModel, KernelDerivativesMatchCentralDifferences) {
  Sample s{0, 0.7, 1.1, 4.0 * kAs, 6.0 * kAs};
  const internal::Row w = internal::MakeRow(s, 0.0);
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  Eigen::Vector3d d1, d2;
  internal::TangentBasis(n, &d1, &d2);
  const PointingOffsets o{300.0 * kAs, -200.0 * kAs};
  const auto r = [&](PointingOffsets oo, double c1, double c2) {
    return internal::EvaluatePointingRow(w, oo, (n + c1 * d1 + c2 * d2).normalized(), d1, d2).r;
  };
  const internal::PointingResidual at = internal::EvaluatePointingRow(w, o, n, d1, d2);
  const double h = 1e-7;
  EXPECT_NEAR(at.dr_delev,
              (r({o.elevation_rad + h, o.cross_elevation_rad}, 0, 0) -
               r({o.elevation_rad - h, o.cross_elevation_rad}, 0, 0)) /
                  (2 * h),
              1e-5 * std::abs(at.dr_delev));
  EXPECT_NEAR(at.dr_dcross,
              (r({o.elevation_rad, o.cross_elevation_rad + h}, 0, 0) -
               r({o.elevation_rad, o.cross_elevation_rad - h}, 0, 0)) /
                  (2 * h),
              1e-5 * std::abs(at.dr_dcross));
  EXPECT_NEAR(at.dr_dc[0], (r(o, h, 0) - r(o, -h, 0)) / (2 * h), 1e-5 * std::abs(at.dr_dc[0]));
  EXPECT_NEAR(at.dr_dc[1], (r(o, 0, h) - r(o, 0, -h)) / (2 * h), 1e-5 * std::abs(at.dr_dc[1]));
}

TEST(PointingModel, WithTheElevationOffsetAloneTheKernelIsThePlanarFitsOwn) {
  const Sample s{0, 0.4, -2.0, 3.0 * kAs, 5.0 * kAs};
  const Eigen::Vector3d n = Eigen::Vector3d(-0.2, 0.6, 0.7).normalized();
  Eigen::Vector3d d1, d2;
  internal::TangentBasis(n, &d1, &d2);
  const double sb = 90.0 * kAs;
  const internal::SampsonResidual planar = internal::EvaluateSampsonResidual(s, sb, n);
  const internal::PointingResidual ours =
      internal::EvaluatePointingRow(internal::MakeRow(s, 0.0), {sb, 0.0}, n, d1, d2);
  EXPECT_EQ(ours.r, planar.r);
  EXPECT_EQ(ours.dr_delev, planar.gradient[0]);
  EXPECT_EQ(ours.dr_dc[0], planar.gradient[1]);
  EXPECT_EQ(ours.dr_dc[1], planar.gradient[2]);
}

TEST(PointingModel, RecoversAllFiveTermsExactlyFromNoiseFreePasses) {
  std::mt19937_64 rng(1);
  const PointingTerms truth = FiveTerms();
  const auto passes = Measure(StationLegs(12, 11, 1.0), truth, false, rng);
  PointingFitConfig config;
  config.terms = PointingTermSet::All();
  const PointingFit fit = Fit(passes, config);
  ASSERT_EQ(fit.status, PointingFitStatus::kOk) << fit.reason;
  for (int t = 0; t < kPointingTermCount; ++t) {
    EXPECT_EQ(fit.term[t].state, TermState::kEstimated) << ToString(PointingTerm(t));
    EXPECT_NEAR(fit.terms.rad[t], truth.rad[t], 1e-6 * kAs) << ToString(PointingTerm(t));
  }
  EXPECT_LT(fit.chi2, 1e-9);
  EXPECT_EQ(fit.passes_used, 12);
  EXPECT_EQ(fit.estimated_order.size(), 5u);
  EXPECT_EQ(fit.covariance_rad2.size(), 25u);
}

// A leg that descends to the horizon: there R cot(beta) is steep and the noise of beta_hat
// reaches the corrected direction amplified (9x at 0.2 deg for R = 20"), which the Sampson weight
// does not carry. Without the elevation floor one such leg made a 61-pass fit a misfit (chi2/dof
// 155); with it the low samples are left out, counted, and the fit is ok and within its sigmas.
TEST(PointingModel, SamplesLowOnTheHorizonAreLeftOutWhenRefractionIsModelled) {
  std::mt19937_64 rng(6);
  std::vector<StraightLegSpec> legs = StationLegs(12, 16, 2.0);
  StraightLegSpec low;
  // Descending to the horizon: the last samples are a few arcseconds above it.
  low.start_enu_m = {-30'000.0, 2'000.0, 600.0};
  low.velocity_enu_mps = {200.0, 0.0, -2.5};
  low.duration_s = 300.0;
  low.sigma_beta_rad = low.sigma_alpha_rad = 5.0 * kAs;
  legs.push_back(low);
  const auto passes = Measure(legs, FiveTerms(), true, rng);
  double min_el = 1.0;
  for (const Sample& x : passes.back()) min_el = std::min(min_el, x.beta_rad);
  ASSERT_LT(min_el, 0.1 * kDegToRad);
  PointingFitConfig config;
  config.terms = PointingTermSet::All();
  const PointingFit fit = Fit(passes, config);
  ASSERT_EQ(fit.status, PointingFitStatus::kOk)
      << fit.reason << " chi2/dof " << fit.chi2 / static_cast<double>(fit.dof);
  EXPECT_GT(fit.samples_left_out, 0);
  for (int t = 0; t < kPointingTermCount; ++t)
    EXPECT_NEAR(fit.terms.rad[t], FiveTerms().rad[t], 4.0 * fit.term[t].sigma_rad);
  // The same fit with the floor at the horizon is what the fit did before it had one.
  config.min_refraction_elevation_rad = 0.0;
  EXPECT_EQ(Fit(passes, config).status, PointingFitStatus::kMisfit);
  // With s_beta alone no sample is left out: the default model is today's.
  EXPECT_EQ(Fit(passes, {}).samples_left_out, 0);
}

// A small rotation of the sensor frame (an azimuth zero with a tilt of the azimuth axis) maps
// every great circle onto a great circle: the passes cannot see it, so every distortion term
// comes back zero and the fit is exact.
TEST(PointingModel, ARotationOfTheSensorFrameIsInvisible) {
  std::mt19937_64 rng(2);
  auto passes = Measure(StationLegs(12, 12, 1.0), {}, false, rng);
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(200.0 * kAs, Eigen::Vector3d(0.2, -0.4, 0.9).normalized())
          .toRotationMatrix();
  for (auto& pass : passes) {
    for (Sample& s : pass) {
      const Eigen::Vector3d u(std::cos(s.beta_rad) * std::cos(s.alpha_rad),
                              std::cos(s.beta_rad) * std::sin(s.alpha_rad), std::sin(s.beta_rad));
      const Eigen::Vector3d v = rot * u;
      s.beta_rad = std::asin(v[2]);
      s.alpha_rad = std::atan2(v[1], v[0]);
    }
  }
  PointingFitConfig config;
  config.terms = PointingTermSet::All();
  const PointingFit fit = Fit(passes, config);
  ASSERT_EQ(fit.status, PointingFitStatus::kOk) << fit.reason;
  for (int t = 0; t < kPointingTermCount; ++t)
    EXPECT_NEAR(fit.terms.rad[t], 0.0, 1e-6 * kAs) << ToString(PointingTerm(t));
}

// One pass cannot separate five terms (bounds of hundreds of arcseconds): the fit holds what it
// cannot separate, names it, and still estimates what it can; it never reports a guess.
TEST(PointingModel, TermsOnePassCannotSeparateAreHeldAndNamed) {
  std::mt19937_64 rng(3);
  const auto passes = Measure(StationLegs(1, 13), FiveTerms(), true, rng);
  PointingFitConfig config;
  config.terms = PointingTermSet::All();
  const PointingFit fit = Fit(passes, config);
  int held = 0;
  for (int t = 0; t < kPointingTermCount; ++t) {
    const PointingTermResult& r = fit.term[t];
    if (r.state == TermState::kHeldUnobservable) {
      ++held;
      EXPECT_EQ(fit.terms.rad[t], 0.0);
      EXPECT_TRUE(std::isnan(r.sigma_rad));
    } else {
      ASSERT_EQ(r.state, TermState::kEstimated);
      EXPECT_LE(r.sigma_rad, config.max_sigma_rad);
      EXPECT_LE(r.variance_inflation, config.max_variance_inflation);
    }
  }
  EXPECT_GE(held, 1);
  EXPECT_EQ(fit.estimated_order.size(), static_cast<std::size_t>(kPointingTermCount - held));
}

// With S_beta alone the pointing fit over passes is the sensor's estimate of today: the
// inverse-variance mean of the passes' own estimates, to a small part of its sigma.
TEST(PointingModel, TheDefaultModelGivesTheSensorCombinersAnswer) {
  std::mt19937_64 rng(4);
  PointingTerms truth;
  truth[PointingTerm::kSBeta] = -75.0 * kAs;
  const auto passes = Measure(StationLegs(12, 14, 2.0), truth, true, rng);
  const PointingFit fit = Fit(passes, {});
  ASSERT_EQ(fit.status, PointingFitStatus::kOk) << fit.reason;
  SensorCombiner combiner;
  int id = 0;
  for (const auto& pass : passes) {
    PassConfig pc;
    pc.split_manoeuvres = false;
    pc.max_pass_bins = 1 << 14;
    for (const PassEstimate& p : EstimatePasses(pass, pc)) {
      ASSERT_EQ(p.estimate.status, EstimateStatus::kOk);
      combiner.Add(p, id++);
    }
  }
  const SensorEstimate sensor = combiner.Estimate();
  ASSERT_EQ(sensor.status, SensorStatus::kOk);
  const PointingTermResult& s = fit.term[0];
  EXPECT_NEAR(s.value_rad, sensor.s_beta_rad, 0.1 * sensor.sigma_s_beta_rad);
  EXPECT_NEAR(s.sigma_rad / sensor.sigma_s_beta_rad, 1.0, 0.05);
  EXPECT_EQ(fit.term[1].state, TermState::kNotModelled);
}

// A sensor with flexure, modelled with S_beta alone, is never silently ok: the residuals exceed
// the noise. Offered as a candidate, flexure is selected and estimated within its sigma.
TEST(PointingModel, FlexureLeftOutIsAMisfitAndTheSelectionTestAddsIt) {
  std::mt19937_64 rng(5);
  PointingTerms truth;
  truth[PointingTerm::kSBeta] = 30.0 * kAs;
  truth[PointingTerm::kFlexure] = 40.0 * kAs;
  const auto passes = Measure(StationLegs(12, 15, 2.0), truth, true, rng);
  const PointingFit alone = Fit(passes, {});
  EXPECT_EQ(alone.status, PointingFitStatus::kMisfit);
  EXPECT_GT(alone.chi2, alone.chi2_threshold);

  PointingFitConfig config;
  config.candidates = {PointingTerm::kRefraction, PointingTerm::kFlexure,
                       PointingTerm::kCollimation, PointingTerm::kAxisSkew};
  const PointingFit selected = Fit(passes, config);
  ASSERT_EQ(selected.status, PointingFitStatus::kOk) << selected.reason;
  const PointingTermResult& f = selected.term[static_cast<int>(PointingTerm::kFlexure)];
  ASSERT_EQ(f.state, TermState::kEstimated);
  EXPECT_NEAR(f.value_rad, truth[PointingTerm::kFlexure], 4.0 * f.sigma_rad);
  EXPECT_TRUE(f.significant);
  EXPECT_GT(f.selection_chi2_drop, 100.0);
  const PointingTermResult& s = selected.term[0];
  EXPECT_NEAR(s.value_rad, truth[PointingTerm::kSBeta], 4.0 * s.sigma_rad);
  for (const PointingTerm t :
       {PointingTerm::kRefraction, PointingTerm::kCollimation, PointingTerm::kAxisSkew}) {
    EXPECT_EQ(selected.term[static_cast<int>(t)].state, TermState::kHeldNotSignificant)
        << ToString(t);
  }
}

// The five-term model over twelve passes: per term, the RMSE over trials against the bound the
// fit reports (its covariance at the solution), and the normalised estimation error squared.
TEST(PointingModel, MonteCarloFiveTermsReachTheBound) {
  // 500 trials: the RMSE ratio's own scatter is then about 0.03 (at 600 trials: 1.00-1.02 per
  // term, NEES 1.02).
  constexpr int kTrials = 500;
  const std::vector<StraightLegSpec> legs = StationLegs(12, 21, 2.0);
  const PointingTerms truth = FiveTerms();
  PointingFitConfig config;
  config.terms = PointingTermSet::All();
  std::mt19937_64 rng(22);
  std::array<double, kPointingTermCount> se{}, crlb{};
  double nees = 0.0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto passes = Measure(legs, truth, true, rng);
    const PointingFit fit = Fit(passes, config);
    ASSERT_EQ(fit.status, PointingFitStatus::kOk) << trial << " " << fit.reason;
    ASSERT_EQ(fit.estimated_order.size(), 5u);
    Eigen::Matrix<double, 5, 5> cov;
    Eigen::Matrix<double, 5, 1> e;
    for (int i = 0; i < 5; ++i) {
      e[i] = fit.terms.rad[i] - truth.rad[i];
      se[i] += e[i] * e[i];
      crlb[i] += fit.covariance_rad2[i * 5 + i];
      for (int j = 0; j < 5; ++j) cov(i, j) = fit.covariance_rad2[i * 5 + j];
    }
    nees += e.dot(cov.ldlt().solve(e)) / 5.0;
  }
  for (int i = 0; i < kPointingTermCount; ++i) {
    const double ratio = std::sqrt(se[i] / crlb[i]);
    EXPECT_LE(ratio, 1.1) << ToString(PointingTerm(i));
    EXPECT_GE(ratio, 0.85) << ToString(PointingTerm(i));
    RecordProperty(std::string(ToString(PointingTerm(i))) + "_rmse_over_crlb",
                   std::to_string(ratio));
  }
  nees /= kTrials;
  EXPECT_GE(nees, 0.8);
  EXPECT_LE(nees, 1.25);
}

}  // namespace
}  // namespace goniobias::core
