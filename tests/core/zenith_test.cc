// Samples at and beside the zenith, where an az/el mount's azimuth is undefined: the window
// estimate, the passes and the triples give no NaN and no blow-up. A great circle through the
// zenith is a vertical plane, which contains the pole axis: there an elevation bias only slides
// the directions along the circle and S_beta is unobservable, so a leg through the zenith must
// come back weak or refused with an honest sigma, never ok.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/synthetic_leg.h"
#include "goniobias/core/triple.h"

namespace goniobias::core {
namespace {

// A 300 s leg at 10 Hz whose middle sample is exactly at the zenith (the aircraft overflies the
// sensor): PeakingLeg at 90 deg puts the ground track 1e-13 m beside it.
StraightLegSpec OverflyingLeg(double s_beta_rad) {
  StraightLegSpec spec = PeakingLeg(kPi / 2.0, 3'000.0, 0.7, 200.0, 300.0);
  spec.s_beta_rad = s_beta_rad;
  return spec;
}

void ExpectFiniteOrAbsent(const BiasEstimate& e, const char* what) {
  if (!HasEstimate(e.status)) return;
  EXPECT_TRUE(std::isfinite(e.s_beta_rad)) << what;
  EXPECT_TRUE(std::isfinite(e.sigma_s_beta_rad)) << what;
  EXPECT_GT(e.sigma_s_beta_rad, 0.0) << what;
}

void ExpectNotOkAndHonest(const BiasEstimate& e, double truth_rad, const std::string& what) {
  EXPECT_NE(e.status, EstimateStatus::kOk) << what;
  ExpectFiniteOrAbsent(e, what.c_str());
  if (HasEstimate(e.status)) {
    EXPECT_LT(std::abs(e.s_beta_rad - truth_rad), 4.0 * e.sigma_s_beta_rad) << what;
  }
}

TEST(Zenith, ALegThroughTheZenithIsNeverOkAndItsEstimateIsFiniteAndHonest) {
  for (const double peak_deg : {90.0, 90.0 - 1.0 / 3600.0, 89.99}) {
    for (const double s_arcsec : {120.0, -120.0, 0.0}) {
      std::mt19937_64 rng(5);
      StraightLegSpec spec = OverflyingLeg(s_arcsec * kArcsecToRad);
      if (peak_deg < 90.0) spec = PeakingLeg(peak_deg * kDegToRad, 3'000.0, 0.7, 200.0, 300.0);
      spec.s_beta_rad = s_arcsec * kArcsecToRad;
      const auto samples = MakeStraightLeg(spec, rng);
      const std::string what =
          "peak " + std::to_string(peak_deg) + " S " + std::to_string(s_arcsec);
      ExpectNotOkAndHonest(EstimateBias(samples), spec.s_beta_rad, what + " window");
      // At the service's 512 bins and above. (Not fewer: 36" from the zenith the azimuth turns
      // 180 deg in 0.05 s, and 128 bins of a 3,001-sample pass keep that turn too coarsely for
      // the sigma to cover the error: 6 sigma measured.)
      for (const std::size_t bins : {4096u, 2048u, 512u}) {
        PassConfig config;
        config.max_pass_bins = bins;
        for (const auto& p : EstimatePasses(samples, config)) {
          ExpectNotOkAndHonest(p.estimate, spec.s_beta_rad, what + " bins " + std::to_string(bins));
        }
      }
    }
  }
}

// Samples reported at exactly 90 deg (a mount at its stop) and within arc-seconds of it, mixed
// into an ordinary track, in windows of every size: every estimate is finite or absent.
TEST(Zenith, SamplesAtAndWithinArcsecondsOfTheZenithGiveNoNaN) {
  std::mt19937_64 rng(8);
  auto samples = MakeStraightLeg(OverflyingLeg(60.0 * kArcsecToRad), rng);
  const std::size_t mid = samples.size() / 2;
  const double near[] = {0.0, 0.2, 1.0, 3.0};
  for (std::size_t k = 0; k < 4; ++k) {
    samples[mid - 2 + k].beta_rad = kPi / 2.0 - near[k] * kArcsecToRad;
  }
  for (const std::size_t n : {4u, 12u, 40u, 400u}) {
    const std::span<const Sample> window(samples.data() + mid - n / 2, n);
    ExpectFiniteOrAbsent(EstimateBias(window), "window");
    for (const auto& p : EstimatePasses(window)) ExpectFiniteOrAbsent(p.estimate, "pass");
  }
  ExpectFiniteOrAbsent(EstimateBias(samples), "whole leg");
  for (std::size_t i = mid - 5; i < mid + 5; ++i) {
    const auto roots = SolveTriple(samples[0], samples[i], samples.back());
    if (!roots) continue;
    for (int r = 0; r < roots->count; ++r) {
      EXPECT_TRUE(std::isfinite(roots->s_beta_rad[r]));
      const double sigma =
          TripleSigma(samples[0], samples[i], samples.back(), roots->s_beta_rad[r]).sigma_rad;
      EXPECT_TRUE(std::isfinite(sigma)) << "sample " << i;
    }
  }
}

// A triple with a sample exactly at the zenith is refused as degenerate (tan(beta) is infinite),
// never solved into a NaN root.
TEST(Zenith, ATripleWithASampleExactlyAtTheZenithIsRefusedNotNaN) {
  const Sample a{0, 0.3, 0.1, 1e-5, 1e-5};
  const Sample top{1, kPi / 2.0, 2.0, 1e-5, 1e-5};
  const Sample b{2, 0.4, 3.0, 1e-5, 1e-5};
  const auto roots = SolveTriple(a, top, b);
  ASSERT_FALSE(roots);
  EXPECT_EQ(roots.error().code, ErrorCode::kDegenerateGeometry);
}

}  // namespace
}  // namespace goniobias::core
