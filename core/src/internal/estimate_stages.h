// The stages of the per-window pipeline (core/src/estimator.cc, EstimateWindow; the decision rules
// are listed in core/include/goniobias/core/estimator.h): the noise level from the residuals, the
// report of the planar fit, the drift tests, the change-point split, and the three ways a window
// ends (accepted, non-planar, or back to the triples). Each stage writes its own fields of the
// BiasEstimate. Internal to estimator.cc, estimate_stages.cc and estimate_drift.cc.
//
// The stages share the window's refits (WindowRefitter) and with them the fit's workspace: the
// drift fit reads the rows the last FitPlane prepared (fit.h), so the order of the refits inside
// a stage is part of its result.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/types.h"
#include "goniobias/core/window.h"

namespace goniobias::core::internal {

// The planar fit of one window with its declared sigmas scaled per axis. The scaled samples stay
// in the caller's buffer between refits: the drift fits and the split run on the samples of the
// last refit (rescaled()). The window's trigonometry is computed once, into the caller's `trig`
// workspace, and every fit of the window copies it (FitPlaneWithTrig): only the sigmas change
// between refits. Not thread-safe (one per window and thread); allocates only to grow the
// buffers and the workspaces.
class WindowRefitter {
 public:
  WindowRefitter(std::span<const Sample> samples, std::vector<Sample>& rescaled, FitWorkspace& trig,
                 const FitOptions& fit_options, FitWorkspace& ws);
  // FitPlane on the samples with their declared sigmas, started at (s_start_rad, its algebraic
  // normal).
  Result<PlaneFit> FitDeclared(double s_start_rad);
  // FitPlane on the samples with sigma_beta x kb and sigma_alpha x ka, started at `from`;
  // nullopt when it fails.
  std::optional<PlaneFit> operator()(double kb, double ka, const PlaneFit& from);
  std::span<const Sample> rescaled() const { return rescaled_; }
  const FitOptions& fit_options() const { return fit_options_; }
  FitWorkspace& ws() const { return ws_; }

 private:
  std::span<const Sample> samples_;
  std::vector<Sample>& rescaled_;
  const FitWorkspace& trig_;
  const FitOptions& fit_options_;
  FitWorkspace& ws_;
};

// The window's noise as estimated from its residuals (EstimateAxisNoise, fit.h).
struct NoiseLevel {
  double scale_beta = 1.0, scale_alpha = 1.0;  // estimated / declared sigma per axis
  bool per_axis = false;                       // false: one common scale
  Eigen::Matrix2d relative_variance_cov = Eigen::Matrix2d::Zero();  // errors of (beta, alpha)
  Eigen::Vector2d axis_split = Eigen::Vector2d::Ones();  // common scale: the split it stands for
};

// Noise level: estimate, refit and re-estimate until the axis ratio settles, then put the a
// posteriori variance of unit weight at 1; falls back to one common scale from `declared` when a
// reweighted fit fails. Returns the refit every validity test runs on (its samples in
// refit.rescaled()), nullopt when even the fallback fails.
std::optional<PlaneFit> EstimateNoiseLevel(const PlaneFit& declared, WindowRefitter& refit,
                                           std::vector<double>& scratch, NoiseLevel* noise);

// Writes the planar fit's numbers (the reported fit `planar`, the iterations of `declared` and
// `tested`) and the noise level into out; the method becomes kFit.
void ReportPlanarFit(const PlaneFit& planar, const PlaneFit& declared, const PlaneFit& tested,
                     const NoiseLevel& noise, BiasEstimate& out);

// The chi-square test of the declared fit (kDeclared only; sets its threshold). True: rejected.
bool Chi2Rejects(const PlaneFit& declared, const EstimatorOptions& options, BiasEstimate& out);

struct DriftVerdict {
  Result<DriftFit> drift = Error{ErrorCode::kFitDiverged, -1};  // the reported drift fit
  bool rejects = false;       // the drift tests reject the fixed plane
  bool refit_failed = false;  // a refit back to the estimated noise failed: back to the triples
};
// Drift tests: the score, likelihood-ratio and shift tests of the drifting plane against *tested,
// allowing for the uncertainty of the noise estimate, iterated when a test rejects, and put to
// every axis ratio a short window cannot tell (estimator.h, decision rule 2). Sets the drift
// fields of out (thresholds, statistics, equivalent turn, consider sigma, axis ratio). *tested
// may be refitted (it stays on refit.rescaled()); `planar` is read after those refits, so with
// kResiduals it is *tested itself.
DriftVerdict RunDriftTests(const EstimatorOptions& options, const NoiseLevel& noise,
                           bool chi2_rejects, const PlaneFit& planar, WindowRefitter& refit,
                           std::optional<PlaneFit>& tested, BiasEstimate& out);

// Change point of a rejected window: located on the refit's samples, both sides fitted and the
// location refined with their combined S; kept when the split beats the single plane and the
// drifting plane (`drift`, or the plane when it failed). Returns the index of the first sample of
// the latest segment, or -1.
int FindManoeuvreSplit(const PlaneFit& tested, const Result<DriftFit>& drift,
                       WindowRefitter& refit);

// The three ends of a window. Accepted: the consider sigma when set (kModelSensitive when it
// exceeds the fit's by far), then the observability rules. Non-planar: the planar estimate with
// its sigma grown to the misfit and the drift model's disagreement. Fit failed: the triples'
// estimate stands with the reason, under the observability rules.
BiasEstimate AcceptPlanar(const PlaneFit& planar, const EstimatorOptions& options,
                          BiasEstimate out);
BiasEstimate ReportNonPlanar(const PlaneFit& planar, const PlaneFit& tested,
                             const DriftVerdict& drift, BiasEstimate out);
BiasEstimate ReportTriplesWithoutFit(const EstimatorOptions& options, BiasEstimate out);

// Observability: a kOk, kSegmented or kModelSensitive estimate becomes kWeakGeometry with the
// reason when the arc is short, the plane near-equatorial or near the pole axis, or the predicted
// sigma above max_sigma_rad.
void ApplyObservability(BiasEstimate& e, const EstimatorOptions& o);

}  // namespace goniobias::core::internal
