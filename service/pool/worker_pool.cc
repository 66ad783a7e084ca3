#include "pool/worker_pool.h"

#include <concurrentqueue/blockingconcurrentqueue.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <map>
#include <stdexcept>
#include <string>
#include <thread>

#include "common/clock.h"
#include "pool/channel_hash.h"

namespace goniobias::service {

namespace {

struct Message {
  std::uint32_t channel_index;
  InputSample input;
};
static_assert(std::is_trivially_copyable_v<Message>, "messages are copied through the queue");

// Messages a worker takes per dequeue: amortises the queue's per-call cost and the two clock
// reads of the busy-time accounting.
constexpr std::size_t kBulk = 64;

RejectReason FromCore(core::ErrorCode code) {
  switch (code) {
    case core::ErrorCode::kNonFinite:
      return RejectReason::kNonFinite;
    case core::ErrorCode::kBetaOutOfRange:
      return RejectReason::kBetaOutOfRange;
    case core::ErrorCode::kInvalidSigma:
      return RejectReason::kInvalidSigma;
    case core::ErrorCode::kTimeBackwards:
      return RejectReason::kTimeBackwards;
    case core::ErrorCode::kSigmaOutOfBounds:
      return RejectReason::kSigmaOutOfBounds;
    case core::ErrorCode::kAlphaOutOfRange:
      return RejectReason::kAlphaOutOfRange;
    case core::ErrorCode::kTimeOutOfRange:
      return RejectReason::kTimeOutOfRange;
    default:
      return RejectReason::kOther;
  }
}

void Bump(std::atomic<std::uint64_t>& c) {
  // Single writer per counter; relaxed: readers want totals, not ordering.
  c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

}  // namespace

class WorkerPool::Worker {
 public:
  Worker(WorkerPool* pool, std::uint32_t index)
      : pool_(pool),
        index_(index),
        queue_(pool->options_.queue_capacity),
        producer_token_(queue_),
        states_(pool->options_.max_channels),
        due_ring_(pool->options_.max_channels),
        defer_depth_(pool->options_.estimate_defer_depth > 0 ? pool->options_.estimate_defer_depth
                                                             : pool->options_.queue_capacity / 16),
        activity_ns_(pool->options_.max_channels, 0),
        tracked_(pool->options_.max_channels, 0),
        // Each slot is retired at most once per message it received, and a note is taken at the
        // producer's next Submit: max_channels notes suffice; a full queue only delays a
        // retirement.
        retire_queue_(pool->options_.max_channels + 64),
        retire_token_(retire_queue_) {
    owned_.reserve(pool->options_.max_channels);
    finished_passes_.reserve(pool->options_.passes.config.max_manoeuvres_per_pass + 2);
    // Capped: a window too large to allocate must fail its channels (Fail), not the pool.
    scratch_.reserve(std::min<std::size_t>(pool->options_.channel.window_samples, 1 << 16));
    if (pool->options_.compensation) corrected_.reserve(kMaxCorrectedBatch);
  }

  // Producer side (the single ingest thread). Never allocates: the blocks were preallocated by
  // the queue's constructor and the explicit producer's index covers all of them.
  bool TryEnqueue(const Message& m) { return queue_.try_enqueue(producer_token_, m); }
  // Producer side: the next slot this worker retired (RetireChannel), if any.
  bool TakeRetired(RetireNote* note) {
    return retire_queue_.try_dequeue_from_producer(retire_token_, *note);
  }

  void Start() {
    thread_ = std::thread([this] { Run(); });
  }

  void Stop() {
    // Release pairs with the acquire load in Run(): everything enqueued before Stop() is seen by
    // the worker's final drain. SYNC POINT.
    stop_.store(true, std::memory_order_release);
    if (thread_.joinable()) thread_.join();
  }

  std::size_t depth() const { return queue_.size_approx(); }
  WorkerCounters counters;

  // --- Checkpoints ---------------------------------------------------------------------------
  // Before Start() only (no worker thread yet; std::thread's start publishes what is written
  // here): the channel's state as its first sample would create it, refilled from `c`.
  void Seed(std::uint32_t idx, const ChannelCheckpoint& c, RestoreReport* r) {
    ChannelState& st = CreateState(idx);
    for (std::size_t i = 0; i < c.window.size(); ++i) {
      const bool defaulted = i < c.sigma_defaulted.size() && c.sigma_defaulted[i] != 0;
      if (st.estimator.Readd(c.window[i], defaulted)) {
        ++r->samples;
      } else {
        ++r->samples_refused;
      }
    }
    if (c.has_seq) {
      st.last_seq = c.last_seq;
      st.has_seq = true;
      st.max_seen_seq = c.last_seq;
      st.has_seen_seq = true;
      // Everything up to the checkpointed seq was received (by the instance before): a seq
      // below it that comes again is a duplicate, not a late arrival that fills a gap.
      st.seen_mask = ~std::uint64_t{0};
      st.refill_left = pool_->options_.refill_samples;
    }
    if (st.estimator.size() > 0) {
      pool_->channels_[idx].last_sample_t_ns.store(st.estimator.last_t_ns(),
                                                   std::memory_order_relaxed);
      st.dirty = true;
      // Due now, whatever the count cadence says: the point of the checkpoint is an estimate
      // from the full window at once (queued as the period cadence queues, which runs it
      // without asking the estimator's cadence).
      if (st.estimator.size() >= st.estimator.config().min_samples) MarkDue(idx, st, true);
    }
    TrackActivity(idx, Now());  // owned, and its expiry counts from the restart
    ++r->channels;
  }

  // The windows of this worker's live channels, appended to `out`. The worker's own thread (or
  // any thread while none runs). Allocates.
  bool TakeSnapshot(std::vector<ChannelCheckpoint>* out) noexcept {
    try {
      for (const std::uint32_t idx : owned_) {
        if (!states_[idx]) continue;  // failed or released
        const ChannelState& st = *states_[idx];
        if (st.estimator.size() == 0) continue;
        ChannelCheckpoint& c = out->emplace_back();
        c.channel_id = std::string(pool_->registry_.id(idx));
        c.last_seq = st.last_seq;
        c.has_seq = st.has_seq;
        st.estimator.CopyWindow(&c.window, &c.sigma_defaulted);
      }
    } catch (...) {
      // Out of memory while copying: this worker's channels are left out of this checkpoint
      // (the previous file stays until a complete one replaces it: see Snapshot's caller).
      Bump(counters.snapshot_errors);
      return false;
    }
    return true;
  }
  void RequestSnapshot() { snapshot_requested_.fetch_add(1, std::memory_order_relaxed); }
  bool SnapshotReady() const {
    return snapshot_done_.load(std::memory_order_acquire) ==
           snapshot_requested_.load(std::memory_order_relaxed);
  }
  // After SnapshotReady(): false when the copy failed.
  bool MoveSnapshot(std::vector<ChannelCheckpoint>* out) {
    for (ChannelCheckpoint& c : snapshot_) out->push_back(std::move(c));
    snapshot_.clear();
    return snapshot_ok_;
  }

