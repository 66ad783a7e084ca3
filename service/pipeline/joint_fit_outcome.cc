#include "pipeline/joint_fit_outcome.h"

namespace goniobias::service {

core::EstimateStatus JointFitStatusOf(core::ErrorCode code) {
  switch (code) {
    case core::ErrorCode::kTooFewSamples:
      return core::EstimateStatus::kTooFewSamples;
    case core::ErrorCode::kFitDiverged:
      return core::EstimateStatus::kFitDiverged;
    default:
      return core::EstimateStatus::kDegenerateGeometry;
  }
}

std::string JointFitReason(const core::Error& e, std::size_t n_first) {
  std::string where;
  if (e.sample_index >= 0) {
    const auto i = static_cast<std::size_t>(e.sample_index);
    where = i < n_first ? " (sample " + std::to_string(i) + " of the first channel)"
                        : " (sample " + std::to_string(i - n_first) + " of the second channel)";
  }
  switch (e.code) {
    case core::ErrorCode::kTooFewSamples:
      return "fewer than 3 samples, or no common instants where the rays could be triangulated" +
             where;
    case core::ErrorCode::kFitDiverged:
      return "the joint fit did not converge (or a bias left the bound, or the trajectory "
             "passes through a station)" +
             where;
    default:
      return std::string(core::ToString(e.code)) + where;
  }
}

}  // namespace goniobias::service
