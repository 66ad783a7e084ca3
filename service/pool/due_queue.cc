#include "pool/due_queue.h"

namespace goniobias::service {

DueQueue::DueQueue(std::size_t slots, std::size_t defer_depth, std::uint32_t forced_every)
    : ring_(slots),
      queued_(slots, 0),
      by_period_(slots, 0),
      round_(slots, 0),
      defer_depth_(defer_depth),
      forced_every_(forced_every) {}

void DueQueue::Mark(std::uint32_t idx, bool by_period, std::uint64_t round) {
  by_period_[idx] = by_period_[idx] != 0 || by_period ? 1 : 0;
  if (queued_[idx] != 0) return;
  queued_[idx] = 1;
  round_[idx] = round;
  ring_[(head_ + count_) % ring_.size()] = idx;
  ++count_;
}

DueQueue::Due DueQueue::Take() {
  const std::uint32_t idx = ring_[head_];
  head_ = (head_ + 1) % ring_.size();
  --count_;
  const Due due{idx, by_period_[idx] != 0, round_[idx]};
  queued_[idx] = 0;
  by_period_[idx] = 0;
  return due;
}

}  // namespace goniobias::service
