// The per-window pipeline (estimator.h): triples -> planar ML fit -> noise level from the residuals
// -> validity (chi-square, drifting plane, change point) -> observability. The decision rules are
// listed in estimator.h; the stages are in internal/estimate_stages.h.
#include "goniobias/core/estimator.h"

#include <cmath>
#include <optional>
#include <vector>

#include "internal/estimate_stages.h"
#include "internal/expects.h"
#include "internal/validity.h"

namespace goniobias::core {
namespace {

using internal::ApplyObservability;
using internal::ChiSquareUpperQuantile;

// Nested splits (a window with two manoeuvres) handled before giving up.
constexpr int kMaxSplitDepth = 2;

EstimateStatus StatusOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kTooFewSamples:
      return EstimateStatus::kTooFewSamples;
    case ErrorCode::kNoRootInBound:
      return EstimateStatus::kNoRootInBound;
    case ErrorCode::kFitDiverged:
      return EstimateStatus::kFitDiverged;
    default:
      return EstimateStatus::kDegenerateGeometry;
  }
}

std::string_view ReasonOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kTooFewSamples:
      return "fewer than 3 usable samples";
    case ErrorCode::kNoRootInBound:
      return "no root of the cubic within the prior bound on |S_beta|";
    case ErrorCode::kFitDiverged:
      return "the likelihood fit did not converge";
    default:
      return "S_beta is unobservable: alphas coincide mod 180 deg, beta near +-90 deg, or the "
             "plane contains the pole axis";
  }
}

FitWorkspace& ThreadWorkspace() {
  thread_local FitWorkspace ws;
  return ws;
}
BiasEstimate EstimateWindow(std::span<const Sample> samples, const EstimatorOptions& options,
                            int depth) {
  BiasEstimate out;
  out.sigma_source = options.sigma_source;
  out.n_samples = static_cast<int>(samples.size());
  out.n_samples_window = out.n_samples;
  if (!samples.empty()) {
    out.t_first_ns = samples.front().t_ns;
    out.t_last_ns = samples.back().t_ns;
  }
  auto triples = EstimateByTriples(samples, options.window);
  if (!triples) {
    out.status = StatusOf(triples.error().code);
    out.reason = ReasonOf(triples.error().code);
    return out;
  }
  out.triple_s_beta_rad = triples->s_beta_rad;
  out.triple_sigma_s_beta_rad = triples->sigma_s_beta_rad;
  out.n_triples_used = triples->n_triples_used;
  out.n_triples_rejected = triples->n_triples_rejected;
  out.method = EstimateMethod::kTriples;
  out.s_beta_rad = triples->s_beta_rad;
  out.sigma_s_beta_rad = triples->sigma_s_beta_rad;
  out.status = EstimateStatus::kOk;
  if (!options.use_fit) {
    ApplyObservability(out, options);
    return out;
  }

  // --- planar maximum-likelihood fit ---
  FitOptions fit_options = options.fit;
  fit_options.max_abs_bias_rad = options.window.max_abs_bias_rad;
  FitWorkspace& ws = ThreadWorkspace();
  // Thread-local like the fit's workspace (no allocation once warm), one per split depth: a
  // segment is estimated while its parent's samples are still in use. The refitter holds the
  // window's trigonometry, which every fit below reuses.
  thread_local std::vector<Sample> rescaled_at_depth[kMaxSplitDepth + 1];
  thread_local FitWorkspace trig_at_depth[kMaxSplitDepth + 1];
  thread_local std::vector<double> noise_scratch;
  internal::WindowRefitter refit(samples, rescaled_at_depth[depth], trig_at_depth[depth],
                                 fit_options, ws);
  auto fit = refit.FitDeclared(triples->s_beta_rad);
  if (!fit) {
    // Without a converged fit the triples' number stands only if the triples agree with each
    // other within their sigmas: a window spanning several planes gives disagreeing triples
    // whose weighted mean means nothing.
    if (triples->chi2_dof < 1 ||
        triples->chi2 > ChiSquareUpperQuantile(triples->chi2_dof, options.chi2_false_alarm)) {
      out.status = EstimateStatus::kFitDiverged;
      out.method = EstimateMethod::kNone;
      out.s_beta_rad = out.sigma_s_beta_rad = kNaN;
      out.reason =
          "the likelihood fit did not converge and the triples disagree beyond their sigmas "
          "(or are too few to test): the samples are not one plane";
      return out;
    }
    return internal::ReportTriplesWithoutFit(options, out);
  }

  // --- noise level from the residuals ---
  // The drift tests are only as good as the weights (internal::EstimateNoiseLevel): the noise is
  // estimated per axis from the residuals, the plane refitted with it, and every validity test
  // below runs on that refit and its samples.
  internal::NoiseLevel noise;
  std::optional<PlaneFit> tested = internal::EstimateNoiseLevel(*fit, refit, noise_scratch, &noise);
  if (!tested) return internal::ReportTriplesWithoutFit(options, out);
  // The reported planar fit: the declared one, or the one with the noise from the residuals (then
  // *tested itself, which the drift tests may refit).
  const bool from_residuals = options.sigma_source == SigmaSource::kResiduals;
  const PlaneFit& planar = from_residuals ? *tested : *fit;
  internal::ReportPlanarFit(planar, *fit, *tested, noise, out);

  // --- model validity ---
  const bool chi2_rejects = internal::Chi2Rejects(*fit, options, out);
  const internal::DriftVerdict drift =
      internal::RunDriftTests(options, noise, chi2_rejects, planar, refit, tested, out);
  if (drift.refit_failed) return internal::ReportTriplesWithoutFit(options, out);
  if (!chi2_rejects && !drift.rejects) return internal::AcceptPlanar(planar, options, out);

  // --- rejected: a manoeuvre? ---
  if (options.detect_change_point && depth < kMaxSplitDepth) {
    const int split = internal::FindManoeuvreSplit(*tested, drift.drift, refit);
    if (split > 0) {
      // The segment estimates its own noise from its own residuals (the manoeuvre inflated the
      // whole window's): from the samples as given.
      const std::span<const Sample> latest = samples.subspan(split);
      BiasEstimate seg = EstimateWindow(latest, options, depth + 1);
      seg.n_samples_window = out.n_samples_window;
      if (seg.change_point_t_ns == 0) seg.change_point_t_ns = latest.front().t_ns;
      if (seg.status == EstimateStatus::kOk || seg.status == EstimateStatus::kModelSensitive) {
        seg.status = EstimateStatus::kSegmented;
        seg.reason =
            "the plane changed inside the window (manoeuvre): estimated from the latest planar "
            "segment only";
      }
      return seg;
    }
  }

  // --- non-planar, not a clean split: the honest (larger) uncertainty ---
  return internal::ReportNonPlanar(planar, *tested, drift, out);
}

}  // namespace

BiasEstimate EstimateBias(std::span<const Sample> samples, const EstimatorOptions& options) {
  GONIOBIAS_EXPECTS(internal::IsTimeOrdered(samples));
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  return EstimateWindow(samples, options, 0);
}

}  // namespace goniobias::core
