// Triple solver: the corrected cubic (docs/method.md, the corrected cubic), its roots, and their
// delta-method sigma.
#include "goniobias/core/triple.h"

#include <algorithm>
#include <cmath>

#include "goniobias/core/cubic.h"
#include "internal/cubic.h"
#include "internal/triple.h"

namespace goniobias::core {

using internal::CubicCoefficients;
using internal::kMaxAbsBetaRad;
using internal::kMinAlphaSeparationSin;
using internal::TripleCubic;

namespace {

// The three alpha weights w_n of F(S) = sum_n w_n tan(beta_n - S).
std::array<double, 3> Weights(const Sample& i, const Sample& j, const Sample& k) {
  return {std::sin(j.alpha_rad - k.alpha_rad), std::sin(k.alpha_rad - i.alpha_rad),
          std::sin(i.alpha_rad - j.alpha_rad)};
}

// Relative size below which all four coefficients count as zero: F(S) vanishes identically
// (e.g. two alphas equal and their betas equal). Far above rounding (~1e-16), far below signal.
constexpr double kVanishingCubicRelTol = 1e-13;

}  // namespace

CubicCoefficients internal::TripleCubic(const Sample& i, const Sample& j, const Sample& k) {
  const std::array<double, 3> w = Weights(i, j, k);
  const std::array<double, 3> b = {std::tan(i.beta_rad), std::tan(j.beta_rad),
                                   std::tan(k.beta_rad)};
  const double d = b[0] * b[1] * b[2];
  CubicCoefficients c;
  for (int n = 0; n < 3; ++n) {
    const double p = b[n];
    const double q = b[(n + 1) % 3];
    const double r = b[(n + 2) % 3];
    c.a0 += w[n] * p;
    c.a1 += w[n] * (p * (q + r) - 1.0);
    c.a2 += w[n] * (d - (q + r));
    c.a3 += w[n] * (-q * r);
  }
  return c;
}

double internal::TripleResidual(const Sample& i, const Sample& j, const Sample& k,
                                double s_beta_rad) {
  const std::array<double, 3> w = Weights(i, j, k);
  return w[0] * std::tan(i.beta_rad - s_beta_rad) + w[1] * std::tan(j.beta_rad - s_beta_rad) +
         w[2] * std::tan(k.beta_rad - s_beta_rad);
}

Result<TripleRoots> SolveTriple(const Sample& i, const Sample& j, const Sample& k,
                                const TripleOptions& options) {
  const Sample* s[3] = {&i, &j, &k};
  for (int n = 0; n < 3; ++n) {
    if (const Status check = CheckSample(*s[n]); !check) return Error{check.error().code, n};
    if (std::abs(s[n]->beta_rad) > kMaxAbsBetaRad) return Error{ErrorCode::kDegenerateGeometry, n};
  }
  const std::array<double, 3> w = Weights(i, j, k);
  for (int n = 0; n < 3; ++n) {
    if (std::abs(w[n]) < kMinAlphaSeparationSin) return Error{ErrorCode::kDegenerateGeometry, -1};
  }
  const CubicCoefficients c = TripleCubic(i, j, k);
  const double scale = std::abs(w[0]) + std::abs(w[1]) + std::abs(w[2]);
  if (std::max({std::abs(c.a3), std::abs(c.a2), std::abs(c.a1), std::abs(c.a0)}) <
      kVanishingCubicRelTol * scale) {
    return Error{ErrorCode::kDegenerateGeometry, -1};
  }
  // The linearised solution (19), -A0/A1, lies near the true root: start there.
  const CubicRoots roots = internal::SolveRealCubicNear(c.a3, c.a2, c.a1, c.a0, -c.a0 / c.a1);
  // Roots far outside the bound are dropped before the (costly) arctangent; the bound is < 90 deg,
  // so |t| <= tan(bound) * (1 + 1e-12) keeps every root that might be inside.
  const double t_limit =
      std::tan(std::min(options.max_abs_bias_rad, kPi / 2.0 - 1e-9)) * (1.0 + 1e-12);
  TripleRoots out;
  for (int r = 0; r < roots.count; ++r) {
    if (!(std::abs(roots.x[r]) <= t_limit)) continue;
    const double s_rad = std::atan(roots.x[r]);
    if (std::abs(s_rad) > options.max_abs_bias_rad) continue;
    bool corrected_ok = true;  // a corrected beta must stay strictly inside (-90, 90) deg
    for (const Sample* p : s) corrected_ok &= std::abs(p->beta_rad - s_rad) < kMaxAbsBetaRad;
    if (!corrected_ok) continue;
    if (out.count > 0 && s_rad == out.s_beta_rad[out.count - 1]) continue;  // double root
    out.s_beta_rad[out.count++] = s_rad;
  }
  if (out.count == 0) return Error{ErrorCode::kNoRootInBound, -1};
  return out;
}

TripleSensitivity TripleSigma(const Sample& i, const Sample& j, const Sample& k,
                              double s_beta_rad) {
  const std::array<double, 3> w = Weights(i, j, k);
  const Sample* s[3] = {&i, &j, &k};
  std::array<double, 3> u{};
  std::array<double, 3> sec2{};
  double df_ds = 0.0;
  for (int n = 0; n < 3; ++n) {
    u[n] = std::tan(s[n]->beta_rad - s_beta_rad);
    sec2[n] = 1.0 + u[n] * u[n];
    df_ds -= w[n] * sec2[n];
  }
  TripleSensitivity out;
  double var = 0.0;
  for (int n = 0; n < 3; ++n) {
    const int p = (n + 1) % 3;  // next
    const int q = (n + 2) % 3;  // previous
    // alpha_n enters w_p = sin(alpha_q - alpha_n) and w_q = sin(alpha_n - alpha_p).
    const double df_dalpha = -u[p] * std::cos(s[q]->alpha_rad - s[n]->alpha_rad) +
                             u[q] * std::cos(s[n]->alpha_rad - s[p]->alpha_rad);
    const double df_dbeta = w[n] * sec2[n];
    out.ds_dm[2 * n] = -df_dbeta / df_ds;
    out.ds_dm[2 * n + 1] = -df_dalpha / df_ds;
    var +=
        out.ds_dm[2 * n] * out.ds_dm[2 * n] * s[n]->sigma_beta_rad * s[n]->sigma_beta_rad +
        out.ds_dm[2 * n + 1] * out.ds_dm[2 * n + 1] * s[n]->sigma_alpha_rad * s[n]->sigma_alpha_rad;
  }
  out.sigma_rad = std::sqrt(var);
  return out;
}

namespace internal::paper {

std::optional<double> ClosedFormSBetaRad(const CubicCoefficients& c) {
  if (c.a3 == 0.0) return std::nullopt;
  // Canonical form (11)-(13): v^3 + 3 A1~ v + 2 A0~ = 0, v = tan S + A2 / (3 A3).
  const double a0t = (2.0 * c.a2 * c.a2 * c.a2 / (27.0 * c.a3 * c.a3 * c.a3) -
                      c.a2 * c.a1 / (3.0 * c.a3 * c.a3) + c.a0 / c.a3) /
                     2.0;
  const double a1t = (3.0 * c.a3 * c.a1 - c.a2 * c.a2) / (9.0 * c.a3 * c.a3);
  const double disc = a0t * a0t + a1t * a1t * a1t;
  if (!(disc > 0.0) || a1t == 0.0) return std::nullopt;
  const double rho = -c.a2 / (3.0 * c.a3);
  const double q = std::copysign(std::sqrt(std::abs(a1t)), a0t);  // sign of Q = sign of A0~
  const double ratio = a0t / (q * q * q);
  double t = 0.0;
  if (a1t < 0.0) {  // case 1, (14): ch(gamma) = A0~ / Q^3, so gamma = arch (the paper's arsh is a
                    // misprint)
    t = -2.0 * q * std::cosh(std::acosh(ratio) / 3.0) + rho;
  } else {  // case 2, (15)
    t = -2.0 * q * std::sinh(std::asinh(ratio) / 3.0) + rho;
  }
  return std::atan(t);
}

double LinearisedSBetaRad(const CubicCoefficients& c) { return std::atan(-c.a0 / c.a1); }

}  // namespace internal::paper
}  // namespace goniobias::core
