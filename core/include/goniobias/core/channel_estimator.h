// Streaming form of the estimator for one channel: a bounded sliding window (by count and by time)
// of accepted samples, and a cadence that says when to re-estimate.
//
// Thread safety: none. A channel belongs to exactly one worker (service/), which is what makes the
// hot path lock-free. Memory is fixed at construction: Add() never allocates (tested).
// Estimate() runs EstimateBias (triples + ML fit + validity checks); the fit's workspace is
// thread-local, one per worker (112 bytes per sample of the largest window it has seen), so a
// channel carries nothing but its ring. Costs (Release, docs/accuracy.md): Add ~11-15 ns,
// Estimate of a full 256-sample window ~53 us.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct ChannelConfig {
  std::size_t window_samples = 256;            // ring capacity: newest samples kept
  std::int64_t window_ns = 0;                  // > 0: also drop samples older than newest - this
  std::size_t min_samples = 12;                // no estimate below this many samples
  std::uint32_t recompute_every_samples = 32;  // cadence by count (0 = off)
  std::int64_t recompute_every_ns = 0;         // cadence by sample time (0 = off)
  double default_sigma_beta_rad = 10.0 * kArcsecToRad;   // for samples whose sigma is 0
  double default_sigma_alpha_rad = 10.0 * kArcsecToRad;  // for samples whose sigma is 0
  SampleBounds bounds;  // plausibility of each sample (Add refuses what lies outside)
  // Where the reported sigma's noise level comes from (estimator.h, SigmaSource). Unset: declared
  // while every sample in the window carries its own sigmas, residuals as soon as one of them
  // took a default_sigma_* (the default is then only a placeholder weight). When set it overrides
  // estimator.sigma_source.
  std::optional<SigmaSource> sigma_source;
  EstimatorOptions estimator;
  // > 0: a step in sample time above this starts a new pass (PassConfig::gap_ns; the service
  // sets it from passes.gap_s) and empties the window first, so that no estimate is fitted
  // across the passes of a channel: their samples lie on different planes, and one fit over
  // them can come out `ok` and wrong (docs/sensors.md). 0 = windows span gaps.
  std::int64_t pass_gap_ns = 0;
};

// One bad field of a configuration: its name as in ChannelConfig ("min_samples",
// "fit.max_iterations"; "recompute_every" for the pair of cadences) and what it must satisfy.
// Both are static strings.
struct ConfigProblem {
  std::string_view field;
  std::string_view message;
};
using ConfigProblems = std::vector<ConfigProblem>;

// Checks a configuration as a whole: ok, or every bad field at once (in declaration order).
// Thread-safe. Allocates only to report problems (not a hot path).
Result<void, ConfigProblems> Validate(const ChannelConfig& config);

// A sample as a channel takes it, the one rule of every path (the live pool, `goniobias
// estimate`, a checkpoint's refill): CheckSample, then config.bounds on the sample as read (a zero
// sigma means "not given"), then alpha normalised to [-pi, pi) and each zero sigma replaced by the
// channel's default. Errors: kNonFinite, kBetaOutOfRange, kInvalidSigma, kTimeOutOfRange,
// kSigmaOutOfBounds, kAlphaOutOfRange. Thread-safe, never allocates.
Result<Sample> ResolveSample(const Sample& as_read, const ChannelConfig& config);

class ChannelEstimator {
 public:
  // Precondition (checked in debug builds): Validate(config) is ok. Allocates the ring.
  explicit ChannelEstimator(const ChannelConfig& config);

  // Validates and stores one sample, resolved by ResolveSample (alpha normalised, zero sigmas take
  // the defaults and mark the sample as carrying no sigma of its own, see
  // ChannelConfig::sigma_source), and returns it as stored: the sample the caller's passes and
  // corrections use, so that no caller resolves a sample by a rule of its own. A sample more
  // than pass_gap_ns after the newest one empties the window first (the cadence goes on).
  // Errors, when the sample is refused (the window is then unchanged): ResolveSample's, and
  // kTimeBackwards. Never allocates (the per-sample hot path).
  Result<Sample> Add(const Sample& sample);

  // Starts the count cadence `offset` samples in (modulo recompute_every_samples), so that channels
  // started together do not all estimate in lockstep: the service passes a hash of the channel
  // id. Without it a station of K channels published round robin crosses every channel's cadence
  // within one round, and each worker then computes a burst of estimates while samples wait
  // behind it (bench/run.sh latency). Call before the first Add(). Never allocates.
  // The first estimate then comes after min_samples + (offset mod recompute_every_samples)
  // samples instead of after min_samples, and the count cadence runs from there: the spread
  // survives min_samples (offsetting the count alone did not: every channel whose offset exceeded
  // recompute_every - min_samples became due at exactly min_samples).
  // Precondition (checked in debug builds): no sample accepted yet.
  void StaggerCadence(std::uint32_t offset);

  // Empties the window and forgets the newest time, so that samples of a new timeline (a
  // publisher whose clock was reset, a replay) are accepted again; the counts (accepted()) and
  // the cadence's stagger stay. Never allocates.
  void Restart();

  // Checkpoints (a service that restarts resumes from full windows): the window as stored,
  // oldest first (alpha normalised, zero sigmas replaced by the defaults), and per sample whether
  // a sigma took the default. Allocates into the caller's vectors.
  void CopyWindow(std::vector<Sample>* samples, std::vector<std::uint8_t>* sigma_defaulted) const;

  // Adds one sample of CopyWindow's output, as Add() does (the same checks and errors), keeping
  // its defaulted-sigma mark. The cadence counts it: a refilled full window is due at once.
  Status Readd(const Sample& stored, bool sigma_defaulted);

  // True when enough samples arrived since the last Estimate() (by count or by time).
  [[nodiscard]] bool EstimateDue() const;

  // Estimates from the current window (oldest to newest) and restarts the cadence. `scratch` is a
  // buffer the caller owns (one per worker) so that channels do not each carry a copy.
  BiasEstimate Estimate(std::vector<Sample>& scratch);

  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] std::uint64_t accepted() const { return accepted_; }
  [[nodiscard]] std::int64_t last_t_ns() const { return last_t_ns_; }
  [[nodiscard]] const ChannelConfig& config() const { return config_; }
  // Bytes this channel holds on the heap (the ring and its per-slot sigma-defaulted flags).
  [[nodiscard]] std::size_t heap_bytes() const {
    return ring_.capacity() * sizeof(Sample) + defaulted_.capacity();
  }

 private:
  const Sample& at(std::size_t i) const { return ring_[(head_ + i) % ring_.size()]; }

  ChannelConfig config_;
  std::vector<Sample> ring_;
  std::vector<std::uint8_t> defaulted_;  // per ring slot: 1 when a sigma took the default
  std::size_t n_defaulted_ = 0;          // such samples in the window
  std::size_t head_ = 0;                 // index of the oldest sample
  std::size_t size_ = 0;
  std::uint64_t accepted_ = 0;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
  std::uint32_t since_estimate_ = 0;
  std::uint64_t first_due_samples_ = 0;  // no estimate before this many accepted (StaggerCadence)
  std::int64_t last_estimate_t_ns_ = 0;
};

}  // namespace goniobias::core