 private:
  struct SensorState;
  struct ChannelState {
    ChannelState(const core::ChannelConfig& c, std::uint32_t cadence_offset) : estimator(c) {
      estimator.StaggerCadence(cadence_offset);
    }
    core::ChannelEstimator estimator;
    std::uint64_t last_seq = 0;
    bool has_seq = false;
    std::uint64_t max_seen_seq = 0;  // highest seq received, valid or not
    bool has_seen_seq = false;
    bool dirty = false;  // accepted samples since the last estimate
    std::uint64_t estimate_seq = 0;
    std::int64_t last_estimate_steady_ns = 0;
    // Which of the kSeenBits seq values up to max_seen_seq arrived (bit i: max_seen_seq - i).
    std::uint64_t seen_mask = 0;
    std::uint64_t overflow_credited = 0;  // queue_overflow drops already taken off the gaps
    // The current run of `time_backwards` refusals (evidence of a new timeline).
    std::uint32_t backwards_run = 0;
    std::int64_t backwards_last_t_ns = 0;
    // Restored channels: samples of the checkpointed past a publisher may still send (its kept
    // history), taken as duplicates rather than as a new timeline (PoolOptions::refill_samples,
    // TakeAsRefill).
    std::uint32_t refill_left = 0;
    std::uint32_t refill_taken = 0;
    std::uint64_t refill_last_seq = 0;
    std::int64_t refill_last_t_ns = 0;
    bool due_queued = false;      // in the worker's FIFO of due channels
    bool due_by_period = false;   // queued by the period cadence, not the estimator's own
    std::uint64_t due_round = 0;  // the worker round in which it fell due
    // Passes (PoolOptions::passes; null when off). `sensor` points into the worker's sensors_.
    std::unique_ptr<core::PassTracker> passes;
    SensorState* sensor = nullptr;
    std::string_view sensor_id;  // the key of *sensor in sensors_ (stable: a map node)
    int next_pass_index = 0;     // published pass index of the channel: 0, 1, ... (pass.h)
    // Joint tracks (PassOptions::joint_sensors): the raw samples of the open pass, handed to
    // OnPassSamples when it closes; reserved to max_pass_samples when the channel is created.
    bool joint = false;
    bool joint_truncated = false;  // max_pass_samples reached: later samples not recorded
    std::vector<core::Sample> joint_samples;
    std::int64_t last_accept_steady_ns = 0;
    // The channel's latest estimate with status ok, for compensation while its sensor has none.
    core::CorrectionEstimate channel_correction;
  };

  // One sensor's combination of the passes of all its channels; every one of them is on this
  // worker (the worker choice hashes the sensor id), so no lock.
  struct SensorState {
    explicit SensorState(const core::SensorCombinerConfig& c) : combiner(c) {}
    core::SensorCombiner combiner;
    int next_pass_id = 0;  // the combiner's pass label: the sensor's passes in arrival order
    std::uint64_t seq = 0;
    core::CorrectionEstimate correction;  // the latest estimate, when it has a number
  };

