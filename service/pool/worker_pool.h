// The lock-free worker pool: N workers, each owning a disjoint set of channels (by a stable hash
// of the channel id), fed by one bounded moodycamel queue each. Per-channel order is preserved
// because one producer (the ingest thread) feeds one FIFO per worker and one worker owns a channel.
//
// Threads: Submit() is called by exactly ONE producer thread at a time (the DDS ingest thread).
// Workers own their channels' state outright: no lock anywhere on the sample path.
// Allocation: after Start(), Submit() and the worker's per-sample path never allocate, except once
// per channel when its first sample arrives (its estimator window). Estimation (on the cadence)
// allocates scratch inside core::EstimateBias; the sink may allocate. With passes on
// (PoolOptions::passes), a channel's first sample also reserves its pass bins (and the first
// channel of a sensor its combiner); a pass is estimated when it closes (a gap, the idle timeout,
// the drain), which allocates as an estimate does. A channel of a station sensor (joint tracks,
// PassOptions::joint_sensors) also reserves, at its first sample, room for max_pass_samples samples
// of its open pass (the recording for joint tracks): no allocation per sample after that.
// This header does not include Fast DDS: the pool is tested (and TSan-tested) without DDS.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "common/clock.h"
#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/compensation.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/sensor_id.h"
#include "goniobias/core/types.h"
#include "pipeline/estimate_sink.h"
#include "pipeline/pass_stage.h"
#include "pipeline/sensor_pipeline.h"
#include "pipeline/seq_tracker.h"
#include "pool/channel_registry.h"
#include "pool/checkpoint.h"
#include "pool/counters.h"

