// A worker's channels: each message into its channel's pipeline with one channel's failure kept
// from the others, the compensated samples batched for the sink, the passes closed by the idle
// timeout and at the end, the channels' lifecycle (owned from the first message until retired),
// and the estimates: marked due by count, sample time or the period, run from the due queue.
#include <cstdio>
#include <exception>
#include <string>

#include "pool/channel_hash.h"
#include "pool/worker.h"

namespace goniobias::service {

// One channel's failure must not stop the worker: an exception in its processing (a window it
// cannot allocate, a bug on its data) fails that channel alone, with the reason in its status.
void WorkerPool::Worker::Process(const WorkerMessage& m, std::int64_t now_ns) {
  TrackActivity(m.channel_index, now_ns);
  ChannelCounters& cc = pool_->channels_[m.channel_index];
  if (cc.failed.load(std::memory_order_relaxed)) {
    Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kChannelError)]);
    return;
  }
  try {
    ProcessSample(m, now_ns);
  } catch (const std::exception& e) {
    Fail(m.channel_index, e.what());
  } catch (...) {
    Fail(m.channel_index, "unknown exception");
  }
}

void WorkerPool::Worker::ProcessSample(const WorkerMessage& m, std::int64_t now_ns) {
  std::unique_ptr<ChannelPipeline>& slot = states_[m.channel_index];
  if (!slot) CreateState(m.channel_index);  // first sample: the one allocation per channel
  ChannelPipeline& st = *slot;
  const std::optional<core::Sample> resolved =
      st.Add(m.input, now_ns, pool_->channels_[m.channel_index], out_);
  if (!resolved) return;
  // After the pass tracking: a pass this sample closed has updated the sensor's estimate.
  if (pool_->options_.compensation) AddCorrected(m.channel_index, st, m.input, *resolved);
  // Not estimated here: the estimate waits in the due FIFO until the queue has room (RunDue).
  if (st.estimator().EstimateDue()) MarkDue(m.channel_index, false);
}

void WorkerPool::Worker::Fail(std::uint32_t idx, const char* what) noexcept {
  ChannelCounters& cc = pool_->channels_[idx];
  std::snprintf(cc.failure, sizeof cc.failure, "%s", what);
  cc.failed.store(true, std::memory_order_release);  // pairs with the readers' acquire
  states_[idx].reset();  // give its memory back; the slot stays taken (its counters live on)
  Bump(counters.channel_errors);
}

// The state of a channel as its first sample (or its checkpoint) creates it: the window, the
// pass stage and its sensor when passes are on. Allocates.
ChannelPipeline& WorkerPool::Worker::CreateState(std::uint32_t idx) {
  // The cadence offset uses hash bits that neither the worker nor the shard choice uses.
  const std::string_view id = pool_->registry_.id(idx);
  const std::uint64_t h = Fnv1a64(id);
  std::unique_ptr<ChannelPipeline>& slot = states_[idx];
  slot = std::make_unique<ChannelPipeline>(id, pool_->options_.channel, pool_->seq_rules_,
                                           static_cast<std::uint32_t>(h >> 40));
  Bump(counters.channels);
  if (pool_->options_.passes.enabled) StartPasses(idx, *slot);
  return *slot;
}

// The channel's pass stage and its sensor's pipeline (created on the sensor's first channel,
// from its restored state when the store had one).
void WorkerPool::Worker::StartPasses(std::uint32_t idx, ChannelPipeline& st) {
  const PoolOptions& o = pool_->options_;
  const std::string_view id = pool_->registry_.id(idx);
  const std::string_view sensor = core::SensorIdOf(id, o.sensor_map);
  auto it = sensors_.find(sensor);
  if (it == sensors_.end()) {
    const auto r = o.passes.restored_sensors.find(sensor);
    it = r != o.passes.restored_sensors.end()
             ? sensors_.try_emplace(std::string(sensor), r->second).first
             : sensors_.try_emplace(std::string(sensor), o.passes.sensor).first;
  }
  const bool joint = o.passes.joint_sensors.contains(it->first);
  int next_pass_index = 0;
  if (const auto r = o.passes.restored_next_pass_index.find(id);
      r != o.passes.restored_next_pass_index.end()) {
    next_pass_index = std::max(next_pass_index, r->second);
  }
  st.StartPasses(joint ? pool_->joint_pass_rules_ : pool_->pass_rules_, &it->second, it->first,
                 next_pass_index);
}

