#include "pipeline/sensor_pipeline.h"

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
  correction_ = {estimate.status != core::SensorStatus::kNoPasses, estimate.s_beta_rad,
                 estimate.sigma_s_beta_rad, estimate.t_estimate_ns, seq_};
  return estimate;
}

}  // namespace goniobias::service
