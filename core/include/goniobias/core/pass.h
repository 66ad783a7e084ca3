// Passes of one channel: the stretches of samples on one plane, each estimated as a whole.
//
// A channel (one target seen by one sensor) is not one plane: a satellite comes back on another
// pass hours later, an aircraft turns between straight legs. Fitting all of it as one plane gives
// a fit that does not converge, or triples with no root across a turn. So a channel's samples are
// split into passes
//   1. at a gap in sample time (gap_ns, default 60 s), as they arrive, and
//   2. at a manoeuvre, when the pass closes: a plane-change scan (binary segmentation of the
//      algebraic plane misfit, located, fitted on both sides and relocated with their common S)
//      that needs no triple and no fit across the turn, and accepts a split only when two planes
//      beat one by a chi-square(3) margin (split_false_alarm); neighbouring stretches one plane
//      explains as well are merged again (docs/sensors.md),
// and every pass gets one estimate from all of its samples (EstimateBias: the same statuses and
// validity tests as a window).
//
// Bounded memory (per channel): a pass is held as at most max_pass_bins bins. A bin is the mean
// of k consecutive samples (time, beta, alpha unwrapped about the bin's first sample) with sigma
// sqrt(sum sigma^2) / k; when the buffer is full, neighbouring bins are merged pairwise and k
// doubles. Over a bin's short arc the track is straight in (beta, alpha) to second order, so the
// mean is a sample of the same great circle with the noise of the mean: the bins carry the
// information of the raw samples (pass_test.cc: RMSE within 1.2 x the raw pass's CRLB). Cost: one
// accumulate per sample, one merge per doubling; memory max_pass_bins * sizeof(Sample).
//
// Thread safety: none (a channel belongs to one worker). Not allocation-free: the buffer is
// reserved at construction, estimates are returned in vectors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct PassConfig {
  std::int64_t gap_ns = 60'000'000'000LL;  // a larger step in sample time starts a new pass
  std::size_t max_pass_bins = 2048;        // memory bound of one pass (even, >= 64)
  bool split_manoeuvres = true;            // scan a closed pass for plane changes
  int min_segment_samples = 20;            // each side of a manoeuvre split keeps at least this
  double split_false_alarm = 1e-7;         // per scan, on planar data (chi-square(3) quantile)
  int max_manoeuvres_per_pass = 8;         // nested splits handled per pass
  EstimatorOptions estimator;              // the per-pass estimate
};

enum class PassEnd : std::uint8_t {
  kGap,        // the next sample came more than gap_ns later
  kManoeuvre,  // the plane changed (the next pass starts at the change)
  kOpen,       // the data ended (offline) or the pass is still open (live: provisional)
};
constexpr std::string_view ToString(PassEnd e) {
  switch (e) {
    case PassEnd::kGap:
      return "gap";
    case PassEnd::kManoeuvre:
      return "manoeuvre";
    case PassEnd::kOpen:
      return "open";
  }
  return "unknown";
}

struct PassEstimate {
  int index = 0;  // 0, 1, ... within the channel, in time order
  std::int64_t t_first_ns = 0, t_last_ns = 0;
  std::int64_t n_raw_samples = 0;  // samples that went into the pass
  int n_bins = 0;                  // points the estimate was computed from
  int bin_size = 1;                // raw samples per bin (1: unbinned)
  PassEnd end = PassEnd::kOpen;
  BiasEstimate estimate;  // over the whole pass
  [[nodiscard]] std::int64_t mid_t_ns() const { return t_first_ns + (t_last_ns - t_first_ns) / 2; }
};

// Index ranges [first, last) of the planar stretches of `samples` (one pass's samples), in time
// order, covering all of them. Preconditions (debug builds): valid samples, sigmas resolved, time
// order. Thread-safe; allocates the result.
struct SampleRange {
  int first = 0, last = 0;
};
std::vector<SampleRange> SplitAtManoeuvres(std::span<const Sample> samples,
                                           const PassConfig& config);

// The passes of one channel, fed sample by sample (live) or all at once (EstimatePasses).
class PassTracker {
 public:
  // Precondition: max_pass_bins even and >= 64, gap_ns in (0, kMaxAbsTimeNs]. Reserves the bin
  // buffer.
  explicit PassTracker(const PassConfig& config);

  // Adds one valid sample (CheckSample, which also bounds t_ns) with resolved sigmas, in time
  // order (the caller's check, as for EstimateBias). A sample more than gap_ns after the previous
  // one first closes the open pass; the closed pass's estimates (more than one when it held a
  // manoeuvre) are appended to `finished`. Returns true when it closed a pass.
  bool Add(const Sample& sample, std::vector<PassEstimate>* finished);

  // Closes the open pass (end of data, or the service's pass timeout) and appends its estimates.
  void Close(PassEnd end, std::vector<PassEstimate>* finished);

  // The open pass's binned samples (oldest first) and its raw count; pending samples of the
  // unfinished bin are not included.
  [[nodiscard]] std::span<const Sample> open_bins() const { return bins_; }
  [[nodiscard]] std::int64_t open_raw_samples() const { return raw_in_pass_; }
  [[nodiscard]] int next_index() const { return next_index_; }
  // Bytes this channel's pass state holds on the heap.
  [[nodiscard]] std::size_t heap_bytes() const {
    return bins_.capacity() * sizeof(Sample) + counts_.capacity() * sizeof(std::int32_t);
  }

 private:
  void FlushBin();
  void MergePairs();

  PassConfig config_;
  std::vector<Sample> bins_;
  std::vector<std::int32_t> counts_;  // raw samples per bin
  int bin_size_ = 1;
  // The unfinished bin: sums about its first sample.
  int pending_ = 0;
  std::int64_t pending_t0_ns_ = 0;
  // Offsets from pending_t0_ns_ summed in double: a bin of 2^14 samples spaced just under gap_ns
  // sums beyond int64 (exact below 2^53 ns, 104 days, so no realistic bin centre changes).
  double pending_dt_sum_ns_ = 0.0;
  double pending_alpha0_rad_ = 0.0;
  double sum_beta_ = 0.0, sum_dalpha_ = 0.0, sum_var_beta_ = 0.0, sum_var_alpha_ = 0.0;
  std::int64_t raw_in_pass_ = 0;
  std::int64_t pass_first_ns_ = 0, last_t_ns_ = 0;
  bool has_last_ = false;
  int next_index_ = 0;
};

// Every pass of one channel's samples (valid, sigmas resolved, time order), the last one closed
// with PassEnd::kOpen: what the service would publish for the same samples fed one by one.
std::vector<PassEstimate> EstimatePasses(std::span<const Sample> samples,
                                         const PassConfig& config = {});

}  // namespace goniobias::core
