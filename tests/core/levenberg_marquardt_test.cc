#include "internal/levenberg_marquardt.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <random>

namespace goniobias::core {
namespace {

using internal::LmOptions;
using internal::LmOutcome;
using internal::MinimiseLevenbergMarquardt;

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

struct Normal2 {
  Mat2 h = Mat2::Zero();
  Vec2 g = Vec2::Zero();
  double cost = 0.0;
};

Vec2 Add(const Vec2& x, const Vec2& d) { return x + d; }
bool Anywhere(const Vec2& /*x*/) { return true; }

// y = a exp(b t) at 40 times drawn once from a fixed seed: a small nonlinear least-squares problem
// whose minimum (the truth, cost 0) is known exactly.
struct Exponential {
  static constexpr double kA = 2.0, kB = -1.5;
  std::array<double, 40> t{}, y{};
  explicit Exponential(unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uniform(0.0, 3.0);
    for (std::size_t i = 0; i < t.size(); ++i) {
      t[i] = uniform(rng);
      y[i] = kA * std::exp(kB * t[i]);
    }
  }
  bool operator()(const Vec2& x, Normal2* out) const {
    *out = Normal2{};
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double e = std::exp(x[1] * t[i]);
      const double r = x[0] * e - y[i];
      const Vec2 j(e, x[0] * t[i] * e);
      out->h.noalias() += j * j.transpose();
      out->g.noalias() += r * j;
      out->cost += r * r;
    }
    return std::isfinite(out->cost);
  }
};

TEST(LevenbergMarquardt, ConvergesExactlyOnANoiseFreeProblemFromAFarStart) {
  const unsigned seed = 42;
  const Exponential problem(seed);
  LmOptions options;
  options.min_cost_decrease = 1e-28;  // iterate to the rounding floor
  // Growing instead of decaying, and ~1e9 off in cost: several undamped steps overflow the
  // exponential or raise the cost, so the damping has to carry the iteration to the minimum.
  Vec2 x(10.0, 3.0);
  Normal2 at_x;
  int iterations = 0;
  const LmOutcome sut =
      MinimiseLevenbergMarquardt(options, problem, Add, Anywhere, &x, &at_x, &iterations);
  ASSERT_EQ(sut, LmOutcome::kConverged) << "seed " << seed;
  EXPECT_NEAR(x[0], Exponential::kA, 1e-12) << "seed " << seed;
  EXPECT_NEAR(x[1], Exponential::kB, 1e-12) << "seed " << seed;
  EXPECT_LT(at_x.cost, 1e-24) << "seed " << seed;
  EXPECT_GT(iterations, 1);
  EXPECT_LT(iterations, options.max_iterations);
}

TEST(LevenbergMarquardt, StartAtTheMinimumConvergesInOneIterationAndAddsToTheCount) {
  const Exponential problem(7);
  Vec2 x(Exponential::kA, Exponential::kB);
  Normal2 at_x;
  int iterations = 5;  // a caller's running count: added to, not reset
  const LmOutcome sut =
      MinimiseLevenbergMarquardt(LmOptions{}, problem, Add, Anywhere, &x, &at_x, &iterations);
  EXPECT_EQ(sut, LmOutcome::kConverged);
  EXPECT_EQ(iterations, 6);
  EXPECT_EQ(x, Vec2(Exponential::kA, Exponential::kB));
}

// The normal equations claim a descent along +x, but the cost rises in every direction: no step,
// however damped, is accepted. lambda goes 0, 1e-6, ..., 1e8 (16 steps tried) and the start is a
// minimum within rounding.
TEST(LevenbergMarquardt, StopsAsConvergedAtTheStartWhenNoDampingFindsDescent) {
  const auto evaluate = [](const Vec2& x, Normal2* out) {
    out->h = Mat2::Identity();
    out->g = Vec2(-1.0, 0.0);
    out->cost = x.isZero() ? 1.0 : 1.0 + 1e-12;
    return true;
  };
  Vec2 x = Vec2::Zero();
  Normal2 at_x;
  int iterations = 0;
  const LmOutcome sut =
      MinimiseLevenbergMarquardt(LmOptions{}, evaluate, Add, Anywhere, &x, &at_x, &iterations);
  EXPECT_EQ(sut, LmOutcome::kConverged);
  EXPECT_EQ(iterations, 16);
  EXPECT_EQ(x, Vec2::Zero());
  EXPECT_EQ(at_x.cost, 1.0);
}

TEST(LevenbergMarquardt, RejectsTrialsOutsideThePriorAndThoseItCannotEvaluate) {
  const Exponential problem(11);
  const Vec2 start(1.0, -1.0);
  for (const bool outside : {true, false}) {
    const auto admissible = [&](const Vec2& x) { return !outside || x == start; };
    const auto evaluate = [&](const Vec2& x, Normal2* out) {
      return problem(x, out) && (outside || x == start);
    };
    Vec2 x = start;
    Normal2 at_x;
    int iterations = 0;
    const LmOutcome sut =
        MinimiseLevenbergMarquardt(LmOptions{}, evaluate, Add, admissible, &x, &at_x, &iterations);
    EXPECT_EQ(sut, LmOutcome::kConverged) << (outside ? "outside the prior" : "not evaluable");
    EXPECT_EQ(iterations, 16);
    EXPECT_EQ(x, start);
  }
}

TEST(LevenbergMarquardt, AStartThatCannotBeEvaluatedDiverges) {
  Vec2 x = Vec2::Zero();
  Normal2 at_x;
  int iterations = 0;
  const LmOutcome sut = MinimiseLevenbergMarquardt(
      LmOptions{}, [](const Vec2&, Normal2*) { return false; }, Add, Anywhere, &x, &at_x,
      &iterations);
  EXPECT_EQ(sut, LmOutcome::kDiverged);
  EXPECT_EQ(iterations, 0);
}

// A cost without a minimum (c = -x0 with unit curvature claimed): every step is accepted and
// lowers it by 1, so the iteration cap is reached.
TEST(LevenbergMarquardt, ReportsDivergenceAfterMaxIterationsOfSteadyDescent) {
  const auto evaluate = [](const Vec2& x, Normal2* out) {
    out->h = Mat2::Identity();
    out->g = Vec2(-1.0, 0.0);
    out->cost = -x[0];
    return true;
  };
  LmOptions options;
  options.max_iterations = 7;
  Vec2 x = Vec2::Zero();
  Normal2 at_x;
  int iterations = 0;
  const LmOutcome sut =
      MinimiseLevenbergMarquardt(options, evaluate, Add, Anywhere, &x, &at_x, &iterations);
  EXPECT_EQ(sut, LmOutcome::kDiverged);
  EXPECT_EQ(iterations, 7);
  EXPECT_EQ(x, Vec2(7.0, 0.0));
}

// The second parameter enters no residual: its column of H is exactly zero. The first is still
// fitted, the second keeps its start.
TEST(LevenbergMarquardt, LeavesAParameterWithoutInformationAtItsStart) {
  const auto evaluate = [](const Vec2& x, Normal2* out) {
    const double r = x[0] - 3.0;
    out->h << 1.0, 0.0, 0.0, 0.0;
    out->g = Vec2(r, 0.0);
    out->cost = r * r;
    return true;
  };
  Vec2 x(0.0, 0.25);
  Normal2 at_x;
  int iterations = 0;
  const LmOutcome sut =
      MinimiseLevenbergMarquardt(LmOptions{}, evaluate, Add, Anywhere, &x, &at_x, &iterations);
  EXPECT_EQ(sut, LmOutcome::kConverged);
  EXPECT_EQ(x, Vec2(3.0, 0.25));
}

}  // namespace
}  // namespace goniobias::core
