// Passes of one channel (pass.h): the gap split as samples arrive, the bounded bins (vector means,
// internal/pass_bins.h) and one estimate per planar stretch when a pass closes (the manoeuvre
// scan is manoeuvre.cc).
#include "goniobias/core/pass.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "internal/expects.h"
#include "internal/pass_bins.h"

namespace goniobias::core {

using internal::AddBinToBin;
using internal::AddToBin;
using internal::BinSums;
using internal::Frame;
using internal::FrameCos;
using internal::FrameOf;
using internal::Represent;

PassTracker::PassTracker(const PassConfig& config)
    : config_(config),
      extent_limit_rad_(config.max_bin_extent_rad),
      extent_limit_cos_(std::cos(std::min(extent_limit_rad_, kPi))) {
  GONIOBIAS_EXPECTS(config.max_pass_bins >= 64 && config.max_pass_bins % 2 == 0);
  GONIOBIAS_EXPECTS(config.gap_ns > 0 && config.gap_ns <= kMaxAbsTimeNs);
  GONIOBIAS_EXPECTS(config.max_bin_extent_rad > 0.0);
  bins_.reserve(config_.max_pass_bins);
  counts_.reserve(config_.max_pass_bins);
  extents_.reserve(config_.max_pass_bins);
  pair_extents_.reserve(config_.max_pass_bins);
  scratch_.reserve(config_.max_pass_bins);
}

void PassTracker::FlushBin() {
  if (pending_.count == 0) return;
  bins_.push_back(Represent(pending_, pending_first_));
  counts_.push_back(pending_.count);
  extents_.push_back(static_cast<float>(std::acos(std::clamp(pending_min_cos_, -1.0, 1.0))));
  pending_ = BinSums{};
  if (bins_.size() >= config_.max_pass_bins) Compact();
}

void PassTracker::MergeNeighbours(double limit_rad) {
  // Merges neighbours (i, i + 1) whose merged extent (pair_extents_[i]) is within the limit, left
  // to right, each bin at most once per round.
  std::size_t out = 0;
  std::size_t i = 0;
  while (i < bins_.size()) {
    if (i + 1 < bins_.size() && pair_extents_[i] <= limit_rad) {
      BinSums sums;
      AddBinToBin(bins_[i], counts_[i], &sums);
      AddBinToBin(bins_[i + 1], counts_[i + 1], &sums);
      bins_[out] = Represent(sums, bins_[i]);
      counts_[out] = counts_[i] + counts_[i + 1];
      extents_[out] = pair_extents_[i];
      ++out;
      i += 2;
      continue;
    }
    bins_[out] = bins_[i];
    counts_[out] = counts_[i];
    extents_[out] = extents_[i];
    ++out;
    ++i;
  }
  bins_.resize(out);
  counts_.resize(out);
  extents_.resize(out);
}

void PassTracker::Compact() {
  // Down to three quarters of the buffer. The merges that widen bins least go first: every
  // neighbour pair within the extent limit, and when that frees too little (a pass whose frames
  // turn through more than the buffer holds at the limit: near the zenith), the pairs up to the
  // smallest extent that frees enough, which becomes the limit for the rest of the pass. Memory
  // stays bounded; the bins grow coarser only as far as the buffer needs. A pair's merged extent
  // is bounded by the angle between the representatives plus half of each bin's own (a track
  // moves monotonically along its circle).
  const std::size_t target = config_.max_pass_bins * 3 / 4;
  while (bins_.size() > target) {
    const std::size_t pairs = bins_.size() - 1;
    pair_extents_.resize(pairs);
    Frame prev = FrameOf(bins_[0].beta_rad, bins_[0].alpha_rad);
    for (std::size_t i = 0; i < pairs; ++i) {
      const Frame next = FrameOf(bins_[i + 1].beta_rad, bins_[i + 1].alpha_rad);
      const double between = std::acos(std::clamp(FrameCos(prev, next), -1.0, 1.0));
      pair_extents_[i] = static_cast<float>(between + 0.5 * (extents_[i] + extents_[i + 1]));
      prev = next;
    }
    const std::size_t need = bins_.size() - target;
    scratch_ = pair_extents_;  // reserved: no allocation
    std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(need - 1),
                     scratch_.end());
    extent_limit_rad_ = std::max(extent_limit_rad_, static_cast<double>(scratch_[need - 1]));
    MergeNeighbours(extent_limit_rad_);
  }
  extent_limit_cos_ = std::cos(std::min(extent_limit_rad_, kPi));
  bin_size_ *= 2;
}

