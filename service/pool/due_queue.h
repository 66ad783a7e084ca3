// A worker's channels whose estimate fell due, oldest first, and the rule that runs them without
// letting samples pile up behind (docs/service.md "Overload"): while the worker's queue is below
// the defer mark, estimates run until it reaches the mark again; above it, one runs per
// estimate_forced_every messages taken, so that every due channel is estimated eventually (FIFO
// order, a bounded number of messages per estimate). Deterministic: no clock.
//
// A ring over the worker's slots: each slot at most once, so it never fills. Worker thread only;
// never allocates after construction.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace goniobias::service {

class DueQueue {
 public:
  DueQueue(std::size_t slots, std::size_t defer_depth, std::uint32_t forced_every);

  // Queues slot `idx` once: a slot already waiting keeps its place, and its cadence stretches over
  // the samples that arrive meanwhile. by_period: queued by the period cadence (which runs it
  // without asking the estimator's own cadence). round: the worker round it fell due in.
  void Mark(std::uint32_t idx, bool by_period, std::uint64_t round);

  // What Take hands out: the slot, whether the period cadence queued it, the round it fell due.
  struct Due {
    std::uint32_t idx;
    bool by_period;
    std::uint64_t round;
  };
  // Runs the waiting estimates the rule allows now: run(Due) for each, in FIFO order.
  // queue_depth(): the worker's queue depth, read again after each estimate; taken: messages
  // taken in this round.
  template <typename Depth, typename Run>
  void RunAllowed(std::size_t taken, Depth queue_depth, Run run) {
    if (queue_depth() < defer_depth_) {
      forced_credit_ = 0;
      do {
        run(Take());
      } while (count_ > 0 && queue_depth() < defer_depth_);
      return;
    }
    forced_credit_ += taken;
    if (forced_credit_ >= forced_every_) {
      forced_credit_ = 0;
      run(Take());
    }
  }

  [[nodiscard]] std::size_t size() const { return count_; }
  [[nodiscard]] bool queued(std::uint32_t idx) const { return queued_[idx] != 0; }

 private:
  Due Take();

  std::vector<std::uint32_t> ring_;
  std::vector<std::uint8_t> queued_;     // by slot: in the ring
  std::vector<std::uint8_t> by_period_;  // by slot: queued by the period cadence
  std::vector<std::uint64_t> round_;     // by slot: the round in which it fell due
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  std::size_t defer_depth_;
  std::uint32_t forced_every_;
  std::uint64_t forced_credit_ = 0;  // messages taken since the last forced estimate
};

}  // namespace goniobias::service
