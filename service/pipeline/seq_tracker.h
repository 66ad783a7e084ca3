// What a channel's seq numbers say of each sample: new, a duplicate, a late arrival that fills a
// gap, or one further back than the channel remembers (a publisher that started over, or a
// writer's history refilling a restart); and when a run of samples older than the window's newest
// is a new timeline rather than stray samples. One channel, one driving thread, no allocation.
//
// Counted into the channel's counters as it decides: seq_gaps keeps to its meaning (seq values
// never received: not this service's own queue_overflow drops, and taken back when a late sample
// fills its gap, then counted seq_reordered), timeline_resets when a new timeline starts.
#pragma once

#include <cstdint>

#include "pipeline/channel_counters.h"

namespace goniobias::service {

// The seq rules of a channel (PoolOptions::timeline_reset_after, refill_samples).
struct SeqRules {
  std::uint32_t timeline_reset_after = 16;  // 0 = never a new timeline
  std::uint32_t refill_samples = 0;         // 0 = a restored channel takes no refill
};

enum class SeqClass : std::uint8_t {
  kNew,        // above every seq received
  kDuplicate,  // received before
  kLate,       // skipped (counted a gap) and arrived after all
  kOld,        // further back than the seen-window remembers
};

class SeqTracker {
 public:
  // Places a non-zero seq against what the channel received so far (valid or not) and counts
  // seq_gaps / seq_reordered in `cc`.
  SeqClass Classify(std::uint64_t seq, ChannelCounters& cc);

  // Counts a `time_backwards` refusal at `t_ns` into the channel's current run; true when the run
  // is long enough, and in time order among itself, to be a new timeline (the run then restarts).
  bool NewTimeline(std::int64_t t_ns, const SeqRules& rules);

  // A sample of a restored channel's checkpointed past from a writer's history: within
  // refill_samples of the checkpointed seq and after the refill's previous sample in seq and time,
  // at most refill_samples of them. Anything else ends the refill for good.
  bool TakeAsRefill(std::uint64_t seq, std::int64_t t_ns, const SeqRules& rules);

  // A new timeline from `seq` on (the caller restarts the window): gaps are counted within one
  // timeline. Counts timeline_resets.
  void StartTimeline(std::uint64_t seq, ChannelCounters& cc);

  // The sample of `seq` was accepted. `new_run`: it was an old seq (kOld) on a time that goes
  // on, so a new seq run starts there (its successors are new, not duplicates).
  void Accept(std::uint64_t seq, bool new_run);

  // A newer seq arrived: a publisher's history comes in seq order, so the refill is over.
  void EndRefill() { refill_left_ = 0; }

  // A restored channel (a checkpoint): everything up to `last_seq` was received by the instance
  // before, so a seq below it that comes again is a duplicate, not a late arrival.
  void Restore(std::uint64_t last_seq, const SeqRules& rules);

  // The last accepted seq (what a checkpoint keeps).
  [[nodiscard]] bool has_seq() const { return has_seq_; }
  [[nodiscard]] std::uint64_t last_seq() const { return last_seq_; }

 private:
  static constexpr std::uint64_t kSeenBits = 64;
  std::uint64_t last_seq_ = 0;  // the last accepted seq
  bool has_seq_ = false;
  std::uint64_t max_seen_seq_ = 0;  // highest seq received, valid or not
  bool has_seen_seq_ = false;
  // Which of the kSeenBits seq values up to max_seen_seq_ arrived (bit i: max_seen_seq_ - i).
  std::uint64_t seen_mask_ = 0;
  std::uint64_t overflow_credited_ = 0;  // queue_overflow drops already taken off the gaps
  // The current run of `time_backwards` refusals (evidence of a new timeline).
  std::uint32_t backwards_run_ = 0;
  std::int64_t backwards_last_t_ns_ = 0;
  // Restored channels: samples of the checkpointed past a publisher may still send.
  std::uint32_t refill_left_ = 0;
  std::uint32_t refill_taken_ = 0;
  std::uint64_t refill_last_seq_ = 0;
  std::int64_t refill_last_t_ns_ = 0;
};

}  // namespace goniobias::service
