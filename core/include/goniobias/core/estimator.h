// The estimation pipeline of one channel's window, as the CLI and the service both run it:
// validate -> triples (the paper's method, robust start) -> likelihood fit at the Cramer-Rao bound
// (METHOD.md §5) -> model-validity and observability checks (§6) -> one report.
//
// A report always carries a status. Numbers in a report whose status is an error are NaN; the
// adapters (JSON, DDS) must never publish them as numbers.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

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
};

constexpr std::string_view ToString(EstimateStatus s) {
  switch (s) {
    case EstimateStatus::kOk: return "ok";
    case EstimateStatus::kWeakGeometry: return "weak_geometry";
    case EstimateStatus::kNonPlanar: return "non_planar";
    case EstimateStatus::kTooFewSamples: return "too_few_samples";
    case EstimateStatus::kDegenerateGeometry: return "degenerate_geometry";
    case EstimateStatus::kNoRootInBound: return "no_root_in_bound";
    case EstimateStatus::kFitDiverged: return "fit_diverged";
  }
  return "unknown";
}

// True when the report carries usable numbers (possibly flagged).
constexpr bool HasEstimate(EstimateStatus s) {
  return s == EstimateStatus::kOk || s == EstimateStatus::kWeakGeometry ||
         s == EstimateStatus::kNonPlanar;
}

enum class EstimateMethod : std::uint8_t { kNone, kTriples, kFit };
constexpr std::string_view ToString(EstimateMethod m) {
  switch (m) {
    case EstimateMethod::kNone: return "none";
    case EstimateMethod::kTriples: return "triples";
    case EstimateMethod::kFit: return "ml_fit";
  }
  return "unknown";
}

struct EstimatorOptions {
  WindowOptions window;                            // triples, incl. the prior bound
  bool use_fit = true;                             // run the likelihood fit after the triples
  double max_sigma_rad = 0.5 * kDegToRad;          // predicted sigma above this: kWeakGeometry
};

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct BiasEstimate {
  EstimateStatus status = EstimateStatus::kTooFewSamples;
  EstimateMethod method = EstimateMethod::kNone;
  std::string_view reason;          // human-readable cause for a non-ok status ("" when ok)
  double s_beta_rad = kNaN;         // the answer: measured - true
  double sigma_s_beta_rad = kNaN;   // its 1-sigma, honest (Monte Carlo checked)
  int n_samples = 0;                // samples used
  std::int64_t t_first_ns = 0, t_last_ns = 0;
  // The paper's triple method.
  double triple_s_beta_rad = kNaN, triple_sigma_s_beta_rad = kNaN;
  int n_triples_used = 0, n_triples_rejected = 0;
  // The likelihood fit (METHOD.md §5-6); NaN when not run.
  double crlb_sigma_s_beta_rad = kNaN;  // sqrt of the Cramer-Rao bound at the estimate
  double chi2 = kNaN;                   // sum of squared normalised residuals
  int dof = 0;                          // n_samples - 3
  double plane_inclination_rad = kNaN;  // theta of eq. (5): angle of the plane to beta = 0
  double plane_node_rad = kNaN;         // mu of eq. (5)
  double drift_lr_chi2 = kNaN;          // likelihood-ratio statistic, drifting vs fixed plane
};

// Runs the pipeline on one window. Samples must be in time order with sigmas resolved (> 0);
// invalid samples are the caller's to reject first (CheckSample). Thread-safe; allocates scratch.
BiasEstimate EstimateBias(std::span<const Sample> samples, const EstimatorOptions& options = {});

}  // namespace goniobias::core
