// One channel's passes (docs/sensors.md): the pass tracker fed with the channel's accepted
// samples (resolved: core::ResolveSample), the channel's pass index (0, 1, ... across timelines
// and restarts), and for a channel of a station sensor the raw samples of its open pass, handed
// over with each pass that closes (joint tracks). The pool's workers and `goniobias estimate` run
// a channel's passes through this one class. One channel, one driving thread.
//
// Allocation: the tracker's bins and the recording (max_pass_samples) are reserved at
// construction; Add allocates only when a pass closes (its estimate).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "goniobias/core/pass.h"
#include "goniobias/core/types.h"

namespace goniobias::service {

// What a channel's pass stage is configured with (PassOptions).
struct PassRules {
  core::PassConfig config;      // its estimator is the channel's (the pool and `estimate` set it)
  bool record_samples = false;  // a station sensor's channel (joint tracks)
  std::uint32_t max_pass_samples = 8192;  // the recording's bound; beyond it: truncated
};

// Receives each pass the stage closes, numbered, with the recorded samples of its own span (empty
// when not recording) and whether recording stopped at max_pass_samples. The span is valid during
// the call only.
class ClosedPassSink {
 public:
  virtual ~ClosedPassSink() = default;
  virtual void OnClosedPass(const core::PassEstimate& pass, std::span<const core::Sample> samples,
                            bool truncated) = 0;
};

class PassStage {
 public:
  // `next_pass_index`: the index of the channel's next pass (a restart's, from the store).
  PassStage(const PassRules& rules, int next_pass_index);

  // An accepted sample in time order. A gap closes the open pass first: it goes to `sink` before
  // `s` opens the next. `finished`: the caller's scratch (reserved), left empty.
  void Add(const core::Sample& s, std::vector<core::PassEstimate>* finished, ClosedPassSink& sink);

  // Closes the open pass, if any (kGap: the idle timeout or a new timeline; kOpen: the end of the
  // data or of the service), and hands it to `sink`.
  void Close(core::PassEnd end, std::vector<core::PassEstimate>* finished, ClosedPassSink& sink);

  // A new timeline: the open pass ends where the old timeline did and the tracker starts over (it
  // needs time order); the pass index keeps counting. Allocates the new tracker.
  void Restart(std::vector<core::PassEstimate>* finished, ClosedPassSink& sink);

  [[nodiscard]] bool open() const { return tracker_->open_raw_samples() > 0; }
  [[nodiscard]] int next_pass_index() const { return next_pass_index_; }

 private:
  void Publish(std::vector<core::PassEstimate>* finished, ClosedPassSink& sink);

  const PassRules& rules_;
  std::unique_ptr<core::PassTracker> tracker_;
  int next_pass_index_;
  std::vector<core::Sample> recorded_;  // the open pass's raw samples (record_samples)
  bool truncated_ = false;
};

}  // namespace goniobias::service
