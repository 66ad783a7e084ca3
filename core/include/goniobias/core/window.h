// The paper's method over a window of N samples: many triples, combined robustly and honestly.
//
// 1. Triples are chosen spread along the track: with the samples in time order and m = N / 3,
//    triple r is (r, r + m, r + 2m), so each spans the arc and no two share a sample.
// 2. Each triple yields every real root within the prior bound. The true root is common to all
//    triples, spurious roots move from triple to triple (docs/method.md, roots): a consensus value
//    is the median of the single-root triples (or of all roots when none is single), and a
//    multi-root triple keeps the root nearest to it.
// 3. Outlying triples are rejected by ordered selection (the paper's ref. [8]): a triple whose
//    root is further than `outlier_threshold` combined sigmas from the median is dropped.
// 4. The survivors are combined by inverse-variance weights from their delta-method sigmas
//    (evaluated at the consensus value, so noise in a triple's own root does not steer its
//    weight). The combined sigma is the delta method applied to the combination itself, over
//    every raw sample, so triples that share samples are accounted for (docs/method.md, the fit
//    and CRLB: the naive independent-triples formula was 13x overconfident in one test).
#pragma once

#include <span>

#include "goniobias/core/types.h"

namespace goniobias::core {

struct WindowOptions {
  double max_abs_bias_rad = 5.0 * kDegToRad;  // prior bound on |S_beta|
  double outlier_threshold = 4.0;             // in combined sigmas (triple sigma and spread)
  int max_triples = 1024;                     // cap on triples examined per window
};

struct TripleWindowEstimate {
  double s_beta_rad = 0.0;
  double sigma_s_beta_rad = 0.0;
  int n_samples = 0;             // samples given
  int n_triples = 0;             // triples examined
  int n_triples_used = 0;        // combined into the estimate
  int n_triples_rejected = 0;    // dropped as outliers
  int n_triples_degenerate = 0;  // no usable geometry or no root within the bound
  int n_triples_ambiguous = 0;   // more than one root within the bound, settled by consensus
  // Consistency of the used triples (disjoint, hence independent): sum of (S_r - S)^2 / sigma_r^2
  // about the combined S, chi-square with chi2_dof = n_triples_used - 1 degrees of freedom when
  // the triples agree within their sigmas. Large when the window is not one plane.
  double chi2 = 0.0;
  int chi2_dof = 0;
};

// Estimates S_beta from the triples of a window. Preconditions (checked in debug builds): the
// samples are valid (CheckSample), in time order, with sigmas resolved (> 0). Errors:
// kTooFewSamples (N < 3), kDegenerateGeometry (no triple with usable geometry, e.g. all alphas
// equal mod 180 deg: a plane through the pole axis), kNoRootInBound (no triple has a root within
// the bound, and the alphas are not equal mod 180 deg within their noise: with noise, a plane
// through the pole axis is kDegenerateGeometry too); kDegenerateGeometry also when the combined
// sigma exceeds the prior bound (the data add nothing to the prior: unobservable). Thread-safe;
// allocates O(N) scratch.
Result<TripleWindowEstimate> EstimateByTriples(std::span<const Sample> samples,
                                               const WindowOptions& options = {});

}  // namespace goniobias::core