  void Run() noexcept {
    try {
      moodycamel::ConsumerToken ctok(queue_);
      Message buf[kBulk];
      const std::int64_t period_ns = pool_->options_.estimate_period_ms * 1'000'000;
      // 50 us: below the 1 ms latency budget, long enough to collect a burst per wake-up.
      constexpr std::int64_t kMinParkUs = 50;
      std::int64_t park_us = kMinParkUs;
      constexpr int kBusyPolls = 200;
      int empty_polls = 0;
      std::int64_t last_sweep_ns = Now();
      const std::int64_t expiry_ns = pool_->options_.channel_expiry_ns;
      // Idle channels are looked for a few times per expiry (at most once a second): a channel
      // is freed between 1 and ~1.25 expiry periods after its last sample.
      const std::int64_t expiry_check_ns =
          std::clamp<std::int64_t>(expiry_ns / 4, 1'000'000, 1'000'000'000);
      std::int64_t last_expiry_check_ns = last_sweep_ns;
      std::int64_t last_pass_check_ns = last_sweep_ns;
      for (;;) {
        // Acquire before the dequeue: if stop was set, every message is already in the queue.
        const bool stopping = stop_.load(std::memory_order_acquire);
        // Park by sleeping with an exponential back-off instead of blocking on the queue's
        // semaphore: a producer then never has to wake this thread (a futex wake and a context
        // switch per sample when samples arrive one by one from the DDS receive thread: 35 % of
        // the service's CPU in perf). Busy: polls every kMinParkUs; idle for more than
        // kBusyPolls polls: backs off to idle_wait_us, so an idle worker wakes ~50 times a second.
        const std::size_t n = queue_.try_dequeue_bulk(ctok, buf, kBulk);
        if (n == 0 && !stopping) {
          std::this_thread::sleep_for(std::chrono::microseconds(park_us));
          // Stay at the short park through gaps of a busy stream (kBusyPolls x 50 us = 10 ms);
          // back off only when the stream has really stopped.
          if (++empty_polls > kBusyPolls) {
            park_us = std::min<std::int64_t>(park_us * 2, pool_->options_.idle_wait_us);
          }
        } else {
          park_us = kMinParkUs;
          empty_polls = 0;
        }
        // t0/t1: the host's steady clock, for busy time; the pool's clock (Now()) decides every
        // duration (activity, cadence, timeouts, expiry), so that a test can move it.
        const std::int64_t t0 = SteadyNs();
        const std::int64_t received_ns = Now();
        for (std::size_t i = 0; i < n; ++i) Process(buf[i], received_ns);
        // Before anything can retire a channel or run an estimate: the batch goes out with the
        // corrections its samples were given.
        FlushCorrected();
        std::int64_t t1 = SteadyNs();
        const std::int64_t now_ns = Now();
        if (period_ns > 0 && now_ns - last_sweep_ns >= period_ns) {
          MarkPeriodDue(now_ns, period_ns);
          last_sweep_ns = now_ns;
        }
        if (pool_->options_.passes.enabled && now_ns - last_pass_check_ns >= kPassCheckNs) {
          CloseIdlePasses(now_ns);
          last_pass_check_ns = now_ns;
        }
        if (expiry_ns > 0 && !stopping && now_ns - last_expiry_check_ns >= expiry_check_ns) {
          ExpireIdle(now_ns, expiry_ns);  // between passes: owned_ is compacted
          last_expiry_check_ns = now_ns;
          t1 = SteadyNs();
        }
        if (due_count_ > 0) {
          RunDue(n);
          t1 = SteadyNs();
        }
        if (const std::uint64_t r = snapshot_requested_.load(std::memory_order_acquire);
            r != snapshot_done_.load(std::memory_order_relaxed)) {
          snapshot_.clear();
          snapshot_ok_ = TakeSnapshot(&snapshot_);
          // Release pairs with SnapshotReady's acquire: the copy is complete when seen. SYNC POINT.
          snapshot_done_.store(r, std::memory_order_release);
          t1 = SteadyNs();
        }
        ++round_;
        if (n > 0) {
          counters.processed.store(counters.processed.load(std::memory_order_relaxed) + n,
                                   std::memory_order_relaxed);
          if (pool_->options_.fault_hook) {
            pool_->options_.fault_hook(index_, counters.processed.load(std::memory_order_relaxed));
          }
        }
        counters.busy_ns.store(
            counters.busy_ns.load(std::memory_order_relaxed) + static_cast<std::uint64_t>(t1 - t0),
            std::memory_order_relaxed);
        if (stopping && n == 0) break;
      }
      Sweep(Now(), 0, true);
      CloseAllPasses();
    } catch (...) {
      Bump(counters.errors);  // a bug: counted and visible in /metrics, never a crash
      RefuseUntilStopped();
    }
  }

  // A stopped worker's channels are no longer estimated, but the producer goes on queueing their
  // samples (it cannot know without a check per sample). So the thread stays to take every
  // message and count it refused worker_stopped: received = accepted + rejected still holds, and
  // the queue never fills up into queue_overflow. Checkpoint requests are answered as failed (its
  // windows may be half-updated): the previous checkpoint file stays. Nothing here can throw.
  void RefuseUntilStopped() noexcept {
    Message buf[kBulk];
    for (;;) {
      const bool stopping = stop_.load(std::memory_order_acquire);
      const std::size_t n = queue_.try_dequeue_bulk(buf, kBulk);
      for (std::size_t i = 0; i < n; ++i) {
        Bump(pool_->channels_[buf[i].channel_index]
                 .rejected[static_cast<std::size_t>(RejectReason::kWorkerStopped)]);
      }
      if (n > 0) {
        counters.processed.store(counters.processed.load(std::memory_order_relaxed) + n,
                                 std::memory_order_relaxed);
      }
      if (const std::uint64_t r = snapshot_requested_.load(std::memory_order_acquire);
          r != snapshot_done_.load(std::memory_order_relaxed)) {
        snapshot_.clear();
        snapshot_ok_ = false;
        snapshot_done_.store(r, std::memory_order_release);  // pairs with SnapshotReady
      }
      if (n == 0) {
        if (stopping) return;
        std::this_thread::sleep_for(std::chrono::microseconds(pool_->options_.idle_wait_us));
      }
    }
  }

  // One channel's failure must not stop the worker: an exception in its processing (a window it
  // cannot allocate, a bug on its data) fails that channel alone, with the reason in its status.
  void Process(const Message& m, std::int64_t now_ns) {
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

  void Fail(std::uint32_t idx, const char* what) noexcept {
    ChannelCounters& cc = pool_->channels_[idx];
    std::snprintf(cc.failure, sizeof cc.failure, "%s", what);
    cc.failed.store(true, std::memory_order_release);  // pairs with the readers' acquire
    states_[idx].reset();  // give its memory back; the slot stays taken (its counters live on)
    Bump(counters.channel_errors);
  }

  // The state of a channel as its first sample (or its checkpoint) creates it: the window, the
  // pass tracker and its sensor when passes are on. Allocates.
  ChannelState& CreateState(std::uint32_t idx) {
    // The cadence offset uses hash bits that neither the worker nor the shard choice uses.
    const std::uint64_t h = Fnv1a64(pool_->registry_.id(idx));
    std::unique_ptr<ChannelState>& slot = states_[idx];
    slot = std::make_unique<ChannelState>(pool_->options_.channel,
                                          static_cast<std::uint32_t>(h >> 40));
    Bump(counters.channels);
    if (pool_->options_.passes.enabled) StartPasses(idx, *slot);
    return *slot;
  }

  void ProcessSample(const Message& m, std::int64_t now_ns) {
    ChannelCounters& cc = pool_->channels_[m.channel_index];
    std::unique_ptr<ChannelState>& slot = states_[m.channel_index];
    if (!slot) CreateState(m.channel_index);  // first sample: the one allocation per channel
    ChannelState& st = *slot;
    const std::uint64_t seq = m.input.seq;
    const std::int64_t t_ns = m.input.sample.t_ns;
    // seq 0: the publisher does not number its samples (before, every sample of such a publisher
    // but its first was refused duplicate_seq): no duplicate or gap logic then.
    const SeqClass seq_class = seq != 0 ? ClassifySeq(st, cc, seq) : SeqClass::kNew;
    // After the seq is marked received (it is no gap), before the seq logic acts on it: a run of
    // such stamps under old seqs would otherwise count as the evidence of a new timeline and
    // restart the window for samples the estimator then refuses.
    if (!core::CheckTime(t_ns)) {
      Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kTimeOutOfRange)]);
      return;
    }
    bool new_seq_run = false;  // an old seq accepted: its successors are new, not duplicates
    if (seq != 0) {
      switch (seq_class) {
        case SeqClass::kNew:
          st.refill_left = 0;  // a publisher's history comes in seq order: the refill is done
          break;
        case SeqClass::kDuplicate:  // received before: a true duplicate, never a new timeline
          Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)]);
          return;
        case SeqClass::kLate:  // counted as a gap when it was skipped; it arrived after all
          if (t_ns < st.estimator.last_t_ns()) {
            Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kOutOfOrder)]);
            return;
          }
          break;
        case SeqClass::kOld:
          // Further back than the seen-window remembers. A restarted publisher starts over in
          // both seq and time: a run of such samples is a new timeline, not duplicates.
          // Judged against the last accepted seq, as far back as that goes: a refused sample
          // with an absurd seq must not make its successors duplicates.
          if (st.has_seq && seq <= st.last_seq && t_ns <= st.estimator.last_t_ns()) {
            if (TakeAsRefill(st, seq, t_ns)) {
              Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)]);
              return;
            }
            if (t_ns < st.estimator.last_t_ns() && NewTimeline(st, t_ns)) {
              RestartPasses(m.channel_index, st);
              StartTimeline(st, cc, seq);
            } else {
              Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)]);
              return;
            }
          } else {
            new_seq_run = true;
          }
          break;
      }
    }
    core::Status added = st.estimator.Add(m.input.sample);
    if (!added && added.error().code == core::ErrorCode::kTimeBackwards && NewTimeline(st, t_ns)) {
      RestartPasses(m.channel_index, st);
      StartTimeline(st, cc, seq);
      added = st.estimator.Add(m.input.sample);
    }
    if (!added) {
      Bump(cc.rejected[static_cast<std::size_t>(FromCore(added.error().code))]);
      return;
    }
    st.backwards_run = 0;
    st.last_seq = seq;
    st.has_seq = true;
    if (new_seq_run) {
      // Before, the seen-window stayed on the old run, and the next 64 seqs of this one (below
      // the old run's highest) were refused duplicate_seq.
      st.max_seen_seq = seq;
      st.seen_mask = 1;
      st.refill_left = 0;
    }
    st.dirty = true;
    Bump(cc.accepted);
    cc.last_sample_t_ns.store(m.input.sample.t_ns, std::memory_order_relaxed);
    if (st.passes) TrackPass(m.channel_index, st, m.input.sample, now_ns);
    // After the pass tracking: a pass this sample closed has updated the sensor's estimate.
    if (pool_->options_.compensation) AddCorrected(m.channel_index, st, m.input);
    // Not estimated here: the estimate waits in the due FIFO until the queue has room (RunDue).
    if (st.estimator.EstimateDue()) MarkDue(m.channel_index, st, false);
  }

  // ---- Compensation (PoolOptions::compensation) --------------------------------------------

  // The accepted sample with its correction, into the worker's batch of the channel (a sample
  // of another channel, or a full batch, sends the batch first). Never allocates (reserved).
  void AddCorrected(std::uint32_t idx, const ChannelState& st, const InputSample& in) {
    if (corrected_channel_ != idx || corrected_.size() == kMaxCorrectedBatch) FlushCorrected();
    corrected_channel_ = idx;
    const core::ChannelConfig& c = pool_->options_.channel;
    CorrectedSample out;
    out.seq = in.seq;
    out.sample = in.sample;
    if (out.sample.sigma_beta_rad == 0.0) out.sample.sigma_beta_rad = c.default_sigma_beta_rad;
    if (out.sample.sigma_alpha_rad == 0.0) out.sample.sigma_alpha_rad = c.default_sigma_alpha_rad;
    out.applied = core::ChooseCorrection(
        st.sensor != nullptr ? st.sensor->correction : core::CorrectionEstimate{},
        st.channel_correction);
    out.corrected =
        core::ApplyCorrection(out.sample.beta_rad, out.sample.sigma_beta_rad, out.applied);
    corrected_.push_back(out);
  }

  void FlushCorrected() noexcept {
    if (corrected_.empty()) return;
    const std::string_view channel = pool_->registry_.id(corrected_channel_);
    counters.corrected_samples.store(
        counters.corrected_samples.load(std::memory_order_relaxed) + corrected_.size(),
        std::memory_order_relaxed);
    if (pool_->sink_ != nullptr) {
      pool_->sink_->OnCorrected(channel, core::SensorIdOf(channel, pool_->options_.sensor_map),
                                index_, corrected_);
    }
    corrected_.clear();
  }

  // ---- Passes and sensors (PoolOptions::passes) --------------------------------------------

  // The channel's pass tracker and its sensor's state (created on the sensor's first channel).
  void StartPasses(std::uint32_t idx, ChannelState& st) {
    const PoolOptions& o = pool_->options_;
    st.passes = std::make_unique<core::PassTracker>(o.passes.config);
    const std::string_view sensor = core::SensorIdOf(pool_->registry_.id(idx), o.sensor_map);
    auto it = sensors_.find(sensor);
    if (it == sensors_.end()) {
      it = sensors_.try_emplace(std::string(sensor), o.passes.sensor).first;
      // Restored from the store: the state before the restart, and its labels go on counting.
      if (const auto r = o.passes.restored_sensors.find(sensor);
          r != o.passes.restored_sensors.end()) {
        it->second.combiner = r->second.combiner;
        it->second.next_pass_id = r->second.next_pass_id;
        it->second.seq = r->second.seq;
      }
    }
    st.sensor = &it->second;
    st.sensor_id = it->first;
    st.joint = o.passes.joint_sensors.contains(st.sensor_id);
    // Reserved whole here (the memory budget counts it), so recording never allocates per sample.
    if (st.joint) st.joint_samples.reserve(o.passes.max_pass_samples);
    if (const auto r = o.passes.restored_next_pass_index.find(pool_->registry_.id(idx));
        r != o.passes.restored_next_pass_index.end()) {
      st.next_pass_index = std::max(st.next_pass_index, r->second);
    }
  }

  // An accepted sample, resolved as `goniobias estimate` resolves it (zero sigmas take the
  // channel's defaults, alpha normalised), into the open pass. A gap closes the pass first.
  void TrackPass(std::uint32_t idx, ChannelState& st, core::Sample s, std::int64_t now_ns) {
    const core::ChannelConfig& c = pool_->options_.channel;
    if (s.sigma_beta_rad == 0.0) s.sigma_beta_rad = c.default_sigma_beta_rad;
    if (s.sigma_alpha_rad == 0.0) s.sigma_alpha_rad = c.default_sigma_alpha_rad;
    s.alpha_rad = core::NormalizeAlphaRad(s.alpha_rad);
    st.last_accept_steady_ns = now_ns;
    finished_passes_.clear();
    // A gap closes the open pass before `s` opens the next: hand the closed one over first.
    if (st.passes->Add(s, &finished_passes_)) PublishPasses(idx, st);
    if (st.joint) {
      if (st.joint_samples.size() < pool_->options_.passes.max_pass_samples) {
        st.joint_samples.push_back(s);
      } else {
        st.joint_truncated = true;
      }
    }
  }

  // Closes the channel's open pass (if any) and publishes it. `end`: kGap for the idle timeout,
  // kOpen at the final drain. Also the function to call before a channel's state is released
  // (then with kOpen): the open pass is published, not lost.
  void ClosePass(std::uint32_t idx, ChannelState& st, core::PassEnd end) {
    if (!st.passes || st.passes->open_raw_samples() == 0) return;
    finished_passes_.clear();
    st.passes->Close(end, &finished_passes_);
    PublishPasses(idx, st);
  }

  // A new timeline (StartTimeline): the open pass ends where the old timeline did, and the
  // tracker starts over (it needs time order); the channel's pass index keeps counting.
  void RestartPasses(std::uint32_t idx, ChannelState& st) {
    if (!st.passes) return;
    ClosePass(idx, st, core::PassEnd::kGap);
    st.passes = std::make_unique<core::PassTracker>(pool_->options_.passes.config);
  }

  void PublishPasses(std::uint32_t idx, ChannelState& st) {
    const std::string_view channel = pool_->registry_.id(idx);
    for (core::PassEstimate& p : finished_passes_) {
      p.index = st.next_pass_index++;
      Bump(counters.passes);
      if (pool_->sink_ != nullptr) pool_->sink_->OnPass(channel, st.sensor_id, index_, p);
      SensorState& sensor = *st.sensor;
      sensor.combiner.Add(p, sensor.next_pass_id++);
      ++sensor.seq;
      Bump(counters.sensor_estimates);
      const core::SensorEstimate estimate = sensor.combiner.Estimate();
      sensor.correction = {estimate.status != core::SensorStatus::kNoPasses, estimate.s_beta_rad,
                           estimate.sigma_s_beta_rad, estimate.t_estimate_ns, sensor.seq};
      if (pool_->sink_ != nullptr) {
        pool_->sink_->OnSensor(st.sensor_id, index_, estimate, sensor.seq);
        if (st.joint) HandOverJointSamples(channel, st, p);
      }
    }
    finished_passes_.clear();
    if (st.joint) {
      st.joint_samples.clear();  // keeps its capacity for the next pass
      st.joint_truncated = false;
    }
  }

  // The recorded samples of one closed pass (a manoeuvre split makes several passes of one
  // recording: each gets the samples of its own span) to the sink, off the per-sample path.
  void HandOverJointSamples(std::string_view channel, const ChannelState& st,
                            const core::PassEstimate& p) {
    if (finished_passes_.size() == 1) {
      // The whole recording: a binned pass's span may start at its first bin's mean time.
      pool_->sink_->OnPassSamples(channel, st.sensor_id, p, st.joint_samples, st.joint_truncated);
      return;
    }
    const auto by_time = [](const core::Sample& a, std::int64_t t) { return a.t_ns < t; };
    const auto first =
        std::lower_bound(st.joint_samples.begin(), st.joint_samples.end(), p.t_first_ns, by_time);
    const auto last = std::lower_bound(first, st.joint_samples.end(), p.t_last_ns + 1, by_time);
    const std::span<const core::Sample> all(st.joint_samples);
    pool_->sink_->OnPassSamples(
        channel, st.sensor_id, p,
        all.subspan(static_cast<std::size_t>(first - st.joint_samples.begin()),
                    static_cast<std::size_t>(last - first)),
        st.joint_truncated);
  }

  // The pass timeout: a channel idle (steady clock) longer than the timeout has finished its pass.
  void CloseIdlePasses(std::int64_t now_ns) {
    const PassOptions& o = pool_->options_.passes;
    const std::int64_t timeout_ns =
        o.idle_timeout_ms > 0 ? o.idle_timeout_ms * 1'000'000 : o.config.gap_ns;
    for (std::uint32_t idx : owned_) {
      if (!states_[idx]) continue;  // failed
      ChannelState& st = *states_[idx];
      if (!st.passes || st.passes->open_raw_samples() == 0) continue;
      if (now_ns - st.last_accept_steady_ns <= timeout_ns) continue;
      GuardedClose(idx, st, core::PassEnd::kGap);
    }
  }

  // End of service: every open pass is published, as `goniobias estimate` closes the last one.
  void CloseAllPasses() {
    for (std::uint32_t idx : owned_) {
      if (states_[idx]) GuardedClose(idx, *states_[idx], core::PassEnd::kOpen);
    }
  }

  // ClosePass outside the per-sample guard (Process): an exception fails the channel alone.
  void GuardedClose(std::uint32_t idx, ChannelState& st, core::PassEnd end) noexcept {
    try {
      ClosePass(idx, st, end);
    } catch (const std::exception& e) {
      Fail(idx, e.what());
    } catch (...) {
      Fail(idx, "unknown exception in a pass estimate");
    }
  }

  // Counts a `time_backwards` refusal into the channel's current run; true when the run is long
  // enough, and in time order among itself, to be a new timeline rather than stray samples.
  bool NewTimeline(ChannelState& st, std::int64_t t_ns) const {
    const std::uint32_t need = pool_->options_.timeline_reset_after;
    if (need == 0) return false;
    st.backwards_run =
        (st.backwards_run > 0 && t_ns > st.backwards_last_t_ns) ? st.backwards_run + 1 : 1;
    st.backwards_last_t_ns = t_ns;
    if (st.backwards_run < need) return false;
    st.backwards_run = 0;
    return true;
  }

  // A sample of a restored channel's checkpointed past (seq <= the checkpointed one) from a
  // writer's history: within refill_samples of that seq (a history of that depth that reaches the
  // checkpoint goes no further back) and after the refill's previous sample in seq and time. At
  // most refill_samples of them; anything else ends the refill, and the usual new-timeline rule
  // applies again.
  bool TakeAsRefill(ChannelState& st, std::uint64_t seq, std::int64_t t_ns) const {
    if (st.refill_left == 0) return false;
    const bool in_reach = st.last_seq - seq < pool_->options_.refill_samples;
    const bool in_order =
        st.refill_taken == 0 || (seq > st.refill_last_seq && t_ns >= st.refill_last_t_ns);
    if (!in_reach || !in_order) {
      st.refill_left = 0;
      return false;
    }
    --st.refill_left;
    ++st.refill_taken;
    st.refill_last_seq = seq;
    st.refill_last_t_ns = t_ns;
    return true;
  }

  static void StartTimeline(ChannelState& st, ChannelCounters& cc, std::uint64_t seq) {
    st.estimator.Restart();
    st.has_seq = false;
    st.max_seen_seq = seq;  // seq gaps are counted within one timeline
    st.seen_mask = 1;
    Bump(cc.timeline_resets);
  }

  enum class SeqClass : std::uint8_t { kNew, kDuplicate, kLate, kOld };
  static constexpr std::uint64_t kSeenBits = 64;

  // Places a (non-zero) seq against what the channel received so far, and keeps seq_gaps to
  // its meaning: seq values never received. Not gaps: samples this service dropped itself
  // (queue_overflow, counted there) and samples that arrive late (reordering: seq_reordered).
  static SeqClass ClassifySeq(ChannelState& st, ChannelCounters& cc, std::uint64_t seq) {
    if (!st.has_seen_seq) {
      st.has_seen_seq = true;
      st.max_seen_seq = seq;
      st.seen_mask = 1;
      return SeqClass::kNew;
    }
    if (seq > st.max_seen_seq) {
      const std::uint64_t ahead = seq - st.max_seen_seq;  // >= 1, no wrap-around
      std::uint64_t missing = ahead - 1;
      const std::uint64_t overflow =
          cc.rejected[static_cast<std::size_t>(RejectReason::kQueueOverflow)].load(
              std::memory_order_relaxed);
      const std::uint64_t credit = std::min(missing, overflow - st.overflow_credited);
      st.overflow_credited += credit;
      missing -= credit;
      if (missing > 0) {
        cc.seq_gaps.store(cc.seq_gaps.load(std::memory_order_relaxed) + missing,
                          std::memory_order_relaxed);
      }
      st.seen_mask = ahead >= kSeenBits ? 1 : (st.seen_mask << ahead) | 1;
      st.max_seen_seq = seq;
      return SeqClass::kNew;
    }
    const std::uint64_t behind = st.max_seen_seq - seq;
    if (behind >= kSeenBits) return SeqClass::kOld;
    const std::uint64_t bit = std::uint64_t{1} << behind;
    if ((st.seen_mask & bit) != 0) return SeqClass::kDuplicate;
    st.seen_mask |= bit;
    const std::uint64_t gaps = cc.seq_gaps.load(std::memory_order_relaxed);
    if (gaps > 0) cc.seq_gaps.store(gaps - 1, std::memory_order_relaxed);
    Bump(cc.seq_reordered);
    return SeqClass::kLate;
  }

  // --- Channel lifecycle (worker side) -------------------------------------------------------
  // A slot is this worker's from the first message it dequeues for it until it sends the slot
  // back in a RetireNote; the producer rewrites the slot only after taking that note, and only if
  // no message for it is still in flight. Everything the worker keeps per channel is indexed by
  // slot, so it must all be dropped in ReleaseChannelState before the note leaves.

  // Every dequeued message, valid or not: the channel is alive, and the count goes in the note.
  void TrackActivity(std::uint32_t idx, std::int64_t now_ns) {
    ++pool_->processed_[idx];
    activity_ns_[idx] = now_ns;
    if (tracked_[idx] == 0) {  // a new channel, or one that came back after its retirement
      tracked_[idx] = 1;
      owned_.push_back(idx);  // reserved for max_channels: never allocates
    }
  }

  // Retires every owned channel idle for expiry_ns (nothing dequeued for it), compacting owned_.
  // A channel waiting in the due FIFO is left for the next check: the FIFO holds each slot at
  // most once, and a retired slot reused by a new channel could otherwise be queued twice.
  void ExpireIdle(std::int64_t now_ns, std::int64_t expiry_ns) {
    std::size_t keep = 0;
    for (const std::uint32_t idx : owned_) {
      const bool queued = states_[idx] && states_[idx]->due_queued;
      if (queued || now_ns - activity_ns_[idx] < expiry_ns || !RetireChannel(idx, now_ns)) {
        owned_[keep++] = idx;
      }
    }
    owned_.resize(keep);  // shrinking: never allocates
  }

  // Publishes the channel's final estimate (when it has news), drops its state and hands the slot
  // back. False when the note could not be queued: the channel stays owned and is tried again.
  bool RetireChannel(std::uint32_t idx, std::int64_t now_ns) {
    if (states_[idx] && states_[idx]->dirty) Estimate(idx, *states_[idx], now_ns, true);
    ReleaseChannelState(idx);
    const RetireNote note{idx, pool_->registry_.generation(idx), pool_->processed_[idx]};
    // SYNC POINT: the queue's release/acquire hands the slot (its counters, processed_) to the
    // producer; nothing of the slot is touched here afterwards unless a new message arrives.
    if (!retire_queue_.try_enqueue(retire_token_, note)) return false;
    tracked_[idx] = 0;
    pool_->retire_pending_.fetch_add(1, std::memory_order_release);
    return true;
  }

  // Drops everything this worker keeps for the channel in slot `idx`: the estimator window
  // (destroyed with the state, which also returns its memory), the seq and timeline tracking and
  // the cadence, the pass tracker (its open pass is published first, as at the end of service;
  // the sensor's combiner is the sensor's, not the channel's, and stays).
  void ReleaseChannelState(std::uint32_t idx) {
    if (states_[idx] && states_[idx]->passes)
      GuardedClose(idx, *states_[idx], core::PassEnd::kOpen);
    if (states_[idx]) {
      states_[idx].reset();
      counters.channels.store(counters.channels.load(std::memory_order_relaxed) - 1,
                              std::memory_order_relaxed);
    }
  }

  // Queues a channel whose estimate fell due; once: a channel already waiting keeps its place,
  // and its cadence stretches over the samples that arrive meanwhile.
  void MarkDue(std::uint32_t idx, ChannelState& st, bool by_period) {
    st.due_by_period = st.due_by_period || by_period;
    if (st.due_queued) return;
    st.due_queued = true;
    st.due_round = round_;
    // Never full: a channel is in the ring at most once and the ring holds max_channels.
    due_ring_[(due_head_ + due_count_) % due_ring_.size()] = idx;
    ++due_count_;
    counters.estimates_pending.store(due_count_, std::memory_order_relaxed);
  }

  // Period cadence (steady clock): queues the channels with new samples whose last estimate is
  // older than period_ns. Only marks (a few ns per channel), so a pass over 10,000 channels does
  // not hold samples behind ~0.5 s of estimates as running them in place did.
  void MarkPeriodDue(std::int64_t now_ns, std::int64_t period_ns) {
    for (std::uint32_t idx : owned_) {
      if (!states_[idx]) continue;  // failed
      ChannelState& st = *states_[idx];
      if (st.dirty && now_ns - st.last_estimate_steady_ns >= period_ns) MarkDue(idx, st, true);
    }
  }

  // Runs waiting estimates, oldest due first, without letting samples pile up behind them: while
  // the queue is below the defer mark they run until it reaches the mark again; above it, one
  // runs per estimate_forced_every messages taken (so every due channel is estimated eventually:
  // FIFO order, and a bounded number of messages per estimate). Deterministic: no clock.
  void RunDue(std::size_t taken) {
    if (queue_.size_approx() < defer_depth_) {
      forced_credit_ = 0;
      do {
        RunOneDue();
      } while (due_count_ > 0 && queue_.size_approx() < defer_depth_);
      return;
    }
    forced_credit_ += taken;
    if (forced_credit_ >= pool_->options_.estimate_forced_every) {
      forced_credit_ = 0;
      RunOneDue();
    }
  }

  void RunOneDue() {
    const std::uint32_t idx = due_ring_[due_head_];
    due_head_ = (due_head_ + 1) % due_ring_.size();
    --due_count_;
    counters.estimates_pending.store(due_count_, std::memory_order_relaxed);
    if (!states_[idx]) return;  // failed while it waited
    ChannelState& st = *states_[idx];
    st.due_queued = false;
    const bool by_period = st.due_by_period;
    st.due_by_period = false;
    // Nothing new since, or no longer due: a timeline restart emptied the window meanwhile.
    if (!st.dirty || (!by_period && !st.estimator.EstimateDue())) return;
    if (st.due_round != round_) {
      Bump(pool_->channels_[idx].estimates_deferred);
      Bump(counters.estimates_deferred);
    }
    Estimate(idx, st, Now(), false);
  }

  // Estimates channels with samples since their last estimate: all of them when `final`,
  // otherwise those whose last estimate is older than period_ns (the period cadence).
  void Sweep(std::int64_t now_ns, std::int64_t period_ns, bool final_estimate) {
    for (std::uint32_t idx : owned_) {
      if (!states_[idx]) continue;  // failed
      ChannelState& st = *states_[idx];
      if (!st.dirty) continue;  // nothing new since the last estimate: no final duplicate
      if (!final_estimate && now_ns - st.last_estimate_steady_ns < period_ns) continue;
      Estimate(idx, st, now_ns, final_estimate);
    }
  }

  void Estimate(std::uint32_t idx, ChannelState& st, std::int64_t now_ns, bool final_estimate) {
    core::BiasEstimate e;
    try {
      e = st.estimator.Estimate(scratch_);
    } catch (const std::exception& ex) {
      Fail(idx, ex.what());
      return;
    } catch (...) {
      Fail(idx, "unknown exception in the estimator");
      return;
    }
    st.dirty = false;
    st.last_estimate_steady_ns = now_ns;
    ++st.estimate_seq;
    if (e.status == core::EstimateStatus::kOk) {
      st.channel_correction = {true, e.s_beta_rad, e.sigma_s_beta_rad, e.t_last_ns,
                               st.estimate_seq};
    }
    ChannelCounters& cc = pool_->channels_[idx];
    Bump(cc.estimates);
    cc.last_estimate_status.store(static_cast<std::uint8_t>(e.status), std::memory_order_relaxed);
    Bump(counters.estimates);
    if (pool_->sink_ != nullptr) {
      pool_->sink_->OnEstimate(pool_->registry_.id(idx), index_, e, st.estimate_seq,
                               final_estimate);
    }
  }

  // The pool's steady clock (PoolOptions::clock): every duration the worker decides on.
  std::int64_t Now() const { return pool_->clock_->SteadyNs(); }

  WorkerPool* pool_;
  std::uint32_t index_;
  moodycamel::BlockingConcurrentQueue<Message> queue_;
  moodycamel::ProducerToken producer_token_;
  std::vector<std::unique_ptr<ChannelState>> states_;  // by channel index; only ours non-null
  std::vector<std::uint32_t> owned_;
  // Channels whose estimate is due, oldest first (a ring: each channel at most once). Worker
  // thread only.
  std::vector<std::uint32_t> due_ring_;
  std::size_t due_head_ = 0;
  std::size_t due_count_ = 0;
  std::size_t defer_depth_;
  std::uint64_t forced_credit_ = 0;        // messages taken since the last forced estimate
  std::uint64_t round_ = 0;                // dequeue rounds of the worker loop
  std::vector<std::int64_t> activity_ns_;  // by slot: steady time of its last dequeued message
  std::vector<std::uint8_t> tracked_;      // by slot: in owned_
  moodycamel::ConcurrentQueue<RetireNote> retire_queue_;  // to the producer
  moodycamel::ProducerToken retire_token_;
  std::vector<core::Sample> scratch_;
  // Passes and sensors (worker thread only). A std::map: node addresses are stable (ChannelState
  // points at them) and a string_view finds a sensor without allocating.
  std::map<std::string, SensorState, std::less<>> sensors_;
  std::vector<core::PassEstimate> finished_passes_;
  // Compensation: the corrected samples of one channel (corrected_channel_) not yet handed over.
  std::vector<CorrectedSample> corrected_;
  std::uint32_t corrected_channel_ = 0;
  static constexpr std::int64_t kPassCheckNs = 100'000'000;  // idle-pass scan every 100 ms
  std::atomic<bool> stop_{false};
  std::thread thread_;
  // Snapshot requests (any one thread) and their completion (this worker): see Snapshot().
  std::atomic<std::uint64_t> snapshot_requested_{0};
  std::atomic<std::uint64_t> snapshot_done_{0};
  std::vector<ChannelCheckpoint> snapshot_;
  bool snapshot_ok_ = true;
};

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
    // A channel's window never spans two passes (core/channel_estimator.h).
    if (options_.channel.pass_gap_ns == 0) options_.channel.pass_gap_ns = pc.gap_ns;
  }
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

