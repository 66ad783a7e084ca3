#include "goniobias/core/triple.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "goniobias/core/cubic.h"
#include "goniobias/core/synthetic.h"
#include "internal/triple.h"

namespace goniobias::core {
namespace {

using internal::CubicCoefficients;
using internal::TripleCubic;
namespace paper = internal::paper;

Sample Measured(double theta_deg, double mu_deg, double phase_deg, double s_beta_deg,
                double s_alpha_deg) {
  const Direction d =
      PlaneDirection(theta_deg * kDegToRad, mu_deg * kDegToRad, phase_deg * kDegToRad);
  return {0, d.beta_rad + s_beta_deg * kDegToRad,
          NormalizeAlphaRad(d.alpha_rad + s_alpha_deg * kDegToRad), 10 * kArcsecToRad,
          10 * kArcsecToRad};
}

// The plane of eq. (5) (docs/method.md, sign convention) given as alphas: beta = atan(tan(theta)
// sin(alpha + mu)).
Sample OnPlaneAtAlpha(double theta_deg, double mu_deg, double alpha_deg, double s_beta_deg,
                      double s_alpha_deg) {
  const double beta =
      std::atan(std::tan(theta_deg * kDegToRad) * std::sin((alpha_deg + mu_deg) * kDegToRad));
  return {0, beta + s_beta_deg * kDegToRad, (alpha_deg + s_alpha_deg) * kDegToRad,
          10 * kArcsecToRad, 10 * kArcsecToRad};
}

double NearestRoot(const TripleRoots& r, double truth) {
  double best = r.s_beta_rad[0];
  for (int k = 1; k < r.count; ++k)
    if (std::abs(r.s_beta_rad[k] - truth) < std::abs(best - truth)) best = r.s_beta_rad[k];
  return best;
}

TEST(TripleSolver, ReproducesTheWorkedExampleOfTheMethodDoc) {
  // theta = 35, mu = 20, alphas 10, 50, 95 deg, S_beta = +0.5 deg, S_alpha = +2 deg, no noise.
  const Sample i = OnPlaneAtAlpha(35, 20, 10, 0.5, 2), j = OnPlaneAtAlpha(35, 20, 50, 0.5, 2),
               k = OnPlaneAtAlpha(35, 20, 95, 0.5, 2);
  auto sut = SolveTriple(i, j, k);
  ASSERT_TRUE(sut.ok());
  EXPECT_NEAR(NearestRoot(*sut, 0.5 * kDegToRad) * kRadToDeg, 0.5, 1e-12);
  // The corrected linearised form (19) carries the linearisation error docs/method.md quotes.
  EXPECT_NEAR(paper::LinearisedSBetaRad(TripleCubic(i, j, k)) * kRadToDeg, 0.50894, 5e-6);
}

TEST(TripleSolver, SignConventionIsMeasuredMinusTrue) {
  // Measured beta = true beta + 0.3 deg: S_beta is +0.3 deg and beta_hat - S_beta is the truth.
  const Sample i = Measured(40, 10, 10, 0.3, 0), j = Measured(40, 10, 50, 0.3, 0),
               k = Measured(40, 10, 100, 0.3, 0);
  auto sut = SolveTriple(i, j, k);
  ASSERT_TRUE(sut.ok());
  const double s = NearestRoot(*sut, 0.3 * kDegToRad);
  EXPECT_GT(s, 0.0);
  const Direction truth = PlaneDirection(40 * kDegToRad, 10 * kDegToRad, 10 * kDegToRad);
  EXPECT_NEAR(i.beta_rad - s, truth.beta_rad, 1e-13);
}

// Random well-conditioned geometries: phases pairwise >= 15 deg apart and >= 15 deg away from
// 180 deg apart (so no two alphas coincide mod 180), inclinations 1..80 deg including
// near-equatorial planes, |S_beta| <= 2 deg, S_alpha anything.
struct RandomTriple {
  Sample s[3];
  double s_beta_rad;
  double theta_deg;
};
RandomTriple Draw(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (;;) {
    const double theta = 1.0 + 79.0 * u01(rng);
    const double mu = 360.0 * u01(rng);
    double ph[3];
    for (double& p : ph) p = 360.0 * u01(rng);
    bool ok = true;
    for (int a = 0; a < 3; ++a) {
      for (int b = a + 1; b < 3; ++b) {
        const double d = std::fmod(std::abs(ph[a] - ph[b]), 180.0);
        ok &= d > 15.0 && d < 165.0;
      }
    }
    if (!ok) continue;
    const double sb = (u01(rng) - 0.5) * 4.0;
    const double sa = (u01(rng) - 0.5) * 720.0;
    RandomTriple t{{Measured(theta, mu, ph[0], sb, sa), Measured(theta, mu, ph[1], sb, sa),
                    Measured(theta, mu, ph[2], sb, sa)},
                   sb * kDegToRad,
                   theta};
    // The alphas of the great circle must also be apart (phases apart is not enough near the
    // pole): keep the paper's conditions.
    bool sep = true;
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b)
        sep &= std::abs(std::sin(t.s[a].alpha_rad - t.s[b].alpha_rad)) > 0.1;
    if (sep) return t;
  }
}

TEST(TripleSolver, RecoversBiasExactlyWithoutNoiseOverRandomGeometries) {
  const unsigned seed = 7;
  std::mt19937_64 rng(seed);
  int three_real = 0, near_equatorial = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const RandomTriple t = Draw(rng);
    auto sut = SolveTriple(t.s[0], t.s[1], t.s[2], {10.0 * kDegToRad});
    ASSERT_TRUE(sut.ok()) << "seed " << seed << " trial " << trial;
    EXPECT_NEAR(NearestRoot(*sut, t.s_beta_rad), t.s_beta_rad, 1e-12)
        << "seed " << seed << " trial " << trial << " theta " << t.theta_deg;
    const CubicCoefficients c = TripleCubic(t.s[0], t.s[1], t.s[2]);
    three_real += SolveRealCubic(c.a3, c.a2, c.a1, c.a0).count == 3;
    near_equatorial += t.theta_deg < 5.0;
  }
  // The sweep must contain the cases the paper misses (three real roots) and tiny A3.
  EXPECT_GT(three_real, 1000);
  EXPECT_GT(near_equatorial, 100);
}

