// A sensor's pointing model: the terms of an alt-az mount's pointing error that vary with
// elevation, beside the constant S_beta, and their fit from the sensor's passes alone
// (docs/method.md §10).
//
// Terms (measured - true; beta = elevation, alpha = azimuth; the classical angle form, then the
// form used here):
//   s_beta        S          beta:  S                  the elevation zero (today's S_beta)
//   refraction    R          beta:  R cot(beta)        the atmosphere's model left unapplied
//   flexure       F          beta:  F cos(beta)        the tube's gravitational sag
//   collimation   C          alpha: C sec(beta)        optical axis not square to the el. axis
//   axis_skew     N          alpha: N tan(beta)        el. axis not square to the az. axis
// The two azimuth terms diverge at the zenith in angle form, but they are an offset on the sky of
// x = C + N sin(beta) across the elevation direction, which is bounded. So the model is defined
// in that vector form: from a measured direction (beta_hat, alpha_hat),
//   beta_m = beta_hat - (S + R cot(beta_hat) + F cos(beta_hat)),
//   u      = cos(x) u(beta_m, alpha_hat) - sin(x) e_alpha(alpha_hat),  x = C + N sin(beta_hat),
// with u(b, a) = (cos b cos a, cos b sin a, sin b) and e_alpha(a) = (-sin a, cos a, 0). To first
// order in the terms this is the angle form; it stays finite at the zenith. Every term is a
// coefficient in radians and the model is linear in them.
//
// Rotations of the sensor frame (the azimuth zero S_alpha, the two azimuth-axis tilt terms) map
// every great circle to a great circle, so one sensor's passes cannot see them: they are not
// terms of this model (docs/method.md §10.2). A second sensor at a known position makes S_alpha
// observable (two_sensor.h).
//
// The fit: each pass's samples lie on a great circle through the sensor once corrected; the
// unknowns are the active terms theta and one plane normal per pass (a nuisance). The Sampson
// residual of every sample is minimised by Levenberg-Marquardt over the block-arrow normal
// matrix, each pass's 2x2 block eliminated (a Schur complement), so a fit over P passes costs
// O(samples) + O(P k^2) per iteration (k terms). Its covariance is the inverse of the reduced
// matrix: the Cramer-Rao bound with every plane marginalised (tests/core/pointing_model_test.cc,
// Monte Carlo). Terms that the passes cannot separate are held at zero and named; a candidate
// term is added only when a likelihood-ratio test at a stated false-alarm rate asks for it.
//
// Only for alt-az sensors (beta = elevation > 0): refraction and the azimuth terms have no
// meaning for a declination axis. The default, s_beta alone, is the model every other part of
// core estimates.
//
// Thread safety: every function is pure and thread-safe. The fit allocates (vectors per pass).
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

enum class PointingTerm : std::uint8_t {
  kSBeta,
  kRefraction,
  kFlexure,
  kCollimation,
  kAxisSkew,
};
inline constexpr int kPointingTermCount = 5;
constexpr std::string_view ToString(PointingTerm t) {
  switch (t) {
    case PointingTerm::kSBeta:
      return "s_beta";
    case PointingTerm::kRefraction:
      return "refraction";
    case PointingTerm::kFlexure:
      return "flexure";
    case PointingTerm::kCollimation:
      return "collimation";
    case PointingTerm::kAxisSkew:
      return "axis_skew";
  }
  return "unknown";
}

// The term of a stable name (ToString), if any.
constexpr std::optional<PointingTerm> PointingTermFromName(std::string_view name) {
  for (int i = 0; i < kPointingTermCount; ++i) {
    if (ToString(static_cast<PointingTerm>(i)) == name) return static_cast<PointingTerm>(i);
  }
  return std::nullopt;
}

