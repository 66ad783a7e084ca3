#include "pipeline/pass_stage.h"

#include <algorithm>

namespace goniobias::service {

PassStage::PassStage(const PassRules& rules, int next_pass_index)
    : rules_(rules),
      tracker_(std::make_unique<core::PassTracker>(rules.config)),
      next_pass_index_(next_pass_index) {
  // Reserved whole here (the memory budget counts it), so recording never allocates per sample.
  if (rules.record_samples) recorded_.reserve(rules.max_pass_samples);
}

void PassStage::Add(const core::Sample& s, std::vector<core::PassEstimate>* finished,
                    ClosedPassSink& sink) {
  finished->clear();
  if (tracker_->Add(s, finished)) Publish(finished, sink);
  if (!rules_.record_samples) return;
  if (recorded_.size() < rules_.max_pass_samples) {
    recorded_.push_back(s);
  } else {
    truncated_ = true;
  }
}

void PassStage::Close(core::PassEnd end, std::vector<core::PassEstimate>* finished,
                      ClosedPassSink& sink) {
  if (!open()) return;
  finished->clear();
  tracker_->Close(end, finished);
  Publish(finished, sink);
}

void PassStage::Restart(std::vector<core::PassEstimate>* finished, ClosedPassSink& sink) {
  Close(core::PassEnd::kGap, finished, sink);
  tracker_ = std::make_unique<core::PassTracker>(rules_.config);
}

// A manoeuvre split makes several passes of one recording: each gets the samples of its own span.
// A single pass gets the whole recording (a binned pass's span may start at its first bin's mean
// time, after its first sample).
void PassStage::Publish(std::vector<core::PassEstimate>* finished, ClosedPassSink& sink) {
  const std::span<const core::Sample> all(recorded_);
  for (core::PassEstimate& p : *finished) {
    p.index = next_pass_index_++;
    std::span<const core::Sample> own = all;
    if (finished->size() > 1) {
      const auto by_time = [](const core::Sample& a, std::int64_t t) { return a.t_ns < t; };
      const auto first = std::lower_bound(all.begin(), all.end(), p.t_first_ns, by_time);
      const auto last = std::lower_bound(first, all.end(), p.t_last_ns + 1, by_time);
      own = all.subspan(static_cast<std::size_t>(first - all.begin()),
                        static_cast<std::size_t>(last - first));
    }
    sink.OnClosedPass(p, own, truncated_);
  }
  finished->clear();
  recorded_.clear();  // keeps its capacity for the next pass
  truncated_ = false;
}

}  // namespace goniobias::service