TEST(TripleSolver, ResultDoesNotMoveWithTheAzimuthBias) {
  for (const double s_alpha_deg : {-170.0, -3.0, 0.0, 0.7, 45.0, 359.0, 720.5}) {
    const Sample i = Measured(25, 60, 5, -0.8, s_alpha_deg),
                 j = Measured(25, 60, 70, -0.8, s_alpha_deg),
                 k = Measured(25, 60, 140, -0.8, s_alpha_deg);
    auto sut = SolveTriple(i, j, k);
    ASSERT_TRUE(sut.ok());
    EXPECT_NEAR(NearestRoot(*sut, -0.8 * kDegToRad) * kRadToDeg, -0.8, 1e-11) << s_alpha_deg;
  }
}

TEST(TripleSolver, PaperClosedFormAgreesWhereItApplies) {
  const unsigned seed = 11;
  std::mt19937_64 rng(seed);
  int compared = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const RandomTriple t = Draw(rng);
    const CubicCoefficients c = TripleCubic(t.s[0], t.s[1], t.s[2]);
    const auto closed = paper::ClosedFormSBetaRad(c);
    if (!closed || SolveRealCubic(c.a3, c.a2, c.a1, c.a0).count != 1) continue;
    auto sut = SolveTriple(t.s[0], t.s[1], t.s[2], {45.0 * kDegToRad - 1e-9});
    ASSERT_TRUE(sut.ok());
    EXPECT_NEAR(*closed, t.s_beta_rad, 1e-8) << "seed " << seed << " trial " << trial;
    EXPECT_NEAR(*closed, sut->s_beta_rad[0], 1e-8) << "seed " << seed << " trial " << trial;
    ++compared;
  }
  EXPECT_GT(compared, 1000);
}