// ---- Compensation (PoolOptions::compensation) ----------------------------------------------

// The accepted sample with its correction, into the worker's batch of the channel (a sample of
// another channel, or a full batch, sends the batch first). Never allocates (reserved).
void WorkerPool::Worker::AddCorrected(std::uint32_t idx, const ChannelPipeline& st,
                                      const InputSample& in, const core::Sample& resolved) {
  if (corrected_channel_ != idx || corrected_.size() == kMaxCorrectedBatch) FlushCorrected();
  corrected_channel_ = idx;
  corrected_.push_back(st.Correct(in, resolved));
}

void WorkerPool::Worker::FlushCorrected() noexcept {
  if (corrected_.empty()) return;
  const std::string_view channel = pool_->registry_.id(corrected_channel_);
  Bump(counters.corrected_samples, corrected_.size());
  if (pool_->sink_ != nullptr) {
    pool_->sink_->OnCorrected(channel, core::SensorIdOf(channel, pool_->options_.sensor_map),
                              index_, corrected_);
  }
  corrected_.clear();
}

// ---- Passes (PoolOptions::passes) ----------------------------------------------------------

// The pass timeout: a channel idle (steady clock) longer than the timeout has finished its pass.
void WorkerPool::Worker::CloseIdlePasses(std::int64_t now_ns) {
  const PassOptions& o = pool_->options_.passes;
  const std::int64_t timeout_ns =
      o.idle_timeout_ms > 0 ? o.idle_timeout_ms * 1'000'000 : o.config.gap_ns;
  for (std::uint32_t idx : owned_) {
    if (!states_[idx]) continue;  // failed
    ChannelPipeline& st = *states_[idx];
    if (st.PassIdle(now_ns, timeout_ns)) GuardedClose(idx, st, core::PassEnd::kGap);
  }
}

// End of service: every open pass is published, as `goniobias estimate` closes the last one.
void WorkerPool::Worker::CloseAllPasses() {
  for (std::uint32_t idx : owned_) {
    if (states_[idx]) GuardedClose(idx, *states_[idx], core::PassEnd::kOpen);
  }
}

// A pass closed outside the per-sample guard (Process): an exception fails the channel alone.
void WorkerPool::Worker::GuardedClose(std::uint32_t idx, ChannelPipeline& st,
                                      core::PassEnd end) noexcept {
  try {
    st.ClosePass(end, out_);
  } catch (const std::exception& e) {
    Fail(idx, e.what());
  } catch (...) {
    Fail(idx, "unknown exception in a pass estimate");
  }
}

// --- Channel lifecycle (worker side) ---------------------------------------------------------
// A slot is this worker's from the first message it dequeues for it until it sends the slot back
// in a RetireNote; the producer rewrites the slot only after taking that note, and only if no
// message for it is still in flight. Everything the worker keeps per channel is indexed by slot,
// so it must all be dropped in ReleaseChannelState before the note leaves.

// Every dequeued message, valid or not: the channel is alive, and the count goes in the note.
void WorkerPool::Worker::TrackActivity(std::uint32_t idx, std::int64_t now_ns) {
  ++pool_->processed_[idx];
  activity_ns_[idx] = now_ns;
  if (tracked_[idx] == 0) {  // a new channel, or one that came back after its retirement
    tracked_[idx] = 1;
    owned_.push_back(idx);  // reserved for max_channels: never allocates
  }
}

// Retires every owned channel idle for expiry_ns (nothing dequeued for it), compacting owned_.
// A channel waiting in the due queue is left for the next check: the queue holds each slot at
// most once, and a retired slot reused by a new channel would otherwise take its place there.
void WorkerPool::Worker::ExpireIdle(std::int64_t now_ns, std::int64_t expiry_ns) {
  std::size_t keep = 0;
  for (const std::uint32_t idx : owned_) {
    if (due_.queued(idx) || now_ns - activity_ns_[idx] < expiry_ns || !RetireChannel(idx, now_ns)) {
      owned_[keep++] = idx;
    }
  }
  owned_.resize(keep);  // shrinking: never allocates
}

