// Statistics for the model-validity checks of the estimator (METHOD.md §6): chi-square quantiles
// for the residual test, the likelihood-ratio test and the drift-shift test, and the change-point
// search that splits a window at a manoeuvre.
#pragma once

#include <Eigen/Core>
#include <span>

#include "goniobias/core/types.h"

namespace goniobias::core {

// Upper quantile q with P(chi2(dof) > q) = p, 0 < p < 1, dof >= 1. Closed form for dof = 1, 2;
// above, Newton on the regularised incomplete gamma function from the Wilson-Hilferty start
// (~1e-12 relative). Never allocates.
double ChiSquareUpperQuantile(int dof, double p);

// Standard normal upper quantile z with P(Z > z) = p (Newton on erfc, ~1e-14). Never allocates.
double NormalUpperQuantile(double p);

struct ChangePoint {
  int split = -1;             // index of the first sample of the second segment; -1: none
  double misfit_drop = 0.0;   // algebraic chi2 of one plane minus that of the two segments
};

// Where the plane changes. For the corrected directions u_n = u(beta_n - S, alpha_n) weighted by
// their Sampson weights at `normal` (the one-plane fit), the chi2 of the best plane through the
// origin of a segment is the smallest eigenvalue of its weighted scatter sum u u^T / w^2; the
// split minimising left + right is returned (both sides keep >= min_segment samples). O(N) plus
// one 3x3 eigenvalue problem per candidate (every max(1, N / 128)-th index). Never allocates.
ChangePoint FindPlaneChangePoint(std::span<const Sample> samples, double s_beta_rad,
                                 const Eigen::Vector3d& normal, int min_segment);

}  // namespace goniobias::core
