#include "goniobias/core/fit.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <span>
#include <vector>

#include "goniobias/core/synthetic.h"
#include "goniobias/core/window.h"
#include "internal/fit.h"

namespace goniobias::core {
namespace {

using internal::EvaluateSampsonResidual;
using internal::SampsonResidual;
using internal::TangentBasis;

TEST(SampsonResidual, AnalyticGradientMatchesCentralDifferences) {
  const unsigned seed = 11;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  constexpr double kStep = 1e-6;
  constexpr double kGradRelTol = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d n =
        PlaneNormalFromAngles((5.0 + 160.0 * u(rng)) * kDegToRad, 360.0 * u(rng) * kDegToRad);
    const Sample s{0, (u(rng) - 0.5) * 2.4, (u(rng) - 0.5) * 6.2,
                   (1.0 + 30.0 * u(rng)) * kArcsecToRad, (1.0 + 30.0 * u(rng)) * kArcsecToRad};
    const double s_beta = (u(rng) - 0.5) * 0.1;
    const SampsonResidual sut = EvaluateSampsonResidual(s, s_beta, n);
    Eigen::Vector3d t1, t2;
    TangentBasis(n, &t1, &t2);
    const auto r_at = [&](double ds, double c1, double c2) {
      return EvaluateSampsonResidual(s, s_beta + ds, (n + c1 * t1 + c2 * t2).normalized()).r;
    };
    const Eigen::Vector3d numeric((r_at(kStep, 0, 0) - r_at(-kStep, 0, 0)) / (2 * kStep),
                                  (r_at(0, kStep, 0) - r_at(0, -kStep, 0)) / (2 * kStep),
                                  (r_at(0, 0, kStep) - r_at(0, 0, -kStep)) / (2 * kStep));
    EXPECT_LT((numeric - sut.gradient).norm(), kGradRelTol * sut.gradient.norm())
        << "seed " << seed << " trial " << trial << "\nanalytic " << sut.gradient.transpose()
        << "\nnumeric  " << numeric.transpose();
  }
}

TEST(FitPlane, RecoversBiasAndPlaneExactlyWithoutNoise) {
  const unsigned seed = 5;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FitWorkspace ws;
  for (int trial = 0; trial < 100; ++trial) {
    TrackSpec spec;
    spec.inclination_rad = (5.0 + 75.0 * u(rng)) * kDegToRad;
    spec.node_rad = 360.0 * u(rng) * kDegToRad;
    spec.phase_start_rad = 360.0 * u(rng) * kDegToRad;
    spec.arc_rad = (30.0 + 120.0 * u(rng)) * kDegToRad;
    spec.n_samples = 20 + static_cast<int>(300 * u(rng));
    spec.s_beta_rad = (u(rng) - 0.5) * 2.0 * kDegToRad;
    spec.s_alpha_rad = 0.0;
    spec.add_noise = false;
    const auto samples = MakeTrack(spec, rng);
    // Start 0.2 deg off in S and in the plane.
    const Eigen::Vector3d start = PlaneNormalFromAngles(spec.inclination_rad + 0.2 * kDegToRad,
                                                        spec.node_rad - 0.2 * kDegToRad);
    FitOptions opts;
    opts.min_chi2_decrement = 1e-18;  // iterate to rounding: exactness, not statistics
    opts.max_iterations = 100;
    auto sut = FitPlane(samples, spec.s_beta_rad + 0.2 * kDegToRad, start, opts, ws);
    ASSERT_TRUE(sut.ok()) << "seed " << seed << " trial " << trial << " "
                          << ToString(sut.error().code);
    EXPECT_NEAR(sut->s_beta_rad, spec.s_beta_rad, 1e-11) << "seed " << seed << " trial " << trial;
    EXPECT_NEAR(sut->inclination_rad, spec.inclination_rad, 1e-10) << "trial " << trial;
    EXPECT_NEAR(std::remainder(sut->node_rad - spec.node_rad, 2 * kPi), 0.0, 1e-10)
        << "trial " << trial;
    EXPECT_LT(sut->chi2, 1e-12);
    EXPECT_NEAR(sut->arc_rad, spec.arc_rad, 1e-9);
    EXPECT_EQ(sut->n_outliers, 0);
  }
}

// Refits copy the window's trigonometry (FitWorkspace::Prepare with rows, FitPlaneWithTrig): for
// other sigmas and for a sub-window of the rows they were made for, the rows and the fit must be
// the same bits as a fresh Prepare gives, or the live and offline paths could drift apart.
TEST(FitPlane, ReusedTrigonometryGivesTheSameBitsAsAFreshPrepare) {
  const unsigned seed = 23;
  std::mt19937_64 rng(seed);
  TrackSpec spec;
  spec.inclination_rad = 55.0 * kDegToRad;
  spec.arc_rad = 80.0 * kDegToRad;
  spec.n_samples = 400;
  spec.s_beta_rad = 120.0 * kArcsecToRad;
  const std::vector<Sample> samples = MakeTrack(spec, rng);
  FitWorkspace trig;
  trig.Prepare(samples);
  std::vector<Sample> rescaled = samples;
  for (Sample& x : rescaled) {
    x.sigma_beta_rad *= 1.7;
    x.sigma_alpha_rad *= 0.6;
  }
  const std::span<const Sample> sub = std::span<const Sample>(rescaled).subspan(100, 200);
  const std::span<const FitWorkspace::Row> sub_trig =
      std::span<const FitWorkspace::Row>(trig.rows).subspan(100, 200);
  FitWorkspace fresh, reused;
  fresh.Prepare(sub);
  reused.Prepare(sub, sub_trig);
  ASSERT_EQ(fresh.rows.size(), reused.rows.size());
  for (std::size_t i = 0; i < sub.size(); ++i) {
    EXPECT_EQ(std::memcmp(&fresh.rows[i], &reused.rows[i], sizeof(FitWorkspace::Row)), 0)
        << "row " << i;
  }
  const Eigen::Vector3d start = AlgebraicPlaneNormal(sub, 0.0);
  const FitOptions opts;
  auto a = FitPlane(sub, 0.0, start, opts, fresh);
  auto b = internal::FitPlaneWithTrig(sub, sub_trig, 0.0, start, opts, reused);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->s_beta_rad, b->s_beta_rad);
  EXPECT_EQ(a->sigma_s_beta_rad, b->sigma_s_beta_rad);
  EXPECT_EQ(a->chi2, b->chi2);
  EXPECT_EQ(a->iterations, b->iterations);
  // The algebraic start from rows agrees with the one from angles to rounding.
  EXPECT_LT((internal::AlgebraicPlaneNormalOfRows(sub_trig, 1e-3) - AlgebraicPlaneNormal(sub, 1e-3))
                .norm(),
            1e-12);
}

