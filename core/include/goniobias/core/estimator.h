// The estimation pipeline of one channel's window, as the CLI and the service both run it:
// validate -> triples (the paper's method, robust start) -> likelihood fit at the Cramer-Rao bound
// (docs/method.md, the fit and CRLB) -> model-validity and observability checks (docs/method.md,
// validity tests) -> one report.
//
// A report always carries a status. It is the outcome of the pipeline, not an error channel: the
// steps inside return Result<T> (result.h) and their ErrorCode becomes the report's status once,
// at the end. Numbers in a report whose status is an error are NaN; the adapters (JSON, DDS) must
// never publish them as numbers.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

#include "goniobias/core/fit.h"
#include "goniobias/core/types.h"
#include "goniobias/core/window.h"

namespace goniobias::core {

enum class EstimateStatus : std::uint8_t {
  kOk,                  // the estimate and its sigma can be used
  kWeakGeometry,        // estimated, but predicted sigma above the limit (short arc, equatorial...)
  kNonPlanar,           // residuals or the drifting-plane test reject the planar model
  kTooFewSamples,       // error: fewer than three usable samples
  kDegenerateGeometry,  // error: S_beta is unobservable (plane through the pole axis, ...)
  kNoRootInBound,       // error: no root within the prior bound
  kFitDiverged,         // error: the fit did not converge and no triple estimate exists
  // The values are stable (the DDS adapter maps them); new statuses are appended.
  kSegmented,       // the plane changed inside the window (manoeuvre): estimate from the latest
                    // planar segment only (n_samples < n_samples_window, see change_point_t_ns)
  kModelSensitive,  // planar model not rejected, but a plane turn as large as the configured
                    // prior (plane_turn_prior_rad) would move S by more than the noise does; the
                    // sigma includes that (consider) term
  kMultiPass,       // error: the samples span several passes (gaps in time, manoeuvres) whose
                    // estimates cannot be combined into one: no one-plane number (a channel's
                    // summary, `goniobias estimate`; docs/sensors.md)
};

constexpr std::string_view ToString(EstimateStatus s) {
  switch (s) {
    case EstimateStatus::kOk:
      return "ok";
    case EstimateStatus::kWeakGeometry:
      return "weak_geometry";
    case EstimateStatus::kNonPlanar:
      return "non_planar";
    case EstimateStatus::kTooFewSamples:
      return "too_few_samples";
    case EstimateStatus::kDegenerateGeometry:
      return "degenerate_geometry";
    case EstimateStatus::kNoRootInBound:
      return "no_root_in_bound";
    case EstimateStatus::kFitDiverged:
      return "fit_diverged";
    case EstimateStatus::kSegmented:
      return "segmented";
    case EstimateStatus::kModelSensitive:
      return "model_sensitive";
    case EstimateStatus::kMultiPass:
      return "multi_pass";
  }
  return "unknown";
}

// True when the report carries usable numbers (possibly flagged).
constexpr bool HasEstimate(EstimateStatus s) {
  return s == EstimateStatus::kOk || s == EstimateStatus::kWeakGeometry ||
         s == EstimateStatus::kNonPlanar || s == EstimateStatus::kSegmented ||
         s == EstimateStatus::kModelSensitive;
}

enum class EstimateMethod : std::uint8_t { kNone, kTriples, kFit };
constexpr std::string_view ToString(EstimateMethod m) {
  switch (m) {
    case EstimateMethod::kNone:
      return "none";
    case EstimateMethod::kTriples:
      return "triples";
    case EstimateMethod::kFit:
      return "ml_fit";
  }
  return "unknown";
}

// Where the noise level of the reported sigma comes from (docs/method.md, noise level from the
// residuals). The values are stable (the DDS adapter maps them).
enum class SigmaSource : std::uint8_t {
  kDeclared,   // the samples' sigmas are the noise: sigma is the Cramer-Rao bound they give
  kResiduals,  // the samples' sigmas are placeholder weights: the noise is estimated from the
               // residuals per axis and the reported sigma is scaled by it
};
constexpr std::string_view ToString(SigmaSource s) {
  switch (s) {
    case SigmaSource::kDeclared:
      return "declared";
    case SigmaSource::kResiduals:
      return "residuals";
  }
  return "unknown";
}

struct EstimatorOptions {
  WindowOptions window;                    // triples, incl. the prior bound
  bool use_fit = true;                     // run the likelihood fit after the triples
  double max_sigma_rad = 0.5 * kDegToRad;  // predicted sigma above this: kWeakGeometry
  FitOptions fit;  // its max_abs_bias_rad is overridden by window.max_abs_bias_rad
  // Model validity (docs/method.md, validity tests). Each test's false-alarm probability per window
  // under the planar model; the three tests together (chi-square, drift likelihood ratio, drift
  // shift of S) false-alarm at most the sum (3e-3 by default; measured in validity_test.cc).
  double chi2_false_alarm = 1e-3;
  double drift_false_alarm = 1e-3;
  // The declared noise (kDeclared) may be off by this factor per axis before the chi-square test
  // rejects: its threshold is tolerance^2 times the chi2(dof) quantile. The drift tests do not
  // depend on it: they always run with the noise estimated from the residuals.
  double declared_sigma_tolerance = 2.0;
  SigmaSource sigma_source = SigmaSource::kDeclared;
  bool detect_change_point = true;  // look for a manoeuvre when the planar model is rejected
  // The drift test on every window is Rao's score test (asymptotically the likelihood ratio; one
  // pass). true: also iterate the drift fit on every window and test its likelihood ratio (costs
  // ~10 passes). It is iterated anyway whenever a test rejects.
  bool iterate_drift_fit = false;
  // Prior (1 sigma) on how far the true plane may turn over one window, per tangent axis; 0 = no
  // prior (planar motion assumed). When > 0 the reported sigma includes the shift of S such a
  // turn would cause (consider covariance) and kModelSensitive flags when it dominates.
  double plane_turn_prior_rad = 0.0;
  // Observability (kWeakGeometry with `reason` naming the cause).
  double min_arc_rad = 5.0 * kDegToRad;           // shorter track: "short arc"
  double min_inclination_rad = 2.0 * kDegToRad;   // theta or 180 deg - theta below: equatorial
  double pole_axis_margin_rad = 2.0 * kDegToRad;  // |theta - 90 deg| below: near the pole axis
};

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct BiasEstimate {
  EstimateStatus status = EstimateStatus::kTooFewSamples;
  EstimateMethod method = EstimateMethod::kNone;
  std::string_view reason;         // human-readable cause for a non-ok status ("" when ok)
  double s_beta_rad = kNaN;        // the answer: measured - true
  double sigma_s_beta_rad = kNaN;  // its 1-sigma, honest (Monte Carlo checked)
  int n_samples = 0;               // samples used
  std::int64_t t_first_ns = 0, t_last_ns = 0;
  // The paper's triple method.
  double triple_s_beta_rad = kNaN, triple_sigma_s_beta_rad = kNaN;
  int n_triples_used = 0, n_triples_rejected = 0;
  // The likelihood fit (docs/method.md, the fit and CRLB); NaN when not run.
  double crlb_sigma_s_beta_rad = kNaN;  // sqrt of the Cramer-Rao bound at the estimate
  double chi2 = kNaN;                   // sum of squared normalised residuals
  int dof = 0;                          // n_samples - 3
  double plane_inclination_rad = kNaN;  // theta of eq. (5): angle of the plane to beta = 0
                                        // (fit.h: normal along the motion, theta in [0, 180] deg)
  double plane_node_rad = kNaN;         // mu of eq. (5)
  double drift_lr_chi2 = kNaN;          // likelihood-ratio statistic, drifting vs fixed plane
                                        // (NaN unless the drift fit was iterated, see options)
  // Fit, validity and observability details (all NaN / 0 when not computed).
  double fit_s_beta_rad = kNaN;        // the planar ML fit as fitted (before any validity rule)
  double fit_sigma_s_beta_rad = kNaN;  // its information sigma (= crlb_sigma_s_beta_rad)
  double plane_inclination_sigma_rad = kNaN;
  double plane_node_sigma_rad = kNaN;
  double arc_rad = kNaN;             // angle swept along the fitted plane by the used samples
  double chi2_threshold = kNaN;      // chi2 above this rejects the planar model
  double drift_lr_threshold = kNaN;  // drift_lr_chi2 or drift_score_chi2 above: plane drifts
  double drift_score_chi2 = kNaN;    // Rao score statistic of the drift (no iteration)
  double drift_s_beta_rad = kNaN;    // drifting-plane model's S_beta and sigma
  double drift_sigma_s_beta_rad = kNaN;
  double drift_turn_rad = kNaN;         // fitted turn of the plane over the window
  double drift_shift_chi2 = kNaN;       // (S_drift - S_fit)^2 / (sigma_drift^2 - sigma_fit^2)
  double drift_shift_threshold = kNaN;  // above this: S depends on the planar assumption
  double equivalent_turn_rad = kNaN;    // plane turn over the window that moves S_fit by 1 sigma
  double consider_sigma_s_beta_rad = kNaN;  // fit sigma incl. plane_turn_prior_rad (if set)
  int n_samples_window = 0;                 // samples given (n_samples: used after split/rejection)
  int n_outliers = 0;                       // samples dropped by the fit's residual rejection
  std::int64_t change_point_t_ns = 0;       // kSegmented: time of the first sample of the segment
  int fit_iterations = 0;
  // Noise (docs/method.md, noise level from the residuals). noise_scale_*: real sigma / declared
  // sigma per axis as estimated from the planar fit's residuals (equal when the window does not
  // separate the axes: noise_per_axis false); NaN when the fit did not run.
  SigmaSource sigma_source = SigmaSource::kDeclared;
  double noise_scale_beta = kNaN;
  double noise_scale_alpha = kNaN;
  bool noise_per_axis = false;
  // When the axes could not be separated and the drift tests rejected with the declared ratio of
  // the axes' sigmas: the ratio (alpha's sigma scale / beta's, relative to the declared one) under
  // which the planar model still passed them, so the window was not flagged; the drift_* fields
  // are then that ratio's. NaN when the declared ratio was not put in doubt.
  double drift_axis_ratio = kNaN;
  bool chi2_test_applied = false;  // false with kResiduals: chi2 ~ dof by construction
};

// Runs the pipeline on one window. Preconditions (checked in debug builds): samples in time order
// (non-decreasing t_ns), each valid (CheckSample: the caller rejects invalid ones first) with
// sigmas resolved (> 0). Data the estimators cannot use is reported in the status. Thread-safe.
// Allocates the triples' O(N) scratch; the fit reuses a thread-local workspace (no allocation once
// warm).
//
// Decision rules (documented in docs/accuracy.md):
//  1. triples -> planar ML fit started there (fallback to the triples if the fit fails).
//  2. the noise per axis is estimated from the planar fit's residuals (a common scale where the
//     window cannot separate the axes; docs/method.md 6.8) and the plane refitted with it; the
//     drift tests below run on that refit, so they are ratio tests that do not depend on the
//     declared noise level, with the noise estimate's own uncertainty added to the drift step's
//     covariance (J V J^T). kResiduals: the refit is the reported estimate and the chi-square
//     test is not applied. kDeclared: the declared fit is reported.
//  2b. the planar model is rejected when (kDeclared) chi2 > chi2_threshold (declared_sigma_
//     tolerance^2 times the chi2(dof) quantile), or drift_score_chi2 (or, when the drift fit was
//     iterated, drift_lr_chi2) > drift_lr_threshold, or drift_shift_chi2 > drift_shift_threshold.
//     A drift rejection with one common scale (noise_per_axis false) stands only if it holds
//     under every ratio of the axes' sigmas within declared_sigma_tolerance^2 of the declared
//     one (drift_axis_ratio: the ratio that passed, when one did).
//  3. rejected: a change point (manoeuvre) is searched; if two planes explain the window better
//     than one drifting plane, the latest segment is estimated on its own -> kSegmented.
//  4. otherwise kNonPlanar: S_beta stays the planar fit's; sigma = fit sigma * sqrt(max(1,
//     chi2 / dof)), combined (root sum square) with |drift S - fit S| when a drift test rejected.
//  5. not rejected and plane_turn_prior_rad > 0: sigma = consider sigma; kModelSensitive when it
//     exceeds twice the fit sigma.
//  6. observability: kWeakGeometry (reason: short arc, near-equatorial, near the pole axis,
//     predicted sigma above max_sigma_rad) overrides kOk / kSegmented / kModelSensitive.
BiasEstimate EstimateBias(std::span<const Sample> samples, const EstimatorOptions& options = {});

}  // namespace goniobias::core
