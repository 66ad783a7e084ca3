#include "pipeline/seq_tracker.h"

#include <algorithm>

namespace goniobias::service {

SeqClass SeqTracker::Classify(std::uint64_t seq, ChannelCounters& cc) {
  if (!has_seen_seq_) {
    has_seen_seq_ = true;
    max_seen_seq_ = seq;
    seen_mask_ = 1;
    return SeqClass::kNew;
  }
  if (seq > max_seen_seq_) {
    const std::uint64_t ahead = seq - max_seen_seq_;  // >= 1, no wrap-around
    std::uint64_t missing = ahead - 1;
    const std::uint64_t overflow =
        cc.rejected[static_cast<std::size_t>(RejectReason::kQueueOverflow)].load(
            std::memory_order_relaxed);
    const std::uint64_t credit = std::min(missing, overflow - overflow_credited_);
    overflow_credited_ += credit;
    missing -= credit;
    if (missing > 0) Bump(cc.seq_gaps, missing);
    seen_mask_ = ahead >= kSeenBits ? 1 : (seen_mask_ << ahead) | 1;
    max_seen_seq_ = seq;
    return SeqClass::kNew;
  }
  const std::uint64_t behind = max_seen_seq_ - seq;
  if (behind >= kSeenBits) return SeqClass::kOld;
  const std::uint64_t bit = std::uint64_t{1} << behind;
  if ((seen_mask_ & bit) != 0) return SeqClass::kDuplicate;
  seen_mask_ |= bit;
  const std::uint64_t gaps = cc.seq_gaps.load(std::memory_order_relaxed);
  if (gaps > 0) cc.seq_gaps.store(gaps - 1, std::memory_order_relaxed);
  Bump(cc.seq_reordered);
  return SeqClass::kLate;
}

bool SeqTracker::NewTimeline(std::int64_t t_ns, const SeqRules& rules) {
  const std::uint32_t need = rules.timeline_reset_after;
  if (need == 0) return false;
  backwards_run_ = (backwards_run_ > 0 && t_ns > backwards_last_t_ns_) ? backwards_run_ + 1 : 1;
  backwards_last_t_ns_ = t_ns;
  if (backwards_run_ < need) return false;
  backwards_run_ = 0;
  return true;
}

// Within refill_samples of the checkpointed seq: a history of that depth that reaches the
// checkpoint goes no further back.
bool SeqTracker::TakeAsRefill(std::uint64_t seq, std::int64_t t_ns, const SeqRules& rules) {
  if (refill_left_ == 0) return false;
  const bool in_reach = last_seq_ - seq < rules.refill_samples;
  const bool in_order = refill_taken_ == 0 || (seq > refill_last_seq_ && t_ns >= refill_last_t_ns_);
  if (!in_reach || !in_order) {
    refill_left_ = 0;
    return false;
  }
  --refill_left_;
  ++refill_taken_;
  refill_last_seq_ = seq;
  refill_last_t_ns_ = t_ns;
  return true;
}

void SeqTracker::StartTimeline(std::uint64_t seq, ChannelCounters& cc) {
  has_seq_ = false;
  max_seen_seq_ = seq;
  seen_mask_ = 1;
  Bump(cc.timeline_resets);
}

void SeqTracker::Accept(std::uint64_t seq, bool new_run) {
  backwards_run_ = 0;
  last_seq_ = seq;
  has_seq_ = true;
  if (new_run) {
    // Otherwise the seen-window stays on the old run, and the next 64 seqs of this one (below
    // the old run's highest) would be refused duplicate_seq.
    max_seen_seq_ = seq;
    seen_mask_ = 1;
    refill_left_ = 0;
  }
}

void SeqTracker::Restore(std::uint64_t last_seq, const SeqRules& rules) {
  last_seq_ = last_seq;
  has_seq_ = true;
  max_seen_seq_ = last_seq;
  has_seen_seq_ = true;
  seen_mask_ = ~std::uint64_t{0};
  refill_left_ = rules.refill_samples;
}

}  // namespace goniobias::service
