#include "goniobias/core/cubic.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "internal/cubic.h"

namespace goniobias::core {
namespace {

using internal::SolveRealCubicNear;

// Coefficients of a * (x - r0)(x - r1)(x - r2).
void FromRoots(double a, double r0, double r1, double r2, double* c) {
  c[0] = a;
  c[1] = -a * (r0 + r1 + r2);
  c[2] = a * (r0 * r1 + r1 * r2 + r0 * r2);
  c[3] = -a * r0 * r1 * r2;
}

TEST(SolveRealCubic, FindsThreeDistinctRealRootsAscending) {
  double c[4];
  FromRoots(2.0, 3.0, -1.0, 0.5, c);
  const CubicRoots sut = SolveRealCubic(c[0], c[1], c[2], c[3]);
  ASSERT_EQ(sut.count, 3);
  EXPECT_NEAR(sut.x[0], -1.0, 1e-14);
  EXPECT_NEAR(sut.x[1], 0.5, 1e-14);
  EXPECT_NEAR(sut.x[2], 3.0, 1e-14);
}

TEST(SolveRealCubic, FindsOneRealRootWhenTheOthersAreComplex) {
  // (x - 2)(x^2 + x + 1)
  const CubicRoots sut = SolveRealCubic(1.0, -1.0, -1.0, -2.0);
  ASSERT_EQ(sut.count, 1);
  EXPECT_NEAR(sut.x[0], 2.0, 1e-15);
}

TEST(SolveRealCubic, KeepsADoubleRootAsReal) {
  double c[4];
  FromRoots(1.0, 0.1, 0.1, -3.0, c);
  const CubicRoots sut = SolveRealCubic(c[0], c[1], c[2], c[3]);
  ASSERT_EQ(sut.count, 3);
  EXPECT_NEAR(sut.x[0], -3.0, 1e-14);
  EXPECT_NEAR(sut.x[1], 0.1, 1e-7);  // a double root is only sqrt(eps)-conditioned
  EXPECT_NEAR(sut.x[2], 0.1, 1e-7);
}

TEST(SolveRealCubic, DegradesToQuadraticAndLinearWhenLeadingCoefficientsVanish) {
  CubicRoots sut = SolveRealCubic(0.0, 1.0, -3.0, 2.0);  // (x-1)(x-2)
  ASSERT_EQ(sut.count, 2);
  EXPECT_DOUBLE_EQ(sut.x[0], 1.0);
  EXPECT_DOUBLE_EQ(sut.x[1], 2.0);
  sut = SolveRealCubic(0.0, 0.0, 4.0, -1.0);
  ASSERT_EQ(sut.count, 1);
  EXPECT_DOUBLE_EQ(sut.x[0], 0.25);
  EXPECT_EQ(SolveRealCubic(0.0, 0.0, 0.0, 0.0).count, 0);
  EXPECT_EQ(SolveRealCubic(NAN, 1.0, 0.0, 0.0).count, 0);
}

TEST(SolveRealCubic, KeepsTheSmallRootAccurateWhenLeadingCoefficientIsTiny) {
  // The bias cubic of a near-equatorial plane: A3 ~ tan^2(beta) ~ 1e-10, small root near 1e-2,
  // the other two far away. A monic (Cardano) form loses the small root here.
  for (const double a3 : {1e-6, 1e-10, 1e-14}) {
    double c[4];
    FromRoots(a3, 0.01, 1e4, -3e4, c);
    const CubicRoots sut = SolveRealCubic(c[0], c[1], c[2], c[3]);
    ASSERT_GE(sut.count, 1) << "a3=" << a3;
    const double nearest = *std::min_element(
        sut.x.begin(), sut.x.begin() + sut.count,
        [](double p, double q) { return std::abs(p - 0.01) < std::abs(q - 0.01); });
    EXPECT_NEAR(nearest, 0.01, 1e-15) << "a3=" << a3;
  }
}

TEST(SolveRealCubic, RandomCubicsHaveSmallBackwardError) {
  const unsigned seed = 20261214;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (int trial = 0; trial < 20000; ++trial) {
    double c[4];
    FromRoots(u(rng), u(rng), u(rng), u(rng), c);
    const CubicRoots sut = SolveRealCubic(c[0], c[1], c[2], c[3]);
    ASSERT_GE(sut.count, 1) << "seed " << seed << " trial " << trial;
    for (int k = 0; k < sut.count; ++k) {
      const double x = sut.x[k];
      const double p = ((c[0] * x + c[1]) * x + c[2]) * x + c[3];
      const double scale =
          std::abs(c[0] * x * x * x) + std::abs(c[1] * x * x) + std::abs(c[2] * x) + std::abs(c[3]);
      EXPECT_LE(std::abs(p), 1e-13 * scale) << "seed " << seed << " trial " << trial;
    }
  }
}

TEST(SolveRealCubicNear, FindsTheSameRootsAsTheRobustSolverFromAnyHint) {
  const unsigned seed = 77;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (int trial = 0; trial < 20000; ++trial) {
    double c[4];
    FromRoots(u(rng), u(rng), u(rng) * 0.01, u(rng), c);
    // A hint near a root, and a bad one (NaN or far away) that must fall back.
    const double hints[3] = {c[3] / -c[2], NAN, 1e9};
    const CubicRoots ref = SolveRealCubic(c[0], c[1], c[2], c[3]);
    for (const double hint : hints) {
      const CubicRoots sut = SolveRealCubicNear(c[0], c[1], c[2], c[3], hint);
      ASSERT_EQ(sut.count, ref.count) << "seed " << seed << " trial " << trial << " hint " << hint;
      for (int k = 0; k < sut.count; ++k) {
        EXPECT_NEAR(sut.x[k], ref.x[k], 1e-9 * (1.0 + std::abs(ref.x[k])))
            << "seed " << seed << " trial " << trial << " hint " << hint;
      }
    }
  }
}

}  // namespace
}  // namespace goniobias::core
