// One channel of `goniobias estimate`, fed row by row in time order: the refusals, the passes
// (core::PassTracker) and the channel's summary (channel_summary.h), in memory bounded by the
// pass buffer and not by the rows, so that a file larger than memory can be streamed.
//
// The summary of a channel of several passes is their combination and needs only the passes. A
// channel of one pass is one fit over that pass's samples; holding all of them would make memory
// grow with the rows, so the first pass's raw samples are kept only while they fit the pass's
// own buffer (max_pass_bins samples):
//   - up to max_pass_bins samples: one fit over the raw samples (core::EstimateBias), as before;
//   - more: one fit over the pass's bins, i.e. the pass's own estimate (the bins keep the plane
//     to the raw samples' bound, core/pass.h). When the channel's sigma source is not the passes'
//     (residuals: the file had no sigma and none was declared), a second tracker with that source
//     bins the first pass beside the first, so that the fit is the channel's and not the pass's.
// Counts (n_samples) are raw samples in both cases.
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cli/channel_summary.h"
#include "cli/estimate_command.h"
#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/types.h"
#include "pipeline/pass_order.h"
#include "pipeline/pass_stage.h"

namespace goniobias::cli {

// How `estimate` resolves a row: core::ResolveSample with the service's default plausibility
// bounds and the command line's default sigmas (the live service resolves with its configured
// ones, which default to the same).
core::ChannelConfig RowRules(const EstimateSettings& settings);

// A row as read, resolved by `rules` (RowRules) if the estimator accepts it: its sigmas filled
// in, alpha as read (ChannelStream normalises it after keeping the row); nullopt and *reason (the
// refusal's stable name) otherwise. What `estimate` refuses and what `--corrected-out` writes are
// the same rows. Thread-safe; never allocates on acceptance.
std::optional<core::Sample> AcceptRow(const core::Sample& as_read, const core::ChannelConfig& rules,
                                      std::string* reason);

class ChannelStream : private service::ClosedPassSink {
 public:
  // `settings` must outlive the stream. keep_samples: also keep every accepted sample (what
  // --tdm-out and the joint tracks need; memory then grows with the rows).
  ChannelStream(std::string channel_id, const EstimateSettings& settings, bool keep_samples);
  ChannelStream(const ChannelStream&) = delete;
  ChannelStream& operator=(const ChannelStream&) = delete;

  // A row the reader refused (TDM), before the channel's rows.
  void Refuse(const std::string& reason, std::size_t line);
  // One row as read, in time order (non-decreasing t_ns; the caller's check).
  void Add(const core::Sample& as_read, std::size_t line);
  // End of data: closes the open pass and summarises the channel. Call once.
  void Finish();

  [[nodiscard]] const std::string& channel_id() const { return channel_id_; }
  // After Finish. The summary points into this stream (which must not move: hold it by pointer).
  [[nodiscard]] const std::vector<core::PassEstimate>& passes() const { return passes_; }
  // Per pass, where the live service would have closed it (pipeline/pass_order.h).
  [[nodiscard]] const std::vector<service::PassCloseKey>& pass_closes() const { return closes_; }
  [[nodiscard]] const ChannelSummary& summary() const { return summary_; }
  [[nodiscard]] const core::EstimatorOptions& options() const { return options_; }
  // reason -> (count, at most kMaxListedLines line numbers in the order seen).
  [[nodiscard]] const std::map<std::string, std::pair<std::size_t, std::vector<std::size_t>>>&
  refused() const {
    return refused_;
  }
  [[nodiscard]] std::size_t n_refused() const { return n_refused_; }
  // keep_samples: the accepted samples, alpha normalised (`samples`) and as read (`as_read`).
  [[nodiscard]] std::vector<core::Sample>& samples() { return samples_; }
  [[nodiscard]] std::vector<core::Sample>& samples_as_read() { return samples_as_read_; }

  static constexpr std::size_t kMaxListedLines = 20;

 private:
  void ReleaseFirstPass();
  void OnClosedPass(const core::PassEstimate& pass, std::span<const core::Sample> samples,
                    bool truncated) override;

  std::string channel_id_;
  const EstimateSettings& settings_;
  core::ChannelConfig row_rules_;
  bool keep_samples_;
  core::PassConfig pass_config_;
  // The channel's passes, through the stage the live service runs them through.
  service::PassRules pass_rules_;
  service::PassStage stage_;
  std::vector<core::PassEstimate> finished_;  // the stage's scratch
  std::vector<core::PassEstimate> passes_;
  std::vector<service::PassCloseKey> closes_;  // beside passes_
  service::PassCloseKey closing_;              // the key of the passes the stage hands over now
  bool has_first_row_ = false;
  service::PassCloseKey first_row_;  // the channel's first row (at_end: its drain order)
  // The first pass while no pass has closed (see the file comment).
  bool first_pass_open_ = true;
  bool first_raw_kept_ = true;
  std::vector<core::Sample> first_raw_;
  std::optional<core::PassTracker> first_own_source_;
  bool placeholder_sigma_ = false;  // a sample took a default nobody declared
  std::int64_t n_accepted_ = 0;
  std::int64_t t_first_ns_ = 0, t_last_ns_ = 0;
  std::map<std::string, std::pair<std::size_t, std::vector<std::size_t>>> refused_;
  std::size_t n_refused_ = 0;
  std::vector<core::Sample> samples_, samples_as_read_;
  core::EstimatorOptions options_;
  ChannelSummary summary_;
};

}  // namespace goniobias::cli
