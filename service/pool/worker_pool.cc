// The pool's facade: options checked and the workers made, Submit (admission, the future check,
// the owner's queue), Restore and Snapshot of the windows, and the drain. The producer's side of
// admission and the channel lifecycle is in admission.cc, the workers in worker.h.
#include "pool/worker_pool.h"

#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include "pool/channel_hash.h"
#include "pool/worker.h"

namespace goniobias::service {

WorkerPool::WorkerPool(const PoolOptions& options, EstimateSink* sink)
    : options_(options),
      clock_(options.clock != nullptr ? options.clock : &SystemClock::Instance()),
      sink_(sink),
      registry_(options.max_channels == 0 ? 1 : options.max_channels),
      channels_(new ChannelCounters[options.max_channels == 0 ? 1 : options.max_channels]),
      owner_(new std::uint32_t[options.max_channels == 0 ? 1 : options.max_channels]),
      enqueued_(new std::uint64_t[options.max_channels == 0 ? 1 : options.max_channels]()),
      processed_(new std::uint64_t[options.max_channels == 0 ? 1 : options.max_channels]()),
      handed_(new bool[options.max_channels == 0 ? 1 : options.max_channels]()),
      unhanded_listed_(new bool[options.max_channels == 0 ? 1 : options.max_channels]()),
      unhanded_activity_ns_(
          new std::int64_t[options.max_channels == 0 ? 1 : options.max_channels]()) {
  if (options.workers == 0) throw std::invalid_argument("pool: workers must be >= 1");
  if (options.channel_expiry_ns < 0) {
    throw std::invalid_argument("pool: channel_expiry_ns must be >= 0");
  }
  if (options.max_channels_per_sensor > 0 && options.max_channels > 0) {
    sensors_ = std::make_unique<ChannelRegistry>(options.max_channels);
    sensor_slots_.reset(new std::uint32_t[options.max_channels]());
    sensor_quota_logged_.reset(new bool[options.max_channels]());
    sensor_of_.reset(new std::uint32_t[options.max_channels]());
  }
  if (options.max_channels == 0) throw std::invalid_argument("pool: max_channels must be >= 1");
  if (options.queue_capacity < 64) throw std::invalid_argument("pool: queue_capacity < 64");
  if (options.estimate_forced_every == 0) {
    throw std::invalid_argument("pool: estimate_forced_every must be >= 1");
  }
  if (const auto valid = core::Validate(options.channel); !valid) {
    std::string what = "pool: invalid channel config";
    for (const core::ConfigProblem& p : valid.error()) {
      what.append("; ").append(p.field).append(": ").append(p.message);
    }
    throw std::invalid_argument(what);
  }
  if (options_.passes.enabled) {
    const core::PassConfig& pc = options_.passes.config;
    if (pc.gap_ns <= 0) throw std::invalid_argument("pool: passes.gap_ns must be > 0");
    if (pc.max_pass_bins < 64 || pc.max_pass_bins % 2 != 0) {
      throw std::invalid_argument("pool: passes.max_pass_bins must be even and >= 64");
    }
    if (options_.passes.idle_timeout_ms < 0) {
      throw std::invalid_argument("pool: passes.idle_timeout_ms must be >= 0");
    }
    options_.passes.config.estimator = options_.channel.estimator;
    // The sensor's pointing model refits over its passes' bins.
    options_.passes.config.keep_bins = core::ModelsPointing(options_.passes.sensor);
    // A channel's window never spans two passes (core/channel_estimator.h).
    if (options_.channel.pass_gap_ns == 0) options_.channel.pass_gap_ns = pc.gap_ns;
    pass_rules_ = {options_.passes.config, false, options_.passes.max_pass_samples};
    joint_pass_rules_ = {options_.passes.config, true, options_.passes.max_pass_samples};
  }
  seq_rules_ = {options_.timeline_reset_after, options_.refill_samples};
  unhanded_.reserve(options.max_channels);
  workers_.reserve(options.workers);
  for (std::uint32_t w = 0; w < options.workers; ++w) {
    workers_.push_back(std::make_unique<Worker>(this, w));
  }
}

WorkerPool::~WorkerPool() { StopAndDrain(); }

void WorkerPool::Start() {
  if (started_) return;
  started_ = true;
  for (auto& w : workers_) w->Start();
}

SubmitResult WorkerPool::Submit(std::string_view channel_id, const InputSample& sample,
                                std::int64_t receive_wall_ns) {
  // Acquire pairs with the workers' release increment; the notes themselves come through the
  // retire queues. One relaxed-cost load per sample while nothing expires.
  if (retire_pending_.load(std::memory_order_acquire) != 0) ReclaimRetired();
  if (!unhanded_.empty()) ExpireUnhanded(clock_->SteadyNs());  // empty unless ingest refused
  bool quota_refused = false;
  const ChannelRegistry::Lookup l = Admit(channel_id, &quota_refused);
  if (quota_refused) {
    Bump(ingest_.rejected_sensor_quota);
    return SubmitResult::kSensorQuota;
  }
  switch (l.outcome) {
    case ChannelRegistry::Outcome::kInvalidId:
      Bump(ingest_.rejected_invalid_channel_id);
      return SubmitResult::kInvalidChannelId;
    case ChannelRegistry::Outcome::kChannelLimit:
      Bump(ingest_.rejected_channel_limit);
      return SubmitResult::kChannelLimit;
    case ChannelRegistry::Outcome::kInserted:
    case ChannelRegistry::Outcome::kFound:
      break;
  }
  ChannelCounters& cc = channels_[l.index];
  Bump(cc.received);
  cc.last_receive_wall_ns.store(receive_wall_ns, std::memory_order_relaxed);
  if (options_.max_future_skew_ns > 0 && InFuture(sample.sample.t_ns, receive_wall_ns)) {
    Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kTimeInFuture)]);
    NoteIngestRefusal(l.index);
    return SubmitResult::kTimeInFuture;
  }
  if (!workers_[owner_[l.index]]->TryEnqueue(WorkerMessage{l.index, sample})) {
    Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kQueueOverflow)]);
    NoteIngestRefusal(l.index);
    return SubmitResult::kQueueFull;
  }
  ++enqueued_[l.index];
  handed_[l.index] = true;
  return SubmitResult::kQueued;
}