TEST(TripleSolver, DeltaMethodSigmaMatchesMonteCarloWithin15Percent) {
  // Well-spread triples of three geometries; 3,000 noisy trials each (fixed seed).
  struct Geometry {
    double theta_deg, mu_deg, p0, p1, p2;
  };
  for (const Geometry g : {Geometry{30, 20, 0, 30, 60}, Geometry{60, -40, 10, 55, 100},
                           Geometry{12, 100, 0, 60, 120}}) {
    const unsigned seed = 99;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0.0, 10 * kArcsecToRad);
    const Sample clean[3] = {Measured(g.theta_deg, g.mu_deg, g.p0, 0.2, 0),
                             Measured(g.theta_deg, g.mu_deg, g.p1, 0.2, 0),
                             Measured(g.theta_deg, g.mu_deg, g.p2, 0.2, 0)};
    const double predicted = TripleSigma(clean[0], clean[1], clean[2], 0.2 * kDegToRad).sigma_rad;
    double sum2 = 0.0;
    const int trials = 3000;
    for (int t = 0; t < trials; ++t) {
      Sample s[3];
      for (int n = 0; n < 3; ++n) {
        s[n] = clean[n];
        s[n].beta_rad += noise(rng);
        s[n].alpha_rad += noise(rng);
      }
      auto r = SolveTriple(s[0], s[1], s[2]);
      ASSERT_TRUE(r.ok());
      const double e = NearestRoot(*r, 0.2 * kDegToRad) - 0.2 * kDegToRad;
      sum2 += e * e;
    }
    const double rmse = std::sqrt(sum2 / trials);
    std::printf(
        "[ MC       ] triple theta=%g deg: delta-method sigma %.3f arcsec, RMSE %.3f arcsec, "
        "ratio %.3f\n",
        g.theta_deg, predicted * kRadToArcsec, rmse * kRadToArcsec, predicted / rmse);
    EXPECT_NEAR(predicted / rmse, 1.0, 0.15) << "theta " << g.theta_deg << " seed " << seed;
  }
}

TEST(TripleSolver, NumericSensitivityMatchesAnalyticGradient) {
  Sample s[3] = {Measured(30, 20, 0, 0.4, 1), Measured(30, 20, 35, 0.4, 1),
                 Measured(30, 20, 80, 0.4, 1)};
  auto base = SolveTriple(s[0], s[1], s[2]);
  ASSERT_TRUE(base.ok());
  const double s0 = NearestRoot(*base, 0.4 * kDegToRad);
  const TripleSensitivity sut = TripleSigma(s[0], s[1], s[2], s0);
  const double h = 1e-7;
  for (int m = 0; m < 6; ++m) {
    Sample p[3] = {s[0], s[1], s[2]};
    (m % 2 == 0 ? p[m / 2].beta_rad : p[m / 2].alpha_rad) += h;
    auto r = SolveTriple(p[0], p[1], p[2]);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR((NearestRoot(*r, s0) - s0) / h, sut.ds_dm[m], 1e-5) << "m=" << m;
  }
}

TEST(TripleSolver, RejectsBadDataWithTypedErrors) {
  const Sample good[3] = {Measured(30, 20, 0, 0.1, 0), Measured(30, 20, 40, 0.1, 0),
                          Measured(30, 20, 80, 0.1, 0)};
  Sample bad = good[1];
  bad.beta_rad = NAN;
  auto r = SolveTriple(good[0], bad, good[2]);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNonFinite);
  EXPECT_EQ(r.error().sample_index, 1);

  bad = good[2];
  bad.beta_rad = 1.6;  // > 90 deg
  r = SolveTriple(good[0], good[1], bad);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kBetaOutOfRange);
  EXPECT_EQ(r.error().sample_index, 2);

  bad = good[0];
  bad.beta_rad = kPi / 2;  // at the pole: tan overflows
  r = SolveTriple(bad, good[1], good[2]);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDegenerateGeometry);

  bad = good[1];
  bad.alpha_rad = good[0].alpha_rad + kPi;  // alphas coincide mod 180 deg
  r = SolveTriple(good[0], bad, good[2]);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDegenerateGeometry);

  // Bias of 3 deg, prior bound of 1 deg: the true root is outside.
  const Sample big[3] = {Measured(30, 20, 0, 3, 0), Measured(30, 20, 40, 3, 0),
                         Measured(30, 20, 80, 3, 0)};
  r = SolveTriple(big[0], big[1], big[2], {1.0 * kDegToRad});
  if (r.ok()) {  // a spurious root may lie inside; the true one must not be reported
    for (int k = 0; k < r->count; ++k) EXPECT_LE(std::abs(r->s_beta_rad[k]), 1.0 * kDegToRad);
  } else {
    EXPECT_EQ(r.error().code, ErrorCode::kNoRootInBound);
  }
}

}  // namespace
}  // namespace goniobias::core