// The exact Fisher information of the full Gaussian model, independent of the Sampson form:
// parameters (S, theta, mu) and one nuisance phase phi_n per sample; beta_n = beta(theta, mu,
// phi_n) + S, alpha_n = alpha(theta, mu, phi_n) (S_alpha is absorbed by mu). Numeric derivatives
// of PlaneDirection; each phi_n is eliminated by its Schur complement.
double FullModelCrlbRad(const PassGeometry& g) {
  constexpr double kH = 1e-6;
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  for (int i = 0; i < g.n_samples; ++i) {
    const double phi = g.phase_start_rad + g.arc_rad * i / (g.n_samples - 1);
    const auto diff = [&](double dth, double dmu, double dphi) {
      const Direction p = PlaneDirection(g.inclination_rad + dth, g.node_rad + dmu, phi + dphi);
      const Direction m = PlaneDirection(g.inclination_rad - dth, g.node_rad - dmu, phi - dphi);
      return Eigen::Vector2d((p.beta_rad - m.beta_rad) / (2 * kH),
                             std::remainder(p.alpha_rad - m.alpha_rad, 2 * kPi) / (2 * kH));
    };
    Eigen::Matrix<double, 2, 3> a;
    a.col(0) = Eigen::Vector2d(1.0, 0.0);
    a.col(1) = diff(kH, 0, 0);
    a.col(2) = diff(0, kH, 0);
    const Eigen::Vector2d b = diff(0, 0, kH);
    const Eigen::Matrix2d w = Eigen::Vector2d(1.0 / (g.sigma_beta_rad * g.sigma_beta_rad),
                                              1.0 / (g.sigma_alpha_rad * g.sigma_alpha_rad))
                                  .asDiagonal();
    const Eigen::Matrix2d p = w - (w * b) * (b.transpose() * w) / b.dot(w * b);
    info += a.transpose() * p * a;
  }
  return std::sqrt(info.inverse()(0, 0));
}

