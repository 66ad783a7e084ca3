// Observability: weak geometry is reported with its cause, the predicted sigma and the plane
// angles, so a user sees why; and the pipeline's reported estimate keeps the fit's accuracy (pinned
// Monte Carlo cells of the accuracy grid, through EstimateBias).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic.h"

namespace goniobias::core {
namespace {

BiasEstimate EstimateOne(double theta_deg, double arc_deg, int n, double sigma_arcsec,
                         const EstimatorOptions& options = {}, unsigned seed = 1) {
  TrackSpec spec;
  spec.inclination_rad = theta_deg * kDegToRad;
  spec.arc_rad = arc_deg * kDegToRad;
  spec.n_samples = n;
  spec.s_beta_rad = 0.05 * kDegToRad;
  spec.sigma_beta_rad = spec.sigma_alpha_rad = sigma_arcsec * kArcsecToRad;
  std::mt19937_64 rng(seed);
  return EstimateBias(MakeTrack(spec, rng), options);
}

bool Contains(std::string_view s, const char* what) {
  return s.find(what) != std::string_view::npos;
}

TEST(Observability, ShortArcIsWeakGeometryWithItsCause) {
  const BiasEstimate sut = EstimateOne(40, 3, 200, 0.2);
  ASSERT_EQ(sut.status, EstimateStatus::kWeakGeometry) << ToString(sut.status);
  EXPECT_TRUE(Contains(sut.reason, "short arc")) << sut.reason;
  EXPECT_NEAR(sut.arc_rad, 3 * kDegToRad, 0.05 * kDegToRad);
  EXPECT_TRUE(std::isfinite(sut.crlb_sigma_s_beta_rad));
  EXPECT_NEAR(sut.plane_inclination_rad, 40 * kDegToRad, 10 * sut.plane_inclination_sigma_rad);
}

TEST(Observability, NearEquatorialPlaneIsWeakGeometryWithItsCause) {
  const BiasEstimate sut = EstimateOne(1.0, 90, 300, 1);
  ASSERT_EQ(sut.status, EstimateStatus::kWeakGeometry) << ToString(sut.status) << " " << sut.reason;
  EXPECT_TRUE(Contains(sut.reason, "near-equatorial")) << sut.reason;
  EXPECT_LT(sut.plane_inclination_rad, 2 * kDegToRad);
}

TEST(Observability, PlaneNearThePoleAxisIsWeakGeometryWithItsCause) {
  const BiasEstimate sut = EstimateOne(89.0, 90, 300, 1);
  ASSERT_TRUE(sut.status == EstimateStatus::kWeakGeometry ||
              sut.status == EstimateStatus::kDegenerateGeometry)
      << ToString(sut.status);
  if (sut.status == EstimateStatus::kWeakGeometry) {
    EXPECT_TRUE(Contains(sut.reason, "pole axis")) << sut.reason;
    EXPECT_NEAR(sut.plane_inclination_rad, 89 * kDegToRad, 0.5 * kDegToRad);
  }
}

TEST(Observability, PredictedSigmaAboveTheLimitIsWeakGeometryWithItsCause) {
  EstimatorOptions o;
  o.max_sigma_rad = 5.0 * kArcsecToRad;
  const BiasEstimate sut = EstimateOne(30, 60, 200, 10, o);  // sqrt(CRLB) ~ 16"
  ASSERT_EQ(sut.status, EstimateStatus::kWeakGeometry);
  EXPECT_TRUE(Contains(sut.reason, "predicted sigma")) << sut.reason;
  EXPECT_GT(sut.crlb_sigma_s_beta_rad, o.max_sigma_rad);
  const BiasEstimate fine = EstimateOne(30, 60, 200, 10);
  EXPECT_EQ(fine.status, EstimateStatus::kOk) << fine.reason;
  EXPECT_TRUE(fine.reason.empty());
}

TEST(Observability, PlaneThroughThePoleAxisIsDegenerate) {
  // A plane containing the pole axis: S_beta has no signature at all (the CRLB is infinite), so
  // the report is that error, with no numbers: never a (weak) estimate, and never another error
  // (with noise, the triples' cubics have random roots; when none falls within the bound the
  // cause is still the geometry, not the bound). Over seeds and arcs: a 30 deg arc leaves no root
  // in the bound for about half the noise draws. Arcs stop short of the pole (phase 90 deg), where
  // beta + S_beta would leave [-90, 90] deg and the samples would be invalid.
  for (const double arc_deg : {30.0, 60.0}) {
    for (unsigned seed = 1; seed <= 20; ++seed) {
      const BiasEstimate sut = EstimateOne(90.0, arc_deg, 300, 1, EstimatorOptions{}, seed);
      EXPECT_EQ(sut.status, EstimateStatus::kDegenerateGeometry)
          << ToString(sut.status) << " (" << sut.reason << "), arc " << arc_deg << " seed " << seed;
      EXPECT_TRUE(std::isnan(sut.s_beta_rad));
      EXPECT_TRUE(std::isnan(sut.sigma_s_beta_rad));
    }
  }
}

TEST(PipelineAccuracy, ReportedEstimateReachesTheBoundWithHonestSigma) {
  // Cells of docs/accuracy.md through EstimateBias (validity rules included), with the accuracy
  // bounds of docs/accuracy.md.
  struct Cell {
    double theta_deg, arc_deg, sigma_b_arcsec, sigma_a_arcsec;
    int n;
  };
  const unsigned seed = 77;
  for (const Cell c :
       {Cell{70, 20, 1, 3, 200}, Cell{10, 120, 10, 10, 500}, Cell{50, 60, 60, 20, 50}}) {
    TrackSpec spec;
    spec.inclination_rad = c.theta_deg * kDegToRad;
    spec.node_rad = 20 * kDegToRad;
    spec.arc_rad = c.arc_deg * kDegToRad;
    spec.n_samples = c.n;
    spec.s_beta_rad = 0.3 * kDegToRad;
    spec.s_alpha_rad = 1.0 * kDegToRad;
    spec.sigma_beta_rad = c.sigma_b_arcsec * kArcsecToRad;
    spec.sigma_alpha_rad = c.sigma_a_arcsec * kArcsecToRad;
    const PassGeometry g{spec.inclination_rad, spec.node_rad,  0.0,
                         spec.arc_rad,         spec.n_samples, spec.sigma_beta_rad,
                         spec.sigma_alpha_rad};
    const double crlb = CrlbSigmaSBetaRad(g);
    std::mt19937_64 rng(seed);
    constexpr int kTrials = 500;
    double e2 = 0.0, nees = 0.0;
    for (int t = 0; t < kTrials; ++t) {
      const BiasEstimate e = EstimateBias(MakeTrack(spec, rng));
      ASSERT_TRUE(HasEstimate(e.status)) << "seed " << seed << " trial " << t;
      const double err = e.s_beta_rad - spec.s_beta_rad;
      e2 += err * err;
      nees += (err / e.sigma_s_beta_rad) * (err / e.sigma_s_beta_rad);
    }
    const double ratio = std::sqrt(e2 / kTrials) / crlb;
    nees /= kTrials;
    std::printf(
        "[ MC       ] pipeline theta=%g arc=%g N=%d sigma_b=%g\" sigma_a=%g\": sqrt(CRLB) "
        "%.3f\", RMSE/sqrt(CRLB) %.3f, NEES %.3f\n",
        c.theta_deg, c.arc_deg, c.n, c.sigma_b_arcsec, c.sigma_a_arcsec, crlb * kRadToArcsec, ratio,
        nees);
    EXPECT_LE(ratio, 1.10) << "seed " << seed << " theta " << c.theta_deg;
    EXPECT_GE(nees, 0.8) << "seed " << seed << " theta " << c.theta_deg;
    EXPECT_LE(nees, 1.25) << "seed " << seed << " theta " << c.theta_deg;
  }
}

}  // namespace
}  // namespace goniobias::core