RestoreReport WorkerPool::Restore(const std::vector<ChannelCheckpoint>& channels) {
  if (started_) throw std::logic_error("pool: Restore() after Start()");
  RestoreReport r;
  const auto refuse = [&r](const ChannelCheckpoint& c, const char* why) {
    if (r.first_refusal.empty()) r.first_refusal = "channel '" + c.channel_id + "': " + why;
    ++r.channels_refused;
  };
  for (const ChannelCheckpoint& c : channels) {
    if (c.window.empty()) continue;
    bool quota_refused = false;
    const ChannelRegistry::Lookup l = Admit(c.channel_id, &quota_refused);
    if (quota_refused) {
      refuse(c, "its sensor holds pool.max_channels_per_sensor channels");
      continue;
    }
    switch (l.outcome) {
      case ChannelRegistry::Outcome::kInvalidId:
        refuse(c, "invalid channel id");
        continue;
      case ChannelRegistry::Outcome::kChannelLimit:
        refuse(c, "pool.max_channels reached");
        continue;
      case ChannelRegistry::Outcome::kFound:
        refuse(c, "listed twice");
        continue;
      case ChannelRegistry::Outcome::kInserted:
        break;
    }
    workers_[owner_[l.index]]->Seed(l.index, c, &r);
    handed_[l.index] = true;  // the worker tracks it from the restart (Seed)
  }
  return r;
}

bool WorkerPool::Snapshot(std::vector<ChannelCheckpoint>* out, std::int64_t timeout_ms) {
  out->clear();
  if (!started_ || stopped_) {  // no worker thread runs: the state is ours to read
    bool ok = true;
    for (auto& w : workers_) ok = w->TakeSnapshot(out) && ok;
    if (!ok) out->clear();
    return ok;
  }
  for (auto& w : workers_) w->RequestSnapshot();
  bool ok = true;
  const std::int64_t deadline = SteadyNs() + timeout_ms * 1'000'000;
  for (auto& w : workers_) {
    while (!w->SnapshotReady()) {
      if (SteadyNs() >= deadline) {
        // The copies already made stay with their workers and are replaced at the next request.
        out->clear();
        return false;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    ok = w->MoveSnapshot(out) && ok;
  }
  if (!ok) out->clear();
  return ok;
}

void WorkerPool::StopAndDrain() {
  if (stopped_) return;
  if (!started_) Start();  // what was queued before Start() is still processed and counted
  stopped_ = true;
  for (auto& w : workers_) w->Stop();
}

const WorkerCounters& WorkerPool::worker_counters(std::uint32_t w) const {
  return workers_[w]->counters;
}
std::size_t WorkerPool::queue_depth(std::uint32_t w) const { return workers_[w]->depth(); }
std::uint32_t WorkerPool::WorkerOf(std::uint32_t channel_index) const {
  return WorkerOfSensor(core::SensorIdOf(registry_.id(channel_index), options_.sensor_map));
}
std::uint32_t WorkerPool::WorkerOfSensor(std::string_view sensor_id) const {
  // Workers follow sensors as shards do (shard/shard_filter.h), but without the shard's
  // finaliser, so that the shard and the worker of a sensor are not correlated.
  return ShardOf(Fnv1a64(sensor_id), worker_count());
}

}  // namespace goniobias::service