bool PassTracker::Add(const Sample& sample, std::vector<PassEstimate>* finished) {
  GONIOBIAS_EXPECTS(CheckTime(sample.t_ns).ok());  // so that the differences below fit in int64
  bool closed = false;
  if (has_last_ && sample.t_ns - last_t_ns_ > config_.gap_ns) {
    Close(PassEnd::kGap, finished);
    closed = true;
  }
  if (raw_in_pass_ == 0) pass_first_ns_ = sample.t_ns;
  ++raw_in_pass_;
  last_t_ns_ = sample.t_ns;
  has_last_ = true;
  if (bin_size_ == 1 && pending_.count == 0 &&
      std::abs(sample.beta_rad) <= 0.5 * kPi - internal::kMinCosBeta) {
    // Until the first compaction every sample is a bin of its own, and such a bin is the sample
    // (Represent): no frame, no sums. Away from the zenith, as there.
    Sample bin = sample;
    bin.alpha_rad = std::remainder(sample.alpha_rad, 2.0 * kPi);
    bins_.push_back(bin);
    counts_.push_back(1);
    extents_.push_back(0.0f);
    if (bins_.size() >= config_.max_pass_bins) Compact();
    return closed;
  }
  const Frame f = FrameOf(sample.beta_rad, sample.alpha_rad);
  if (pending_.count > 0) {
    const double c = FrameCos(pending_first_frame_, f);
    if (c < extent_limit_cos_) {
      FlushBin();  // this sample would carry the bin past its extent limit
    } else {
      pending_min_cos_ = std::min(pending_min_cos_, c);
    }
  }
  if (pending_.count == 0) {
    pending_first_ = sample;
    pending_first_frame_ = f;
    pending_min_cos_ = 1.0;
  }
  AddToBin(sample, f, &pending_);
  if (pending_.count >= bin_size_) FlushBin();
  return closed;
}

void PassTracker::Close(PassEnd end, std::vector<PassEstimate>* finished) {
  FlushBin();
  if (bins_.empty()) return;
  const std::vector<SampleRange> ranges = SplitAtManoeuvres(bins_, config_);
  const std::span<const Sample> all(bins_);
  for (std::size_t r = 0; r < ranges.size(); ++r) {
    const SampleRange& range = ranges[r];
    PassEstimate p;
    p.index = next_index_++;
    const bool first = range.first == 0;
    const bool last = range.last == static_cast<int>(bins_.size());
    p.t_first_ns = first ? pass_first_ns_ : bins_[static_cast<std::size_t>(range.first)].t_ns;
    p.t_last_ns = last ? last_t_ns_ : bins_[static_cast<std::size_t>(range.last) - 1].t_ns;
    for (int i = range.first; i < range.last; ++i) {
      p.n_raw_samples += counts_[i];
      p.bin_size = std::max(p.bin_size, counts_[i]);
    }
    p.n_bins = range.last - range.first;
    p.end = last ? end : PassEnd::kManoeuvre;
    const std::span<const Sample> points =
        all.subspan(static_cast<std::size_t>(range.first), static_cast<std::size_t>(p.n_bins));
    p.estimate = EstimateBias(points, config_.estimator);
    if (config_.keep_bins) p.bins.assign(points.begin(), points.end());
    if (finished != nullptr) finished->push_back(std::move(p));
  }
  bins_.clear();
  counts_.clear();
  extents_.clear();
  bin_size_ = 1;
  extent_limit_rad_ = config_.max_bin_extent_rad;
  extent_limit_cos_ = std::cos(std::min(extent_limit_rad_, kPi));
  raw_in_pass_ = 0;
}

std::vector<PassEstimate> EstimatePasses(std::span<const Sample> samples,
                                         const PassConfig& config) {
  std::vector<PassEstimate> out;
  PassTracker tracker(config);
  for (const Sample& s : samples) tracker.Add(s, &out);
  tracker.Close(PassEnd::kOpen, &out);
  return out;
}

}  // namespace goniobias::core
