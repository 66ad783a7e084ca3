#include "pipeline/sensor_pipeline.h"

#include <algorithm>

namespace goniobias::service {

void SensorPipeline::Restore(std::span<const core::PassObservation> passes, int next_pass_id,
                             std::uint64_t estimate_seq) {
  for (const core::PassObservation& p : passes) combiner_.Add(p);
  next_pass_id_ = next_pass_id;
  seq_ = estimate_seq;
}

core::SensorEstimate SensorPipeline::Add(const core::PassEstimate& pass) {
  combiner_.Add(pass, next_pass_id_++);
  ++seq_;
  core::SensorEstimate estimate = combiner_.Estimate();
  // Every pass with bins, whatever its own status: a pass's estimate assumes s_beta alone, so a
  // sensor whose distortion terms are large sees its passes as non_planar (or split at false
  // manoeuvres) exactly because of the terms the model fits. A pass that is not planar for
  // another reason shows in the model's misfit test. The combiner's steps do not reset the model:
  // they come from the same s_beta-only view (distortion read as steps); a real re-mount shows
  // as the model's misfit.
  if (core::ModelsPointing(config_) && !pass.bins.empty()) {
    model_bins_.push_back(pass.bins);
    while (model_bins_.size() > static_cast<std::size_t>(std::max(1, config_.max_model_passes)))
      model_bins_.pop_front();
    Refit();
  }
  estimate.pointing = model_;
  correction_ = {estimate.status != core::SensorStatus::kNoPasses, estimate.s_beta_rad,
                 estimate.sigma_s_beta_rad, estimate.t_estimate_ns, seq_};
  return estimate;
}

core::SensorEstimate SensorPipeline::Estimate() const {
  core::SensorEstimate e = combiner_.Estimate();
  e.pointing = model_;
  return e;
}

void SensorPipeline::Refit() {
  std::vector<std::span<const core::Sample>> passes;
  passes.reserve(model_bins_.size());
  for (const std::vector<core::Sample>& bins : model_bins_) passes.emplace_back(bins);
  model_ = core::FitPointingModel(passes, config_.pointing);
}

}  // namespace goniobias::service