ChannelRegistry::Lookup WorkerPool::Admit(std::string_view channel_id, bool* quota_refused) {
  *quota_refused = false;
  ChannelRegistry::Lookup l{ChannelRegistry::Outcome::kChannelLimit, ChannelRegistry::kNone};
  std::uint32_t sensor = ChannelRegistry::kNone;
  if (sensors_ != nullptr) {
    // Quota: only a channel not yet known costs a second probe (the quota check sits between).
    l = registry_.Find(channel_id);
    if (l.outcome == ChannelRegistry::Outcome::kChannelLimit) {  // not present
      if (!QuotaAdmits(channel_id, &sensor)) {
        *quota_refused = true;
        return l;
      }
      l = registry_.FindOrInsert(channel_id);
      if (l.outcome != ChannelRegistry::Outcome::kInserted && sensor != ChannelRegistry::kNone &&
          sensor_slots_[sensor] == 0) {
        sensors_->Release(sensor);  // admitted a new sensor, but the channel got no slot
      }
    }
  } else {
    l = registry_.FindOrInsert(channel_id);
  }
  if (l.outcome == ChannelRegistry::Outcome::kInserted) {
    owner_[l.index] = WorkerOf(l.index);
    handed_[l.index] = false;
    if (sensors_ != nullptr) {
      sensor_of_[l.index] = sensor;  // kNone: an id with an empty sensor part, not counted
      if (sensor != ChannelRegistry::kNone) ++sensor_slots_[sensor];
    }
  }
  return l;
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
  if (!workers_[owner_[l.index]]->TryEnqueue(Message{l.index, sample})) {
    Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kQueueOverflow)]);
    NoteIngestRefusal(l.index);
    return SubmitResult::kQueueFull;
  }
  ++enqueued_[l.index];
  handed_[l.index] = true;
  return SubmitResult::kQueued;
}