namespace goniobias::service {

// Passes and sensors on the workers (docs/sensors.md): per channel a core::PassTracker fed with
// every accepted sample, per sensor a core::SensorCombiner fed with every finished pass.
struct PassOptions {
  bool enabled = false;
  // gap_ns, bins, manoeuvre split; `estimator` is replaced by PoolOptions::channel.estimator, so
  // that a pass is estimated as `goniobias estimate` estimates it.
  core::PassConfig config;
  // A pass also ends when its channel received nothing (steady clock) for this long, so that it is
  // published without waiting for the next pass's first sample. 0 = config.gap_ns.
  std::int64_t idle_timeout_ms = 0;
  core::SensorCombinerConfig sensor;
  // A restart (the sensor store, service/store): sensors whose pipelines start from a state
  // rebuilt from their stored passes instead of empty (SensorPipeline::Restore), each placed on
  // the worker that owns it.
  std::map<std::string, SensorPipeline, std::less<>> restored_sensors;
  // channel -> its next pass index (PassBiasEstimates keep counting across the restart).
  std::map<std::string, int, std::less<>> restored_next_pass_index;
  // Joint tracks (docs/two_sensor.md "Live"): channels of these sensors keep the raw samples of
  // their open pass, at most max_pass_samples (beyond: recording stops, the pass is marked
  // truncated), and hand them to EstimateSink::OnPassSamples when the pass closes.
  std::set<std::string, std::less<>> joint_sensors;
  std::uint32_t max_pass_samples = 8192;
};

struct PoolOptions {
  std::uint32_t workers = 1;               // >= 1
  std::size_t queue_capacity = 65536;      // messages per worker queue (preallocated)
  std::uint32_t max_channels = 1024;       // new channels beyond this are refused and counted
  core::ChannelConfig channel;             // window, cadence by count/sample time, sigmas
  std::int64_t estimate_period_ms = 1000;  // cadence (steady clock) for channels with news
  std::int64_t idle_wait_us = 20000;       // a worker with nothing to do parks this long
  // > 0: a sample stamped further ahead of its receive clock than this is refused
  // kTimeInFuture (one sample from the year 2100 would otherwise make every later one of its
  // channel `time_backwards`). After the receive clock stepped back, "ahead" is measured against
  // the timeline it showed before the step (FutureCheckNowNs), so a host's clock step does not
  // refuse every publisher's samples. 0 = not checked (tests with synthetic clocks).
  std::int64_t max_future_skew_ns = 0;
  // > 0: this many consecutive `time_backwards` refusals of one channel, in time order among
  // themselves, are a new timeline (the publisher's clock was reset, a replay started over): the
  // window restarts there (counted timeline_resets). 0 = never.
  std::uint32_t timeline_reset_after = 16;
  // > 0: a channel restored from a checkpoint takes up to this many samples with a seq at or
  // below its checkpointed one, and less than this many below it, in increasing seq and time, as
  // history its publisher sends again (a RELIABLE + TRANSIENT_LOCAL writer refilling the outage):
  // counted duplicate_seq, not as evidence of a new timeline. The first sample that is none of
  // these, or a newer seq, ends it. 0 = such samples count as any old seq does
  // (dds.refill_history_depth).
  std::uint32_t refill_samples = 0;
  // Overload sheds estimates, not samples. A due estimate (by count, sample time or wall clock)
  // waits in its worker's FIFO of due channels while the worker's queue holds at least this many
  // messages: the worker drains samples first, and the channel's cadence stretches (counted
  // estimates_deferred). 0 = queue_capacity / 16.
  std::size_t estimate_defer_depth = 0;
  // While estimates wait, one still runs (the oldest due) per this many messages taken, so that
  // no due channel waits forever even when ingest keeps the queue above the mark. >= 1.
  std::uint32_t estimate_forced_every = 16384;
  // > 0: a channel that received nothing for this long is retired by its worker (final estimate
  // if it has news, state released) and its slot freed for a new channel (counted
  // channels_expired). 0 = slots are never freed.
  std::int64_t channel_expiry_ns = 0;
  // > 0: a sensor (core::SensorIdOf) may hold at most this many slots; samples of its further
  // new channels are refused and counted rejected_sensor_quota. 0 = no quota.
  std::uint32_t max_channels_per_sensor = 0;
  // Called on the producer thread the first time a sensor's new channel is refused by the quota
  // (again only after the sensor held no slot for a while). Must not throw.
  std::function<void(std::string_view sensor_id)> on_sensor_quota;
  // channel -> sensor (core::SensorIdOf). The worker of a channel is chosen by a hash of its
  // sensor id, so one worker owns every channel of a sensor and the sensor's combiner lives there
  // without a lock.
  core::SensorMap sensor_map;
  PassOptions passes;
  // Compensated angles (docs/service.md): every accepted sample goes to
  // EstimateSink::OnCorrected with beta - S_beta of its sensor's latest estimate (passes on),
  // else of its channel's latest ok estimate, else uncorrected (core/compensation.h).
  bool compensation = false;
  // The clock the pool's durations and deadlines are measured on (its steady clock: estimate
  // cadence, idle pass timeout, channel expiry, the future check's step tolerance); null = the
  // host's (SystemClock). Tests inject one to step the wall clock or move time on. Must outlive
  // the pool. The wall clock itself comes with each sample (Submit's receive_wall_ns).
  const Clock* clock = nullptr;
  // Fault injection (tests of the failure path, docs/service.md): called on each worker thread
  // after every round that took messages, with the worker's index and its messages taken so far,
  // outside every per-channel guard. An exception it throws stops the worker as a bug would.
  // Empty in production.
  std::function<void(std::uint32_t worker, std::uint64_t processed)> fault_hook;
};

enum class SubmitResult : std::uint8_t {
  kQueued,
  kQueueFull,
  kChannelLimit,
  kInvalidChannelId,
  kTimeInFuture,
  kSensorQuota
};

// What Restore() did with a checkpoint.
struct RestoreReport {
  std::uint64_t channels = 0;          // channels whose window was refilled
  std::uint64_t samples = 0;           // samples put back into windows
  std::uint64_t channels_refused = 0;  // invalid id, channel limit or sensor quota
  std::uint64_t samples_refused = 0;   // refused by the estimator's checks (another config)
  std::string first_refusal;           // the first refused channel and why ("" when none)
};

class WorkerPool {
 public:
  // Allocates queues, registry and counters. Throws std::invalid_argument on bad options.
  WorkerPool(const PoolOptions& options, EstimateSink* sink);
  ~WorkerPool();  // StopAndDrain()
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Refills the windows of the checkpointed channels (a restarted service), before Start().
  // Each channel takes its slot as its first sample would (limit and quota apply), its samples go
  // through the estimator's checks again (a changed config may refuse some), its last seq is
  // remembered (the outage then counts as seq_gaps) and its estimate falls due at once: the first
  // estimates after a restart come from full windows. Passes are not checkpointed (a SIGTERM
  // publishes the open ones at the drain). Counts nothing as received: these samples were
  // counted by the instance that received them.
  RestoreReport Restore(const std::vector<ChannelCheckpoint>& channels);