// A set of terms as a bit mask (bit i = PointingTerm(i)).
class PointingTermSet {
 public:
  constexpr PointingTermSet() = default;
  constexpr PointingTermSet(std::initializer_list<PointingTerm> terms) {
    for (const PointingTerm t : terms) bits_ |= Bit(t);
  }
  static constexpr PointingTermSet All() {
    PointingTermSet s;
    s.bits_ = (1u << kPointingTermCount) - 1u;
    return s;
  }
  [[nodiscard]] constexpr bool Has(PointingTerm t) const { return (bits_ & Bit(t)) != 0; }
  constexpr void Add(PointingTerm t) { bits_ |= Bit(t); }
  constexpr void Remove(PointingTerm t) { bits_ &= ~Bit(t); }
  [[nodiscard]] constexpr int Count() const {
    int n = 0;
    for (int i = 0; i < kPointingTermCount; ++i) n += (bits_ >> i) & 1u;
    return n;
  }
  [[nodiscard]] constexpr std::uint32_t bits() const { return bits_; }
  constexpr bool operator==(const PointingTermSet&) const = default;

 private:
  static constexpr std::uint32_t Bit(PointingTerm t) { return 1u << static_cast<int>(t); }
  std::uint32_t bits_ = 0;
};

// The coefficients, radians, indexed by PointingTerm. Zero: no pointing error.
struct PointingTerms {
  std::array<double, kPointingTermCount> rad{};
  [[nodiscard]] double operator[](PointingTerm t) const { return rad[static_cast<int>(t)]; }
  double& operator[](PointingTerm t) { return rad[static_cast<int>(t)]; }
};

// The elevation shift S + R cot(beta) + F cos(beta) and the cross-elevation offset
// C + N sin(beta) at the measured elevation beta_hat. Precondition: beta_hat in (0, pi/2].
struct PointingOffsets {
  double elevation_rad = 0.0;
  double cross_elevation_rad = 0.0;
};
PointingOffsets PointingOffsetsAt(const PointingTerms& terms, double beta_hat_rad);

// The true direction of a measured one (the model above), as (beta, alpha) with alpha normalised.
// Precondition: beta_hat in (0, pi/2]. Never allocates.
struct PointingDirection {
  double beta_rad = 0.0;
  double alpha_rad = 0.0;
};
PointingDirection CorrectPointing(const PointingTerms& terms, double beta_hat_rad,
                                  double alpha_hat_rad);

// What the sensor reports for a true direction: the inverse of CorrectPointing, by Newton's
// method on the measured angles (converges to rounding in a few steps for terms of arcminutes).
// For simulators and tests. Precondition: beta in (0, pi/2). Never allocates.
PointingDirection ApplyPointing(const PointingTerms& terms, double beta_rad, double alpha_rad);

struct PointingFitConfig {
  // Estimated whenever the passes can separate them (held at zero and named otherwise).
  PointingTermSet terms = {PointingTerm::kSBeta};
  // Tested one by one, the most significant first, and added when the likelihood-ratio test
  // (chi-square(1) on the drop of the residual chi-square) rejects "the term is zero" at
  // selection_false_alarm.
  PointingTermSet candidates;
  double selection_false_alarm = 1e-3;
  // A term whose variance the others inflate beyond this (1 / (1 - R^2) of it against the rest)
  // is not separable from them; it is held, the last-listed term first.
  double max_variance_inflation = 1e4;
  // A term whose bound is above this is held too: it is observable in principle, not in fact.
  double max_sigma_rad = 600.0 * kArcsecToRad;
  // Per-term significance test (two-sided, on theta / sigma).
  double significance_false_alarm = 1e-3;
  // Goodness of fit: the residual chi-square against its chi-square(dof) quantile.
  double misfit_false_alarm = 1e-3;
  int max_iterations = 50;
  // A pass with fewer samples than this is left out (its plane takes two of them).
  int min_samples_per_pass = 5;
  // When refraction is fitted or a candidate, samples below this elevation are left out, in
  // every fit of the selection alike: R cot(beta) is steep there, so the noise of beta_hat
  // reaches the corrected direction amplified by 1 + R csc^2(beta) (9x at 0.2 deg for R = 20"),
  // which the Sampson weight does not carry, and the real atmosphere leaves the cot(beta) form
  // below a few degrees anyway. 5 deg keeps the amplification near 1 % for R of tens of arcsec.
  double min_refraction_elevation_rad = 5.0 * kDegToRad;
};

