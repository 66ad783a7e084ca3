// The per-window pipeline (estimator.h). Issue 2 scope: the triple method; the likelihood fit and
// the validity checks plug in after the triple stage.
#include "goniobias/core/estimator.h"

namespace goniobias::core {
namespace {

EstimateStatus StatusOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kTooFewSamples: return EstimateStatus::kTooFewSamples;
    case ErrorCode::kNoRootInBound: return EstimateStatus::kNoRootInBound;
    case ErrorCode::kFitDiverged: return EstimateStatus::kFitDiverged;
    default: return EstimateStatus::kDegenerateGeometry;
  }
}

std::string_view ReasonOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kTooFewSamples: return "fewer than 3 usable samples";
    case ErrorCode::kNoRootInBound: return "no root of the cubic within the prior bound on |S_beta|";
    case ErrorCode::kFitDiverged: return "the likelihood fit did not converge";
    default:
      return "S_beta is unobservable: alphas coincide mod 180 deg, beta near +-90 deg, or the "
             "plane contains the pole axis";
  }
}

}  // namespace

BiasEstimate EstimateBias(std::span<const Sample> samples, const EstimatorOptions& options) {
  BiasEstimate out;
  out.n_samples = static_cast<int>(samples.size());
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
  if (out.sigma_s_beta_rad > options.max_sigma_rad) {
    out.status = EstimateStatus::kWeakGeometry;
    out.reason = "predicted sigma above max_sigma: short arc, near-equatorial plane or few samples";
  }
  return out;
}

}  // namespace goniobias::core