// Publishes the channel's final estimate (when it has news), drops its state and hands the slot
// back. False when the note could not be queued: the channel stays owned and is tried again.
bool WorkerPool::Worker::RetireChannel(std::uint32_t idx, std::int64_t now_ns) {
  if (states_[idx] && states_[idx]->dirty()) Estimate(idx, *states_[idx], now_ns, true);
  ReleaseChannelState(idx);
  const RetireNote note{idx, pool_->registry_.generation(idx), pool_->processed_[idx]};
  // SYNC POINT: the queue's release/acquire hands the slot (its counters, processed_) to the
  // producer; nothing of the slot is touched here afterwards unless a new message arrives.
  if (!retire_queue_.try_enqueue(retire_token_, note)) return false;
  tracked_[idx] = 0;
  pool_->retire_pending_.fetch_add(1, std::memory_order_release);
  return true;
}

// Drops everything this worker keeps for the channel in slot `idx`: its pipeline (the window,
// which returns its memory, the seq and timeline tracking, the cadence, the pass stage: its open
// pass is published first, as at the end of service; the sensor's pipeline is the sensor's, not
// the channel's, and stays).
void WorkerPool::Worker::ReleaseChannelState(std::uint32_t idx) {
  if (states_[idx] && states_[idx]->has_passes()) {
    GuardedClose(idx, *states_[idx], core::PassEnd::kOpen);
  }
  if (states_[idx]) {
    states_[idx].reset();
    counters.channels.store(counters.channels.load(std::memory_order_relaxed) - 1,
                            std::memory_order_relaxed);
  }
}

// --- Estimates -------------------------------------------------------------------------------

void WorkerPool::Worker::MarkDue(std::uint32_t idx, bool by_period) {
  due_.Mark(idx, by_period, round_);
  counters.estimates_pending.store(due_.size(), std::memory_order_relaxed);
}

// Period cadence (steady clock): queues the channels with new samples whose last estimate is
// older than period_ns. Only marks (a few ns per channel), so a pass over 10,000 channels does
// not hold samples behind ~0.5 s of estimates as running them in place did.
void WorkerPool::Worker::MarkPeriodDue(std::int64_t now_ns, std::int64_t period_ns) {
  for (std::uint32_t idx : owned_) {
    if (!states_[idx]) continue;  // failed
    const ChannelPipeline& st = *states_[idx];
    if (st.dirty() && now_ns - st.last_estimate_ns() >= period_ns) MarkDue(idx, true);
  }
}

void WorkerPool::Worker::RunDue(std::size_t taken) {
  due_.RunAllowed(
      taken, [this] { return queue_.size_approx(); },
      [this](const DueQueue::Due& due) { RunOneDue(due); });
}

void WorkerPool::Worker::RunOneDue(const DueQueue::Due& due) {
  counters.estimates_pending.store(due_.size(), std::memory_order_relaxed);
  if (!states_[due.idx]) return;  // failed while it waited
  ChannelPipeline& st = *states_[due.idx];
  // Nothing new since, or no longer due: a timeline restart emptied the window meanwhile.
  if (!st.dirty() || (!due.by_period && !st.estimator().EstimateDue())) return;
  if (due.round != round_) {
    Bump(pool_->channels_[due.idx].estimates_deferred);
    Bump(counters.estimates_deferred);
  }
  Estimate(due.idx, st, Now(), false);
}

// Estimates channels with samples since their last estimate: all of them when `final`,
// otherwise those whose last estimate is older than period_ns (the period cadence).
void WorkerPool::Worker::Sweep(std::int64_t now_ns, std::int64_t period_ns, bool final_estimate) {
  for (std::uint32_t idx : owned_) {
    if (!states_[idx]) continue;  // failed
    ChannelPipeline& st = *states_[idx];
    if (!st.dirty()) continue;  // nothing new since the last estimate: no final duplicate
    if (!final_estimate && now_ns - st.last_estimate_ns() < period_ns) continue;
    Estimate(idx, st, now_ns, final_estimate);
  }
}

void WorkerPool::Worker::Estimate(std::uint32_t idx, ChannelPipeline& st, std::int64_t now_ns,
                                  bool final_estimate) {
  try {
    st.Estimate(scratch_, now_ns, final_estimate, pool_->channels_[idx], out_);
  } catch (const std::exception& ex) {
    Fail(idx, ex.what());
    return;
  } catch (...) {
    Fail(idx, "unknown exception in the estimator");
    return;
  }
  Bump(counters.estimates);
}

}  // namespace goniobias::service