enum class TermState : std::uint8_t {
  kEstimated,           // fitted; value and sigma hold
  kHeldUnobservable,    // configured, but the passes cannot separate it: held at zero
  kHeldNotSignificant,  // a candidate the selection test did not ask for: held at zero
  kNotModelled,         // neither configured nor a candidate
};
constexpr std::string_view ToString(TermState s) {
  switch (s) {
    case TermState::kEstimated:
      return "estimated";
    case TermState::kHeldUnobservable:
      return "held_unobservable";
    case TermState::kHeldNotSignificant:
      return "held_not_significant";
    case TermState::kNotModelled:
      return "not_modelled";
  }
  return "unknown";
}

enum class PointingFitStatus : std::uint8_t {
  kOk,            // converged; the residual chi-square is consistent with the noise
  kMisfit,        // converged, but the residuals exceed the noise: the model misses something
  kUnobservable,  // not even s_beta is separable (planes through the pole, too few passes)
  kFitDiverged,   // the iteration did not converge
  kTooFewPasses,  // no pass with min_samples_per_pass samples
};
constexpr std::string_view ToString(PointingFitStatus s) {
  switch (s) {
    case PointingFitStatus::kOk:
      return "ok";
    case PointingFitStatus::kMisfit:
      return "misfit";
    case PointingFitStatus::kUnobservable:
      return "unobservable";
    case PointingFitStatus::kFitDiverged:
      return "fit_diverged";
    case PointingFitStatus::kTooFewPasses:
      return "too_few_passes";
  }
  return "unknown";
}

struct PointingTermResult {
  TermState state = TermState::kNotModelled;
  double value_rad = 0.0;             // 0 when held
  double sigma_rad = kNaN;            // CRLB at the solution; NaN when held
  double z = kNaN;                    // value / sigma
  bool significant = false;           // |z| above the two-sided normal quantile
  double variance_inflation = kNaN;   // 1 / (1 - R^2) against the other estimated terms
  double selection_chi2_drop = kNaN;  // candidates: the drop of chi2 when it was tested
};

struct PointingFit {
  PointingFitStatus status = PointingFitStatus::kTooFewPasses;
  std::string_view reason;  // "" when ok
  PointingTerms terms;      // estimated values, zero where held
  std::array<PointingTermResult, kPointingTermCount> term;
  // Covariance and correlation of the estimated terms, in PointingTerm order of those estimated
  // (estimated_order[i] is the term of row i).
  std::vector<PointingTerm> estimated_order;
  std::vector<double> covariance_rad2;  // row-major, n x n
  std::vector<double> correlation;      // row-major, n x n
  // The reduced Fisher matrix's eigenvalues relative to its largest, on the correlation scale
  // (ascending): the smallest says how close the estimated set is to a degenerate one.
  std::vector<double> relative_eigenvalues;
  double chi2 = kNaN;
  std::int64_t dof = 0;
  double chi2_threshold = kNaN;  // upper quantile of chi-square(dof) at misfit_false_alarm
  int passes_used = 0;
  std::int64_t samples_used = 0;
  // At a pole, at or below the horizon with an alt-az term modelled, or below
  // min_refraction_elevation_rad with refraction modelled.
  std::int64_t samples_left_out = 0;
  int iterations = 0;
  // Each used pass's fitted plane normal (unit, in the corrected frame), in input order; passes
  // left out are absent (pass_used[i] says which).
  std::vector<std::array<double, 3>> normals;
  std::vector<bool> pass_used;
};

// The model's fit over a sensor's passes (each a span of its samples or bins: valid, sigmas > 0;
// samples outside the model's range are left out and counted). The configured terms are fitted;
// terms the passes cannot separate are held (the last in PointingTerm order first) and the fit
// repeated; then candidates are added by the selection test. Allocates.
PointingFit FitPointingModel(std::span<const std::span<const Sample>> passes,
                             const PointingFitConfig& config = {});

}  // namespace goniobias::core
