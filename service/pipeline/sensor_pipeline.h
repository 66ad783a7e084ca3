// One sensor's combination of the passes of all its channels (docs/sensors.md): the combiner, the
// labels it gives the passes (0, 1, ... in the order it took them), the sequence of its estimates
// and the correction the latest one gives (compensation). The one place a pass becomes a sensor
// estimate: the pool's workers feed it as passes close, `goniobias estimate` feeds it the same
// passes in the same order (pipeline/pass_order.h), and a restart rebuilds it from the store's
// passes. One sensor, one driving thread (a pool worker owns every channel of its sensor).
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <vector>

#include "goniobias/core/compensation.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/pointing_model.h"
#include "goniobias/core/sensor_estimate.h"

namespace goniobias::service {

class SensorPipeline {
 public:
  explicit SensorPipeline(const core::SensorCombinerConfig& config)
      : config_(config), combiner_(config) {}

  // A restart: the stored passes replayed in their label order (the combiner is deterministic, so
  // the same config gives the state before the restart), and the labels and the estimate
  // sequence go on from where they stopped. A pass without a finite estimate only counts as seen,
  // as a pass without status ok does in Add.
  void Restore(std::span<const core::PassObservation> passes, int next_pass_id,
               std::uint64_t estimate_seq);

  // A finished pass of one of the sensor's channels: folded in (or gated) under the next label;
  // returns the sensor's estimate after it, whose number in the sequence is then seq().
  // Allocates (the combiner keeps a record per pass; the estimate names disagreeing passes).
  core::SensorEstimate Add(const core::PassEstimate& pass);

  // The combiner's estimate, with the pointing model (model()) in its `pointing`.
  [[nodiscard]] core::SensorEstimate Estimate() const;
  [[nodiscard]] std::uint64_t seq() const { return seq_; }  // estimates made: 1, 2, ...
  [[nodiscard]] int next_pass_id() const { return next_pass_id_; }
  // The latest estimate as a correction (valid once a pass had status ok), for compensation.
  [[nodiscard]] const core::CorrectionEstimate& correction() const { return correction_; }

  // The pointing model (core::ModelsPointing configs only): refitted in Add over the bins of the
  // newest max_model_passes passes (any status: see Add), once there is one; nullopt before, and
  // always with s_beta alone. Its cost is the fit's (bench/pointing_benchmark.cc: 0.2 s at 1,000
  // passes); its memory the bins kept, up to max_model_passes x max_pass_bins samples.
  [[nodiscard]] const std::optional<core::PointingFit>& model() const { return model_; }
  [[nodiscard]] std::size_t model_passes() const { return model_bins_.size(); }

 private:
  void Refit();

  core::SensorCombinerConfig config_;
  core::SensorCombiner combiner_;
  std::deque<std::vector<core::Sample>> model_bins_;  // each pass's bins, oldest first
  std::optional<core::PointingFit> model_;
  int next_pass_id_ = 0;
  std::uint64_t seq_ = 0;
  core::CorrectionEstimate correction_;
};

}  // namespace goniobias::service