TEST(Crlb, EqualsTheFullModelBoundWithNuisancePhases) {
  struct Cell {
    double theta_deg, arc_deg, sigma_b_arcsec, sigma_a_arcsec;
    int n;
  };
  for (const Cell c :
       {Cell{30, 60, 10, 10, 201}, Cell{30, 20, 10, 10, 201}, Cell{60, 90, 10, 10, 201},
        Cell{10, 120, 10, 10, 201}, Cell{45, 40, 60, 60, 201}, Cell{20, 50, 5, 40, 80},
        Cell{70, 100, 30, 3, 300}}) {
    PassGeometry g;
    g.inclination_rad = c.theta_deg * kDegToRad;
    g.node_rad = 20.0 * kDegToRad;
    g.phase_start_rad = 15.0 * kDegToRad;
    g.arc_rad = c.arc_deg * kDegToRad;
    g.n_samples = c.n;
    g.sigma_beta_rad = c.sigma_b_arcsec * kArcsecToRad;
    g.sigma_alpha_rad = c.sigma_a_arcsec * kArcsecToRad;
    const double sut = CrlbSigmaSBetaRad(g);
    const double full = FullModelCrlbRad(g);
    std::printf(
        "[ CRLB     ] theta=%g arc=%g N=%d sigma_b=%g\" sigma_a=%g\": Sampson %.4f\", full "
        "model %.4f\"\n",
        c.theta_deg, c.arc_deg, c.n, c.sigma_b_arcsec, c.sigma_a_arcsec, sut * kRadToArcsec,
        full * kRadToArcsec);
    EXPECT_NEAR(sut / full, 1.0, 1e-4) << "theta " << c.theta_deg << " arc " << c.arc_deg;
  }
}

TEST(Crlb, ScalesLinearlyWithNoiseAndIgnoresTheNode) {
  PassGeometry g;
  const double base = CrlbSigmaSBetaRad(g);
  g.sigma_beta_rad *= 3.0;
  g.sigma_alpha_rad *= 3.0;
  EXPECT_NEAR(CrlbSigmaSBetaRad(g) / base, 3.0, 1e-9);
  g.node_rad = 1.234;
  EXPECT_NEAR(CrlbSigmaSBetaRad(g) / base, 3.0, 1e-9);
}

TEST(Crlb, IsInfiniteForAPlaneThroughThePoleAxisAndNanForBadInput) {
  PassGeometry g;
  g.inclination_rad = 90.0 * kDegToRad;
  EXPECT_TRUE(std::isinf(CrlbSigmaSBetaRad(g)));
  g.inclination_rad = 30.0 * kDegToRad;
  g.n_samples = 3;
  EXPECT_TRUE(std::isnan(CrlbSigmaSBetaRad(g)));
}

TEST(Crlb, FromSamplesEqualsTheGeometryForm) {
  TrackSpec spec;
  spec.add_noise = false;
  spec.node_rad = 0.0;
  std::mt19937_64 rng(1);
  const auto samples = MakeTrack(spec, rng);
  PassGeometry g;
  const double sut =
      CrlbSigmaSBetaRad(samples, 0.0, PlaneNormalFromAngles(spec.inclination_rad, 0.0));
  EXPECT_NEAR(sut / CrlbSigmaSBetaRad(g), 1.0, 1e-9);
}