  void Start();

  // The windows of every live channel, for a checkpoint. While the workers run, each copies its
  // own channels between two dequeues when asked (a copy of window_samples samples per channel:
  // the worker's samples wait meanwhile) and this call waits up to timeout_ms for all of them;
  // false on timeout (`out` then holds nothing). Before Start() or after StopAndDrain() it
  // reads the state directly. One caller at a time; not the producer's thread's job (it waits).
  bool Snapshot(std::vector<ChannelCheckpoint>* out, std::int64_t timeout_ms);

  // Single producer. Resolves the channel, counts it, and enqueues without blocking. Every
  // outcome other than kQueued is counted (per channel for a full queue, in ingest_counters()
  // otherwise). Frees the slots the workers retired first (ReclaimRetired), and the slots of new
  // channels whose every sample was refused here once idle for channel_expiry_ns
  // (ExpireUnhanded). receive_wall_ns: the host's wall clock when the sample arrived (published
  // as last_receive_wall_ns, the future check's clock). Never allocates, never blocks. Must not
  // be called after StopAndDrain() began.
  SubmitResult Submit(std::string_view channel_id, const InputSample& sample,
                      std::int64_t receive_wall_ns);

  // The producer (the thread that calls Submit), while it has nothing to submit: frees the slots
  // the workers retired (Submit does it too), so that slot counts and channels_expired do not
  // wait for the next sample. Never allocates, never blocks.
  // Also expires the slots no worker tracks (a new channel whose every sample was refused at
  // ingest) once idle for channel_expiry_ns.
  void Reclaim() {
    if (retire_pending_.load(std::memory_order_acquire) != 0) ReclaimRetired();
    if (!unhanded_.empty()) ExpireUnhanded(clock_->SteadyNs());
  }

  // Workers process everything queued, publish a final estimate of every channel with samples
  // since its last estimate, and exit. Idempotent. Call after the producer stopped submitting.
  void StopAndDrain();

  // Any thread.
  const ChannelRegistry& registry() const { return registry_; }
  const ChannelCounters& channel_counters(std::uint32_t index) const { return channels_[index]; }
  const IngestCounters& ingest_counters() const { return ingest_; }
  const RetiredCounters& retired_counters() const { return retired_; }
  // Slots the workers retired that the producer has not taken back yet (it does at its next
  // Submit).
  std::uint64_t retire_pending() const { return retire_pending_.load(std::memory_order_relaxed); }
  std::uint32_t worker_count() const { return static_cast<std::uint32_t>(workers_.size()); }
  const WorkerCounters& worker_counters(std::uint32_t w) const;
  std::size_t queue_depth(std::uint32_t w) const;  // approximate
  std::uint32_t WorkerOf(std::uint32_t channel_index) const;
  // The worker that owns every channel of `sensor_id`. Any thread, never allocates.
  std::uint32_t WorkerOfSensor(std::string_view sensor_id) const;
  const PoolOptions& options() const { return options_; }
  // The pool's clocks (PoolOptions::clock, else the host's): for the components that judge its
  // channels by time alongside it (the status publisher's staleness). Never null.
  const Clock& clock() const { return *clock_; }