// --- Channel lifecycle (producer side) ------------------------------------------------------

void WorkerPool::ReclaimRetired() {
  std::uint64_t taken = 0;
  RetireNote note{};
  for (auto& w : workers_) {
    while (w->TakeRetired(&note)) {
      ++taken;
      // The worker processed every message we enqueued for the slot: nothing is in flight and
      // nothing can be enqueued any more once the id is out of the table. Otherwise a sample
      // arrived after the worker decided: the channel lives on and the note is void.
      if (registry_.generation(note.channel_index) == note.generation &&
          enqueued_[note.channel_index] == note.processed) {
        FreeSlot(note.channel_index);
      }
    }
  }
  if (taken > 0) retire_pending_.fetch_sub(taken, std::memory_order_relaxed);
}

void WorkerPool::FreeSlot(std::uint32_t index) {
  // The generation turns even first; the counters are then zeroed with release stores, so a
  // reader that saw a zeroed counter (acquire load) and re-checks the generation knows the slot
  // changed and drops what it read (StatusPublisher). No stand-alone fence: TSan models none.
  registry_.Release(index);
  ChannelCounters& cc = channels_[index];
  // Fold into the retired totals, then zero: the service-wide identity received = accepted +
  // rejected keeps holding after the release (readers may see a sample twice for an instant).
  auto fold = [](std::atomic<std::uint64_t>& into, std::atomic<std::uint64_t>& from) {
    into.store(into.load(std::memory_order_relaxed) + from.load(std::memory_order_relaxed),
               std::memory_order_relaxed);
    from.store(0, std::memory_order_release);
  };
  fold(retired_.received, cc.received);
  fold(retired_.accepted, cc.accepted);
  for (std::size_t r = 0; r < kRejectReasonCount; ++r) fold(retired_.rejected[r], cc.rejected[r]);
  fold(retired_.estimates, cc.estimates);
  fold(retired_.seq_gaps, cc.seq_gaps);
  fold(retired_.seq_reordered, cc.seq_reordered);
  fold(retired_.timeline_resets, cc.timeline_resets);
  cc.last_receive_wall_ns.store(0, std::memory_order_release);
  cc.last_sample_t_ns.store(0, std::memory_order_release);
  cc.last_estimate_status.store(0xFF, std::memory_order_release);
  // `failure` keeps its old text until a new failure rewrites it: readers only read it after an
  // acquire of failed == true of the current generation.
  cc.failed.store(false, std::memory_order_relaxed);
  if (sensors_ != nullptr) {
    const std::uint32_t s = sensor_of_[index];
    if (s != ChannelRegistry::kNone && --sensor_slots_[s] == 0) {
      sensors_->Release(s);  // the sensor holds no slot: forget it (and its log-once mark)
      sensor_quota_logged_[s] = false;
    }
  }
  Bump(ingest_.channels_expired);
}