// Monte Carlo of the bare fit started from the triple estimate.
struct FitMc {
  double rmse_rad, crlb_rad, nees;
};
FitMc RunFitMonteCarlo(const TrackSpec& spec, int trials, unsigned seed) {
  std::mt19937_64 rng(seed);
  FitWorkspace ws;
  double e2 = 0.0, nees = 0.0;
  for (int t = 0; t < trials; ++t) {
    const auto samples = MakeTrack(spec, rng);
    auto tr = EstimateByTriples(samples);
    if (!tr.ok()) ADD_FAILURE() << "triples, seed " << seed << " trial " << t;
    if (!tr.ok()) continue;
    auto fit = FitPlane(samples, tr->s_beta_rad, AlgebraicPlaneNormal(samples, tr->s_beta_rad),
                        FitOptions{}, ws);
    if (!fit.ok()) ADD_FAILURE() << "fit, seed " << seed << " trial " << t;
    if (!fit.ok()) continue;
    const double e = fit->s_beta_rad - spec.s_beta_rad;
    e2 += e * e;
    nees += (e / fit->sigma_s_beta_rad) * (e / fit->sigma_s_beta_rad);
  }
  PassGeometry g{spec.inclination_rad, spec.node_rad,       spec.phase_start_rad, spec.arc_rad,
                 spec.n_samples,       spec.sigma_beta_rad, spec.sigma_alpha_rad};
  return {std::sqrt(e2 / trials), CrlbSigmaSBetaRad(g), nees / trials};
}

TEST(FitPlane, ReachesTheCramerRaoBoundWithHonestSigma) {
  // Tolerances: RMSE / sqrt(CRLB) <= 1.10, NEES in [0.8, 1.25]. 600 trials: the sampling
  // error of the RMSE ratio is ~3 %, of NEES ~6 %.
  struct Cell {
    double theta_deg, arc_deg, sigma_b_arcsec, sigma_a_arcsec;
    int n;
  };
  const unsigned seed = 2024;
  for (const Cell c : {Cell{30, 60, 10, 10, 201}, Cell{10, 120, 10, 30, 100},
                       Cell{60, 20, 60, 20, 500}, Cell{45, 40, 60, 60, 50}}) {
    TrackSpec spec;
    spec.inclination_rad = c.theta_deg * kDegToRad;
    spec.arc_rad = c.arc_deg * kDegToRad;
    spec.n_samples = c.n;
    spec.s_beta_rad = 0.3 * kDegToRad;
    spec.s_alpha_rad = 1.0 * kDegToRad;
    spec.sigma_beta_rad = c.sigma_b_arcsec * kArcsecToRad;
    spec.sigma_alpha_rad = c.sigma_a_arcsec * kArcsecToRad;
    const FitMc mc = RunFitMonteCarlo(spec, 600, seed);
    std::printf(
        "[ MC       ] fit theta=%g arc=%g N=%d sigma_b=%g\" sigma_a=%g\": sqrt(CRLB) %.3f\", "
        "RMSE %.3f\", ratio %.3f, NEES %.3f\n",
        c.theta_deg, c.arc_deg, c.n, c.sigma_b_arcsec, c.sigma_a_arcsec, mc.crlb_rad * kRadToArcsec,
        mc.rmse_rad * kRadToArcsec, mc.rmse_rad / mc.crlb_rad, mc.nees);
    EXPECT_LE(mc.rmse_rad / mc.crlb_rad, 1.10) << "seed " << seed << " theta " << c.theta_deg;
    EXPECT_GE(mc.nees, 0.8) << "seed " << seed << " theta " << c.theta_deg;
    EXPECT_LE(mc.nees, 1.25) << "seed " << seed << " theta " << c.theta_deg;
  }
}

TEST(FitPlane, HuberLossResistsGrossOutliers) {
  TrackSpec spec;
  spec.s_beta_rad = -0.2 * kDegToRad;
  std::mt19937_64 rng(77);
  auto samples = MakeTrack(spec, rng);
  for (int i = 5; i < static_cast<int>(samples.size()); i += 37) samples[i].beta_rad += 0.05;
  FitOptions opts;
  opts.loss = FitLoss::kHuber;
  opts.outlier_threshold = 0.0;  // the loss alone
  FitWorkspace ws;
  auto sut = FitPlane(samples, spec.s_beta_rad + 1e-3,
                      PlaneNormalFromAngles(spec.inclination_rad, spec.node_rad), opts, ws);
  ASSERT_TRUE(sut.ok());
  EXPECT_LT(std::abs(sut->s_beta_rad - spec.s_beta_rad), 4.0 * sut->sigma_s_beta_rad);
  opts.loss = FitLoss::kSquared;
  opts.outlier_threshold = 5.0;  // rejection alone
  auto rejected = FitPlane(samples, spec.s_beta_rad + 1e-3,
                           PlaneNormalFromAngles(spec.inclination_rad, spec.node_rad), opts, ws);
  ASSERT_TRUE(rejected.ok());
  EXPECT_EQ(rejected->n_outliers, 6);
  EXPECT_LT(std::abs(rejected->s_beta_rad - spec.s_beta_rad), 4.0 * rejected->sigma_s_beta_rad);
}

