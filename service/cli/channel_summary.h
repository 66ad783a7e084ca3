// `goniobias estimate`: what a channel's own status and S_beta say, and the combination of passes
// that a sensor's and a channel's summaries share.
//
// A channel of one pass is one plane: its summary is the one fit over all its samples
// (core::EstimateBias), as for a window; `estimate` fits a pass longer than its buffer over the
// pass's bins instead, so as not to hold its samples (channel_stream.h). A channel of several
// passes (split at gaps in sample time and at manoeuvres, core/pass.h) is not one plane, and one
// fit across them means nothing: its triples can agree with each other and still be far off (a
// station channel of five passes gave `ok` -2,003" +- 34", truth -75", while each pass was within
// an arc-second of it). So such a channel is summarised from its passes, combined exactly as a
// sensor combines them (core::SensorCombiner, the same configuration): status `ok` with the
// combination's S_beta and sigma when the passes agree; otherwise `multi_pass` with no number, and
// the combiner's state (disagreeing passes, step, no ok pass) for a reader to see why.
// docs/sensors.md.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/pointing_model.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/types.h"
#include "pipeline/pass_order.h"

namespace goniobias::cli {

// One pass of a channel, as a combination names it, and where a live service closes it.
struct LabelledPass {
  const std::string* channel_id = nullptr;
  const core::PassEstimate* pass = nullptr;
  service::PassCloseKey close;
};

// What one sensor pipeline makes of a set of passes: its estimate and, when the config models
// pointing (core::ModelsPointing), the pointing model after the last pass.
struct SensorCombination {
  core::SensorEstimate estimate;
  std::optional<core::PointingFit> model;
};

// Sorts `passes` into the order a live service's sensor takes them (pipeline/pass_order.h;
// stable) and adds them to one sensor pipeline, the pass at position i under label i.
SensorCombination CombinePasses(std::vector<LabelledPass>* passes,
                                const core::SensorCombinerConfig& config);

struct ChannelSummary {
  core::BiasEstimate estimate;  // the channel's status and numbers
  // true: `estimate` summarises several passes (status kOk from `combination`, else kMultiPass;
  // numbers other than S_beta, its sigma, n_samples and the times are NaN / 0).
  bool from_passes = false;
  core::SensorEstimate combination;  // from_passes: the combiner's state
  std::vector<LabelledPass> passes;  // from_passes: in the order the combiner took them
};

// The summary of a channel of several passes (`passes`, more than one, in time order, and where
// each closed: `closes`): the
// combination of its passes. `n_samples` accepted samples from `t_first_ns` to `t_last_ns`; a
// channel of one pass is its one fit (channel_stream.h). `channel_id` and `passes` must outlive
// the result (it points into them). Thread-safe; allocates.
ChannelSummary SummarisePasses(const std::string& channel_id, int n_samples,
                               std::int64_t t_first_ns, std::int64_t t_last_ns,
                               std::span<const core::PassEstimate> passes,
                               std::span<const service::PassCloseKey> closes,
                               const core::SensorCombinerConfig& config);

}  // namespace goniobias::cli
