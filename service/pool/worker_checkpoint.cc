// A worker's side of the window checkpoints (checkpoint.h): the seed of a restored channel before
// the thread starts, and the copy of its channels' windows when a snapshot is asked for.
#include "pool/worker.h"

namespace goniobias::service {

void WorkerPool::Worker::Seed(std::uint32_t idx, const ChannelCheckpoint& c, RestoreReport* r) {
  ChannelPipeline& st = CreateState(idx);
  for (std::size_t i = 0; i < c.window.size(); ++i) {
    const bool defaulted = i < c.sigma_defaulted.size() && c.sigma_defaulted[i] != 0;
    if (st.estimator().Readd(c.window[i], defaulted)) {
      ++r->samples;
    } else {
      ++r->samples_refused;
    }
  }
  if (c.has_seq) st.RestoreSeq(c.last_seq);
  if (st.estimator().size() > 0) {
    pool_->channels_[idx].last_sample_t_ns.store(st.estimator().last_t_ns(),
                                                 std::memory_order_relaxed);
    st.MarkDirty();
    // Due now, whatever the count cadence says: the point of the checkpoint is an estimate
    // from the full window at once (queued as the period cadence queues, which runs it
    // without asking the estimator's cadence).
    if (st.estimator().size() >= st.estimator().config().min_samples) MarkDue(idx, true);
  }
  TrackActivity(idx, Now());  // owned, and its expiry counts from the restart
  ++r->channels;
}

bool WorkerPool::Worker::TakeSnapshot(std::vector<ChannelCheckpoint>* out) noexcept {
  try {
    for (const std::uint32_t idx : owned_) {
      if (!states_[idx]) continue;  // failed or released
      const ChannelPipeline& st = *states_[idx];
      if (st.estimator().size() == 0) continue;
      ChannelCheckpoint& c = out->emplace_back();
      c.channel_id = std::string(pool_->registry_.id(idx));
      c.last_seq = st.seq().last_seq();
      c.has_seq = st.seq().has_seq();
      st.estimator().CopyWindow(&c.window, &c.sigma_defaulted);
    }
  } catch (...) {
    // Out of memory while copying: this worker's channels are left out of this checkpoint
    // (the previous file stays until a complete one replaces it: see Snapshot's caller).
    Bump(counters.snapshot_errors);
    return false;
  }
  return true;
}

bool WorkerPool::Worker::MoveSnapshot(std::vector<ChannelCheckpoint>* out) {
  for (ChannelCheckpoint& c : snapshot_) out->push_back(std::move(c));
  snapshot_.clear();
  return snapshot_ok_;
}

void WorkerPool::Worker::AnswerSnapshot() {
  const std::uint64_t r = snapshot_requested_.load(std::memory_order_acquire);
  snapshot_.clear();
  snapshot_ok_ = TakeSnapshot(&snapshot_);
  // Release pairs with SnapshotReady's acquire: the copy is complete when seen. SYNC POINT.
  snapshot_done_.store(r, std::memory_order_release);
}

}  // namespace goniobias::service