TEST(FitPlane, HuberSandwichSigmaIsHonestWithModerateOutliers) {
  // 5 % of the samples carry up to +-60" of extra beta error (6 sigma): the sandwich covariance
  // of the Huber M-estimator must keep NEES within the accuracy bounds [0.8, 1.25].
  TrackSpec spec;
  spec.s_beta_rad = 0.3 * kDegToRad;
  const unsigned seed = 5;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FitOptions opts;
  opts.loss = FitLoss::kHuber;
  opts.outlier_threshold = 0.0;
  FitWorkspace ws;
  constexpr int kTrials = 800;
  double nees = 0.0;
  for (int t = 0; t < kTrials; ++t) {
    auto samples = MakeTrack(spec, rng);
    for (Sample& x : samples)
      if (u(rng) < 0.05) x.beta_rad += 60.0 * kArcsecToRad * (2.0 * u(rng) - 1.0);
    auto tr = EstimateByTriples(samples);
    ASSERT_TRUE(tr.ok());
    auto sut =
        FitPlane(samples, tr->s_beta_rad, AlgebraicPlaneNormal(samples, tr->s_beta_rad), opts, ws);
    ASSERT_TRUE(sut.ok()) << "seed " << seed << " trial " << t;
    const double z = (sut->s_beta_rad - spec.s_beta_rad) / sut->sigma_s_beta_rad;
    nees += z * z;
  }
  nees /= kTrials;
  std::printf("[ MC       ] Huber with 5 %% outliers: NEES %.3f\n", nees);
  EXPECT_GE(nees, 0.8) << "seed " << seed;
  EXPECT_LE(nees, 1.25) << "seed " << seed;
}

TEST(FitDriftingPlane, RecoversATurningPlaneExactly) {
  // Plane turning about an in-plane axis: theta linear in time.
  const double s_true = 0.1 * kDegToRad;
  std::vector<Sample> samples;
  for (int i = 0; i < 200; ++i) {
    const double f = i / 199.0;
    const double theta = (30.0 + 0.05 * (f - 0.5)) * kDegToRad;
    const Direction d = PlaneDirection(theta, 0.3, f * 60.0 * kDegToRad);
    samples.push_back({i * 1'000'000'000LL, d.beta_rad + s_true, d.alpha_rad, 10 * kArcsecToRad,
                       10 * kArcsecToRad});
  }
  FitWorkspace ws;
  auto planar = FitPlane(samples, s_true, AlgebraicPlaneNormal(samples, s_true), FitOptions{}, ws);
  ASSERT_TRUE(planar.ok());
  auto sut = FitDriftingPlane(samples, *planar, FitOptions{}, ws);
  ASSERT_TRUE(sut.ok());
  EXPECT_NEAR(sut->s_beta_rad, s_true, 1e-3 * sut->sigma_s_beta_rad);
  EXPECT_NEAR(sut->turn_rad, 0.05 * kDegToRad, 1e-6 * kDegToRad);
  EXPECT_LT(sut->chi2, 1e-6);
  // The turn is almost confounded with S (docs/method.md, validity tests): the planar fit absorbs
  // it into S.
  std::printf("[ DRIFT    ] planar error %.2f\" (sigma %.2f\", chi2 %.2f), drift sigma %.2f\"\n",
              (planar->s_beta_rad - s_true) * kRadToArcsec, planar->sigma_s_beta_rad * kRadToArcsec,
              planar->chi2, sut->sigma_s_beta_rad * kRadToArcsec);
}

}  // namespace
}  // namespace goniobias::core
