// Statistics for the model-validity checks of the estimator (docs/method.md, validity tests):
// chi-square and normal quantiles for the residual test, the likelihood-ratio test and the
// drift-shift test, and the change-point search that splits a window at a manoeuvre. Only
// core's sources (the estimator's stages) and tests use them.
#pragma once

#include <Eigen/Core>
#include <span>

#include "goniobias/core/types.h"

namespace goniobias::core::internal {

// Upper quantile q with P(chi2(dof) > q) = p. Preconditions: dof >= 1, 0 < p < 1. Closed forms for
// dof = 1 (the square of the normal quantile of p / 2) and dof = 2 (-2 ln p); above, Boost.Math's
// inverse regularised incomplete gamma, 2 gamma_q_inv(dof / 2, p), in double precision (within
// 1e-15 relative of the long-double evaluation over dof 1..1e5, p 1e-12..0.5; tested). No global
// state (thread-safe), never throws, never allocates.
double ChiSquareUpperQuantile(int dof, double p);

// Standard normal upper quantile z with P(Z > z) = p: sqrt(2) erfc_inv(2 p) (Boost.Math).
// Precondition: 0 < p < 1. Thread-safe, never throws, never allocates.
double NormalUpperQuantile(double p);

struct ChangePoint {
  int split = -1;            // index of the first sample of the second segment; -1: none
  double misfit_drop = 0.0;  // algebraic chi2 of one plane minus that of the two segments
};

// Where the plane changes. For the corrected directions u_n = u(beta_n - S, alpha_n) weighted by
// their Sampson weights at `normal` (the one-plane fit), the chi2 of the best plane through the
// origin of a segment is the smallest eigenvalue of its weighted scatter sum u u^T / w^2; the
// split minimising left + right is returned (both sides keep >= min_segment samples; none when
// min_segment < 3 or the window is shorter than two segments). O(N) plus one 3x3 eigenvalue
// problem per candidate (every max(1, N / 128)-th index). Preconditions: sigmas > 0, normal not
// zero. Never allocates.
ChangePoint FindPlaneChangePoint(std::span<const Sample> samples, double s_beta_rad,
                                 const Eigen::Vector3d& normal, int min_segment);

}  // namespace goniobias::core::internal
