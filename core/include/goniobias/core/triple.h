// The paper's estimator: three samples of one great circle fix S_beta through a cubic.
//
// Three directions are coplanar with the origin iff (docs/method.md, the corrected cubic)
//   F(S) = w_i tan(beta_i - S) + w_j tan(beta_j - S) + w_k tan(beta_k - S) = 0,
//   w_i = sin(alpha_j - alpha_k), w_j = sin(alpha_k - alpha_i), w_k = sin(alpha_i - alpha_j),
// with beta, alpha the measured angles. Only differences of alpha enter, so S_alpha drops out.
// With t = tan(S), b_n = tan(beta_n), tan(beta_n - S) = (b_n - t) / (1 + b_n t); multiplying by the
// three denominators gives A3 t^3 + A2 t^2 + A1 t + A0 = 0 where, for the term of sample n with
// paired value p = b_n and the other two q, r (d = b_i b_j b_k):
//   A0 += w_n p,  A1 += w_n (p (q + r) - 1),  A2 += w_n (d - (q + r)),  A3 += w_n (-q r).
// This is the paper's (7)-(10) with its two misprints in (9) corrected (docs/method.md, the
// corrected cubic). The coefficients themselves, the residual F(S) and the paper's closed forms
// (kept as cross-checks) are internal: core/src/internal/triple.h.
#pragma once

#include <array>

#include "goniobias/core/types.h"

namespace goniobias::core {

struct TripleOptions {
  double max_abs_bias_rad = 5.0 * kDegToRad;  // prior bound on |S_beta|; roots outside are dropped
};

// The real roots of one triple within the prior bound, as S_beta in radians, ascending.
struct TripleRoots {
  std::array<double, 3> s_beta_rad{};
  int count = 0;
};

// Solves one triple. Errors: kNonFinite / kBetaOutOfRange (sample_index 0..2 within the triple),
// kDegenerateGeometry (two alphas coincide mod 180 deg, |beta| near 90 deg, or the cubic vanishes
// identically), kNoRootInBound. A root that would put a corrected beta at +-90 deg is dropped.
// Thread-safe, never allocates.
Result<TripleRoots> SolveTriple(const Sample& i, const Sample& j, const Sample& k,
                                const TripleOptions& options = {});

// First-order sensitivity of the root S of one triple to its six raw angles, by the implicit
// function theorem on F(S, m) = 0: dS/dm = -(dF/dm) / (dF/dS) (docs/method.md, triple
// uncertainty). Order of the gradient: beta_i, alpha_i, beta_j, alpha_j, beta_k, alpha_k.
// sigma_rad uses the samples' sigma_beta_rad / sigma_alpha_rad (independent noises). Non-finite
// when dF/dS = 0. Thread-safe, never allocates.
struct TripleSensitivity {
  std::array<double, 6> ds_dm{};
  double sigma_rad = 0.0;
};
TripleSensitivity TripleSigma(const Sample& i, const Sample& j, const Sample& k, double s_beta_rad);

}  // namespace goniobias::core