 private:
  class Worker;
  PoolOptions options_;
  // What options_ says of each channel's pipeline: its seq rules, and its pass stage's (a station
  // sensor's channel records its passes' samples: joint_pass_rules_).
  SeqRules seq_rules_;
  PassRules pass_rules_;
  PassRules joint_pass_rules_;
  const Clock* clock_;  // options_.clock or the host's: never null
  EstimateSink* sink_;
  ChannelRegistry registry_;
  std::unique_ptr<ChannelCounters[]> channels_;
  std::unique_ptr<std::uint32_t[]> owner_;  // channel index -> worker, written before publishing
  IngestCounters ingest_;
  RetiredCounters retired_;

  // Channel lifecycle (producer side). A worker retires an idle channel and sends the slot back
  // in a note carrying how many of its messages it had processed; the producer frees the slot
  // only if that equals what it enqueued (nothing in flight), otherwise the channel came back
  // in the meantime and stays.
  struct RetireNote {
    std::uint32_t channel_index;
    std::uint32_t generation;
    std::uint64_t processed;
  };
  // Submit's and Restore's admission of a channel id (registry, owner, quota): the lookup, with
  // kInserted/kFound when the channel has a slot. *quota_refused is set when the quota refused.
  ChannelRegistry::Lookup Admit(std::string_view channel_id, bool* quota_refused);
  void ReclaimRetired();
  void FreeSlot(std::uint32_t index);
  // The wall time a sample's stamp is checked against (max_future_skew_ns): the receive clock,
  // or, after it stepped back, the timeline it showed before the step carried on by the steady
  // clock (docs/service.md "Clock steps"). Producer only.
  std::int64_t FutureCheckNowNs(std::int64_t receive_wall_ns);
  bool InFuture(std::int64_t t_ns, std::int64_t receive_wall_ns);
  // A sample of slot `index` refused at ingest (time_in_future, queue_overflow): a slot no
  // message of its channel has reached is no worker's to expire, so the producer keeps it on
  // unhanded_ with the steady time of its last refusal.
  void NoteIngestRefusal(std::uint32_t index);
  // Frees the unhanded slots idle for channel_expiry_ns (as a worker retires its idle channels)
  // and forgets those a message has reached since. Producer only; at most once per expiry / 4.
  void ExpireUnhanded(std::int64_t now_ns);
  bool QuotaAdmits(std::string_view channel_id, std::uint32_t* sensor);
  // Messages per slot: enqueued (producer only) and processed (the slot's current worker only;
  // ownership passes through the note and the queue, so plain integers suffice). Both monotone.
  std::unique_ptr<std::uint64_t[]> enqueued_;
  std::unique_ptr<std::uint64_t[]> processed_;
  std::atomic<std::uint64_t> retire_pending_{0};  // notes sent and not yet taken
  // Per slot (producer): a message of the current channel was enqueued, so a worker tracks it
  // (and expires it) from then on. False from the slot's insertion until then.
  std::unique_ptr<bool[]> handed_;
  // Slots whose samples were refused at ingest before any was handed, with the steady time of
  // each one's latest such refusal (producer; reserved for max_channels: never allocates). A slot
  // stays listed (unhanded_listed_) until ExpireUnhanded drops it, even across a reuse.
  std::vector<std::uint32_t> unhanded_;
  std::unique_ptr<bool[]> unhanded_listed_;
  std::unique_ptr<std::int64_t[]> unhanded_activity_ns_;
  std::int64_t unhanded_checked_ns_ = 0;
  // FutureCheckNowNs: the highest receive_wall_ns - steady time seen (producer), sampled on
  // every 64th sample and on every sample the receive clock alone would refuse.
  std::int64_t wall_offset_high_ns_ = 0;
  bool wall_offset_seen_ = false;
  std::uint64_t future_checks_ = 0;
  // Quota: sensors holding slots, the slots each holds, and each channel's sensor (producer).
  std::unique_ptr<ChannelRegistry> sensors_;
  std::unique_ptr<std::uint32_t[]> sensor_slots_;
  std::unique_ptr<bool[]> sensor_quota_logged_;
  std::unique_ptr<std::uint32_t[]> sensor_of_;
  std::vector<std::unique_ptr<Worker>> workers_;
  bool started_ = false;
  bool stopped_ = false;
};

}  // namespace goniobias::service
