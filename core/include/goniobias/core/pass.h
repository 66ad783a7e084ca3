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
// Bounded memory (per channel): a pass is held as at most max_pass_bins bins. A bin stands for up
// to k consecutive samples: its direction is the normalised sum of their unit vectors, its sigmas
// those of that mean projected on its own frame, its time their mean. A sum of directions on one
// great circle lies on that circle whatever the spread, so the bins keep the plane the estimate
// rests on; a mean taken in (beta, alpha), as before, left it near the zenith by arcminutes and
// read as bias and as manoeuvres. A bin is also bounded in extent (max_bin_extent_rad, the angle
// its members' frames turn through), because the bias shift beta - S bends a bin's direction at
// second order in its extent (internal/pass_bins.h gives the bound). When the buffer is full,
// neighbouring bins within the extent limit merge and k doubles; a pass whose frames turn through
// more than the buffer holds at that limit (near the zenith) raises the limit just as far as it
// must. The estimate from the bins is at the raw
// samples' bound (pass_binning_test.cc: legs 70-89.5 deg, low legs, orbits, bin sizes 1-64).
// Cost: a frame (two sincos) and a few sums per sample, one merge round per doubling; memory
// max_pass_bins * kHeapBytesPerBin.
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
#include "goniobias/core/pass_bin.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct PassConfig {
  std::int64_t gap_ns = 60'000'000'000LL;  // a larger step in sample time starts a new pass
  std::size_t max_pass_bins = 2048;        // memory bound of one pass (even, >= 64)
  // Extent bound of one bin: the angle its members' directions and elevation axes turn through.
  // Near the zenith the azimuth turns fast, so bins there stay small.
  double max_bin_extent_rad = 0.1 * kDegToRad;
  bool split_manoeuvres = true;     // scan a closed pass for plane changes
  int min_segment_samples = 20;     // each side of a manoeuvre split keeps at least this
  double split_false_alarm = 1e-7;  // per scan, on planar data (chi-square(3) quantile)
  int max_manoeuvres_per_pass = 8;  // nested splits handled per pass
  EstimatorOptions estimator;       // the per-pass estimate
  // Hand each closed pass's bins out with its estimate (PassEstimate::bins): the sensor's
  // pointing model refits over them (pointing_model.h). Off: no copy is made.
  bool keep_bins = false;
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
  int bin_size = 1;                // raw samples in its largest bin (1: unbinned)
  PassEnd end = PassEnd::kOpen;
  BiasEstimate estimate;     // over the whole pass
  std::vector<Sample> bins;  // the points the estimate came from, when PassConfig::keep_bins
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
  // Bytes this channel's pass state holds on the heap, and what one bin of max_pass_bins costs.
  static constexpr std::size_t kHeapBytesPerBin =
      sizeof(Sample) + sizeof(std::int32_t) + 3 * sizeof(float);
  [[nodiscard]] std::size_t heap_bytes() const {
    return bins_.capacity() * sizeof(Sample) + counts_.capacity() * sizeof(std::int32_t) +
           (extents_.capacity() + pair_extents_.capacity() + scratch_.capacity()) * sizeof(float);
  }

 private:
  void FlushBin();
  void Compact();
  void MergeNeighbours(double limit_rad);

  PassConfig config_;
  std::vector<Sample> bins_;
  std::vector<std::int32_t> counts_;  // raw samples per bin
  std::vector<float> extents_;        // each bin's extent (rad)
  // Compaction's scratch (reserved): each neighbour pair's merged extent, and a copy to select in.
  std::vector<float> pair_extents_, scratch_;
  int bin_size_ = 1;
  double extent_limit_rad_;  // max_bin_extent_rad, raised when a pass outgrows the buffer
  double extent_limit_cos_;  // its cosine (capped at pi), what every Add compares against
  // The unfinished bin: its sums, its first sample and frame, and how far its members turned.
  PassBinSums pending_;
  Sample pending_first_;
  PassBinFrame pending_first_frame_;
  double pending_min_cos_ = 1.0;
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