// The receive clock minus the steady clock is constant while the wall clock runs (NTP's slew
// moves it by at most 0.5 ms/s); a step moves it by the step. Its highest value so far carries the
// latest timeline the host has shown: a step back leaves the reference on the timeline before the
// step (the publishers' clocks did not step with ours), a step forward moves it on.
std::int64_t WorkerPool::FutureCheckNowNs(std::int64_t receive_wall_ns) {
  const std::int64_t steady_ns = clock_->SteadyNs();
  const std::int64_t offset_ns = receive_wall_ns - steady_ns;
  if (!wall_offset_seen_ || offset_ns > wall_offset_high_ns_) {
    wall_offset_high_ns_ = offset_ns;
    wall_offset_seen_ = true;
  }
  return steady_ns + wall_offset_high_ns_;  // >= receive_wall_ns
}

bool WorkerPool::InFuture(std::int64_t t_ns, std::int64_t receive_wall_ns) {
  const std::int64_t skew_ns = options_.max_future_skew_ns;
  // Compared as t > now first: the difference of two arbitrary int64 could overflow.
  const bool ahead_of_receive = t_ns > receive_wall_ns && t_ns - receive_wall_ns > skew_ns;
  // The reference is never behind the receive clock, so a sample within the skew of it is not
  // in the future: the steady clock is read only to sample the offset (every 64th) and for a
  // sample the receive clock alone would refuse.
  if (!ahead_of_receive && (future_checks_++ & 63) != 0) return false;
  const std::int64_t now_ns = FutureCheckNowNs(receive_wall_ns);
  return t_ns > now_ns && t_ns - now_ns > skew_ns;
}

