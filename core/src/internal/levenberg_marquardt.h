// The Levenberg-Marquardt iteration of core's least-squares fits: the planar and the
// drifting-plane fits (fit.cc, fit_drift.cc; docs/method.md §5.5) and the two-sensor fit
// (two_sensor.cc; docs/method.md §9.1). A problem brings its model (the normal equations at a
// state, how a step moves the state, which states its prior admits); the damping and the stopping
// rule are this file's (docs/method.md §5.7), the same for every fit.
//
// The cost c(x) is chi2 = sum r^2 (or the Huber loss by iteratively reweighted least squares) with
// the Gauss-Newton model c(x + d) ~ c(x) + 2 g.d + d^T H d about x, H = J^T J, g = J^T r. One
// iteration at x:
//   1. d_gn = -H^-1 g by LDLT. H not factorisable or d_gn not finite: kDiverged. The decrease the
//      model predicts for the full step, -g.d_gn = g^T H^-1 g, below min_cost_decrease:
//      kConverged (no descent the data could tell from zero is left).
//   2. The step is d_gn while lambda = 0, else the solution of (H + lambda diag(H)) d = -g:
//      Marquardt's damping relative to the diagonal, so it does not depend on the parameters'
//      units (the two-sensor fit mixes radians and metres; its diagonal spans ~1e9).
//   3. The trial state is accepted when the problem admits it, can evaluate it, and its cost is
//      not above c(x). Accepted: kConverged when the cost fell by less than min_cost_decrease (a
//      nearly flat valley, where Gauss-Newton creeps), else lambda / 10 (0 once below
//      10 kLmLambdaStart). Rejected: lambda = kLmLambdaStart from 0, else lambda x 10; above
//      kLmLambdaMax, kConverged (no damping finds descent: a minimum within rounding).
// Every step tried, accepted or not, is one iteration; max_iterations of them without convergence
// is kDiverged. lambda starts at 0 because core's fits start close (the triples, a triangulated
// line): the undamped step is accepted nearly always, and an undamped iteration factorises H once.
// An exactly zero column of H (a parameter no sample informs) is no failure: Eigen's LDLT leaves
// its step at 0, and the covariance step of the fit reports the singular information.
//
// Internal to core (the fits' sources and their tests). Header-only: the problems' matrices
// are fixed-size or of fixed capacity, so an iteration never allocates.
#pragma once

#include <Eigen/Cholesky>
#include <cstdint>
#include <utility>

namespace goniobias::core::internal {

// Damping: the first value after a rejected undamped step, and the give-up value. 1e-6 barely
// changes a step; 1e8 makes it a gradient step 1e-8 times the Gauss-Newton length, so a cost that
// still does not fall is at its minimum to rounding.
inline constexpr double kLmLambdaStart = 1e-6;
inline constexpr double kLmLambdaMax = 1e8;

enum class LmOutcome : std::uint8_t { kConverged, kDiverged };

struct LmOptions {
  int max_iterations = 50;          // steps tried, accepted or not
  double min_cost_decrease = 1e-9;  // predicted or achieved decrease of the cost that is "none"
};

// Minimises the problem's cost from *x, with the linear algebra left to the problem: for fits
// whose H is too large to factorise densely (the pointing model's block-arrow matrix, solved by
// eliminating each pass's block, docs/method.md §10.3). `solve(normal, lambda, &delta)` writes the
// solution of (H + lambda diag(H)) delta = -g and returns false when that system cannot be
// solved; `predicted(normal, delta)` returns -g.delta. Everything else (damping, stopping,
// iterations) is the rule above, unchanged.
template <typename State, typename Normal, typename Delta, typename SolveFn, typename PredictedFn,
          typename EvaluateFn, typename StepFn, typename AdmissibleFn>
LmOutcome MinimiseLevenbergMarquardtWith(const LmOptions& options, SolveFn solve,
                                         PredictedFn predicted, EvaluateFn evaluate, StepFn step,
                                         AdmissibleFn admissible, State* x, Normal* at_x,
                                         Delta* scratch_gn, Delta* scratch_delta, int* iterations) {
  if (!evaluate(*x, at_x)) return LmOutcome::kDiverged;
  Normal trial_normal;
  double lambda = 0.0;
  for (int it = 0; it < options.max_iterations; ++it) {
    ++*iterations;
    if (!solve(*at_x, 0.0, scratch_gn)) return LmOutcome::kDiverged;
    if (predicted(*at_x, *scratch_gn) < options.min_cost_decrease) return LmOutcome::kConverged;
    const Delta* delta = scratch_gn;
    if (lambda > 0.0) {
      if (!solve(*at_x, lambda, scratch_delta)) return LmOutcome::kDiverged;
      delta = scratch_delta;
    }
    const State trial = step(*x, *delta);
    if (admissible(trial) && evaluate(trial, &trial_normal) && trial_normal.cost <= at_x->cost) {
      const double decrease = at_x->cost - trial_normal.cost;
      *x = trial;
      std::swap(*at_x, trial_normal);
      if (decrease < options.min_cost_decrease) return LmOutcome::kConverged;
      lambda = lambda < kLmLambdaStart * 10.0 ? 0.0 : lambda / 10.0;
      continue;
    }
    lambda = lambda == 0.0 ? kLmLambdaStart : lambda * 10.0;
    if (lambda > kLmLambdaMax) return LmOutcome::kConverged;
  }
  return LmOutcome::kDiverged;
}

// Minimises the problem's cost from *x. Normal has members h (the matrix H), g (the vector g) and
// cost (c); `evaluate(state, &normal)` fills them at a state and returns false when the model
// cannot be evaluated there (the start: kDiverged; a trial: rejected). `step(state, d)` returns
// the state moved by d; `admissible(state)` rejects trial states outside the prior (the start is
// not checked). On return *x is the last accepted state and *at_x its normal equations; the
// iterations run are added to *iterations. H is factorised densely (LDLT). Never allocates (Eigen
// fixed-size or fixed-capacity types); thread-safe when the callables are.
template <typename State, typename Normal, typename EvaluateFn, typename StepFn,
          typename AdmissibleFn>
LmOutcome MinimiseLevenbergMarquardt(const LmOptions& options, EvaluateFn evaluate, StepFn step,
                                     AdmissibleFn admissible, State* x, Normal* at_x,
                                     int* iterations) {
  using Matrix = decltype(Normal::h);
  using Vector = decltype(Normal::g);
  const auto solve = [](const Normal& normal, double lambda, Vector* delta) {
    if (lambda == 0.0) {
      const Eigen::LDLT<Matrix> ldlt(normal.h);
      if (ldlt.info() != Eigen::Success) return false;
      *delta = -ldlt.solve(normal.g);
      return delta->allFinite();
    }
    Matrix damped = normal.h;
    damped.diagonal() *= 1.0 + lambda;
    *delta = -damped.ldlt().solve(normal.g);
    return true;
  };
  const auto predicted = [](const Normal& normal, const Vector& delta) {
    return -normal.g.dot(delta);
  };
  Vector gn, damped_delta;
  return MinimiseLevenbergMarquardtWith(options, solve, predicted, evaluate, step, admissible, x,
                                        at_x, &gn, &damped_delta, iterations);
}

}  // namespace goniobias::core::internal
