#include "cli/channel_summary.h"

#include <algorithm>
#include <cstdint>

#include "pipeline/sensor_pipeline.h"

namespace goniobias::cli {

SensorCombination CombinePasses(std::vector<LabelledPass>* passes,
                                const core::SensorCombinerConfig& config) {
  std::stable_sort(passes->begin(), passes->end(),
                   [](const LabelledPass& a, const LabelledPass& b) { return a.close < b.close; });
  service::SensorPipeline sensor(config);
  for (const LabelledPass& p : *passes) (void)sensor.Add(*p.pass);
  return {sensor.Estimate(), sensor.model()};
}

ChannelSummary SummarisePasses(const std::string& channel_id, int n_samples,
                               std::int64_t t_first_ns, std::int64_t t_last_ns,
                               std::span<const core::PassEstimate> passes,
                               std::span<const service::PassCloseKey> closes,
                               const core::SensorCombinerConfig& config) {
  ChannelSummary out;
  out.from_passes = true;
  for (std::size_t i = 0; i < passes.size(); ++i) {
    out.passes.push_back({&channel_id, &passes[i], closes[i]});
  }
  // A channel's summary is its passes' S_beta; the sensor's pointing model is the sensor's.
  core::SensorCombinerConfig s_beta_only = config;
  s_beta_only.pointing = {};
  out.combination = CombinePasses(&out.passes, s_beta_only).estimate;
  core::BiasEstimate& e = out.estimate;
  e.sigma_source = passes.front().estimate.sigma_source;
  e.n_samples_window = n_samples;
  if (out.combination.status == core::SensorStatus::kOk) {
    // Every ok pass is folded in (no pass disagrees, no step): they are the samples used.
    std::int64_t used = 0;
    for (const core::PassEstimate& p : passes) {
      if (p.estimate.status == core::EstimateStatus::kOk) used += p.n_raw_samples;
    }
    e.status = core::EstimateStatus::kOk;
    e.s_beta_rad = out.combination.s_beta_rad;
    e.sigma_s_beta_rad = out.combination.sigma_s_beta_rad;
    e.n_samples = static_cast<int>(used);
    e.t_first_ns = out.combination.t_first_ns;
    e.t_last_ns = out.combination.t_last_ns;
    return out;
  }
  e.status = core::EstimateStatus::kMultiPass;
  e.n_samples = e.n_samples_window;
  if (n_samples > 0) {
    e.t_first_ns = t_first_ns;
    e.t_last_ns = t_last_ns;
  }
  switch (out.combination.status) {
    case core::SensorStatus::kInconsistent:
      e.reason =
          "the channel spans several passes that disagree beyond their sigmas "
          "(pass_combination): no one-plane number";
      break;
    case core::SensorStatus::kStepDetected:
      e.reason =
          "the channel spans several passes and its bias stepped between them "
          "(pass_combination): no one-plane number";
      break;
    default:
      e.reason = "the channel spans several passes and none of them is ok: no one-plane number";
      break;
  }
  return out;
}

}  // namespace goniobias::cli