void WorkerPool::NoteIngestRefusal(std::uint32_t index) {
  if (handed_[index] || options_.channel_expiry_ns == 0) return;
  unhanded_activity_ns_[index] = clock_->SteadyNs();
  if (!unhanded_listed_[index]) {
    unhanded_listed_[index] = true;
    unhanded_.push_back(index);  // reserved for max_channels, listed once: never allocates
  }
}

void WorkerPool::ExpireUnhanded(std::int64_t now_ns) {
  const std::int64_t expiry_ns = options_.channel_expiry_ns;
  // As often as a worker looks for its idle channels (Worker::Run).
  if (now_ns - unhanded_checked_ns_ <
      std::clamp<std::int64_t>(expiry_ns / 4, 1'000'000, 1'000'000'000)) {
    return;
  }
  unhanded_checked_ns_ = now_ns;
  std::size_t keep = 0;
  for (const std::uint32_t idx : unhanded_) {
    if (handed_[idx]) {
      unhanded_listed_[idx] = false;  // a worker has it now, and expires it when idle
    } else if (now_ns - unhanded_activity_ns_[idx] >= expiry_ns) {
      // Nothing of it was ever enqueued: no message in flight, no worker state to retire.
      unhanded_listed_[idx] = false;
      FreeSlot(idx);
    } else {
      unhanded_[keep++] = idx;
    }
  }
  unhanded_.resize(keep);  // shrinking: never allocates
}

bool WorkerPool::QuotaAdmits(std::string_view channel_id, std::uint32_t* sensor) {
  const std::string_view sensor_id = core::SensorIdOf(channel_id, options_.sensor_map);
  const ChannelRegistry::Lookup s = sensors_->FindOrInsert(sensor_id);
  // No sensor slot (more sensors than channels: impossible while the channel table has room) or
  // an invalid id: the channel lookup decides (channel limit, invalid id).
  if (s.index == ChannelRegistry::kNone) return true;
  if (sensor_slots_[s.index] < options_.max_channels_per_sensor) {
    *sensor = s.index;
    return true;
  }
  if (!sensor_quota_logged_[s.index]) {
    sensor_quota_logged_[s.index] = true;
    if (options_.on_sensor_quota) options_.on_sensor_quota(sensor_id);
  }
  return false;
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
