// One live channel from sample to estimate (docs/service.md): the seq and timeline rules
// (seq_tracker.h), the estimator's window (core::ChannelEstimator, which resolves each sample:
// core::ResolveSample), the channel's passes and their sensor (pass_stage.h, sensor_pipeline.h),
// the correction of its compensated samples, and its estimates. No thread and no queue of its
// own: a pool worker drives it (service/pool/worker.h), and what it produces goes to the
// driver's EstimateSink with the driver's counters.
//
// Threads: one driving thread per channel (and per sensor: every channel of a sensor is driven by
// the same thread). Allocation: the window at construction, the pass stage at StartPasses; Add
// allocates only when a pass closes (its estimate), Estimate as core::EstimateBias does.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/compensation.h"
#include "goniobias/core/pass.h"
#include "pipeline/channel_counters.h"
#include "pipeline/estimate_sink.h"
#include "pipeline/pass_stage.h"
#include "pipeline/sensor_pipeline.h"
#include "pipeline/seq_tracker.h"

namespace goniobias::service {

// Where a channel's outputs go: its driver's sink (may be null) and counters, and the driver's
// scratch for finished passes (reserved: max_manoeuvres_per_pass + 2).
struct PipelineOutput {
  EstimateSink* sink = nullptr;
  std::uint32_t worker = 0;                                // the driver's index, for the sink
  std::atomic<std::uint64_t>* passes = nullptr;            // +1 per pass published
  std::atomic<std::uint64_t>* sensor_estimates = nullptr;  // +1 per sensor estimate
  std::vector<core::PassEstimate> finished;
};

class ChannelPipeline {
 public:
  // `channel_id` and the rules must outlive the pipeline. cadence_offset: ChannelEstimator's
  // StaggerCadence. Allocates the window.
  ChannelPipeline(std::string_view channel_id, const core::ChannelConfig& channel,
                  const SeqRules& seq, std::uint32_t cadence_offset);
  ChannelPipeline(const ChannelPipeline&) = delete;
  ChannelPipeline& operator=(const ChannelPipeline&) = delete;

  // Passes on: the channel's pass stage, and the sensor whose combiner takes its passes (owned by
  // the driver, outliving this pipeline). Before the first Add.
  void StartPasses(const PassRules& rules, SensorPipeline* sensor, std::string_view sensor_id,
                   int next_pass_index);

  // One received sample: classified by its seq, refused (counted in cc.rejected) or taken into
  // the window and the open pass (a gap or a new timeline publishes the passes it closes first,
  // to out). Returns the sample as stored when accepted (counted cc.accepted), for its
  // correction. now_ns: the driver's steady clock (the idle pass timeout counts from it).
  std::optional<core::Sample> Add(const InputSample& in, std::int64_t now_ns, ChannelCounters& cc,
                                  PipelineOutput& out);

  // An accepted sample with the correction of its sensor's latest estimate, else of this
  // channel's latest ok estimate, else none (core/compensation.h). `resolved`: what Add returned.
  [[nodiscard]] CorrectedSample Correct(const InputSample& in, const core::Sample& resolved) const;

  // Estimates the window, counts it in cc and hands it to out.sink. Throws what the estimator
  // throws (out of memory): the driver fails the channel.
  void Estimate(std::vector<core::Sample>& scratch, std::int64_t now_ns, bool final_estimate,
                ChannelCounters& cc, PipelineOutput& out);

  // Publishes the open pass, if any (kGap: the idle timeout; kOpen: the end of service, or the
  // channel's state is about to be released).
  void ClosePass(core::PassEnd end, PipelineOutput& out);

  // A restored channel (a checkpoint): its window was refilled through estimator(); its seqs up to
  // last_seq count as received.
  void RestoreSeq(std::uint64_t last_seq) { seq_.Restore(last_seq, seq_rules_); }
  void MarkDirty() { dirty_ = true; }

  [[nodiscard]] core::ChannelEstimator& estimator() { return estimator_; }
  [[nodiscard]] const core::ChannelEstimator& estimator() const { return estimator_; }
  [[nodiscard]] const SeqTracker& seq() const { return seq_; }
  // Samples accepted since the last estimate.
  [[nodiscard]] bool dirty() const { return dirty_; }
  [[nodiscard]] std::int64_t last_estimate_ns() const { return last_estimate_ns_; }
  [[nodiscard]] bool has_passes() const { return passes_.has_value(); }
  // An open pass whose last accepted sample is older than timeout_ns at now_ns.
  [[nodiscard]] bool PassIdle(std::int64_t now_ns, std::int64_t timeout_ns) const {
    return passes_ && passes_->open() && now_ns - last_accept_ns_ > timeout_ns;
  }

 private:
  class PassPublisher;
  // Refused for `r`, counted.
  static void Refuse(ChannelCounters& cc, RejectReason r);
  void RestartTimeline(std::uint64_t seq, ChannelCounters& cc, PipelineOutput& out);

  std::string_view channel_id_;
  const SeqRules& seq_rules_;
  core::ChannelEstimator estimator_;
  SeqTracker seq_;
  bool dirty_ = false;  // accepted samples since the last estimate
  std::uint64_t estimate_seq_ = 0;
  std::int64_t last_estimate_ns_ = 0;
  std::int64_t last_accept_ns_ = 0;
  std::optional<PassStage> passes_;
  SensorPipeline* sensor_ = nullptr;
  std::string_view sensor_id_;
  bool record_samples_ = false;  // a station sensor's channel: its passes' samples go out too
  // The channel's latest estimate with status ok, for compensation while its sensor has none.
  core::CorrectionEstimate channel_correction_;
};

}  // namespace goniobias::service
