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
        states_(pool->options_.max_channels) {
    owned_.reserve(pool->options_.max_channels);
    finished_passes_.reserve(pool->options_.passes.config.max_manoeuvres_per_pass + 2);
    // Capped: a window too large to allocate must fail its channels (Fail), not the pool.
    scratch_.reserve(std::min<std::size_t>(pool->options_.channel.window_samples, 1 << 16));
  }

  // Producer side (the single ingest thread). Never allocates: the blocks were preallocated by
  // the queue's constructor and the explicit producer's index covers all of them.
  bool TryEnqueue(const Message& m) { return queue_.try_enqueue(producer_token_, m); }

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
    // Passes (PoolOptions::passes; null when off). `sensor` points into the worker's sensors_.
    std::unique_ptr<core::PassTracker> passes;
    SensorState* sensor = nullptr;
    std::string_view sensor_id;  // the key of *sensor in sensors_ (stable: a map node)
    int next_pass_index = 0;     // published pass index of the channel: 0, 1, ... (pass.h)
    std::int64_t last_accept_steady_ns = 0;
  };

  // One sensor's combination of the passes of all its channels; every one of them is on this
  // worker (the worker choice hashes the sensor id), so no lock.
  struct SensorState {
    explicit SensorState(const core::SensorCombinerConfig& c) : combiner(c) {}
    core::SensorCombiner combiner;
    int next_pass_id = 0;  // the combiner's pass label: the sensor's passes in arrival order
    std::uint64_t seq = 0;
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
      std::int64_t last_sweep_ns = SteadyNs();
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
        const std::int64_t t0 = SteadyNs();
        for (std::size_t i = 0; i < n; ++i) Process(buf[i], t0);
        std::int64_t t1 = SteadyNs();
        if (period_ns > 0 && t1 - last_sweep_ns >= period_ns) {
          sweep_pos_ = 0;  // start a new pass over the owned channels
          sweeping_ = true;
          last_sweep_ns = t1;
        }
        if (pool_->options_.passes.enabled && t1 - last_pass_check_ns >= kPassCheckNs) {
          CloseIdlePasses(t1);
          last_pass_check_ns = t1;
        }
        if (sweeping_) {
          // A bounded slice per loop, so samples are not held behind a whole pass: at 10,000
          // channels one pass is ~0.5 s of estimates and the queues overflowed behind it.
          sweeping_ = SweepSlice(t1, period_ns, kSweepSlice);
          t1 = SteadyNs();
        }
        if (n > 0) {
          counters.processed.store(counters.processed.load(std::memory_order_relaxed) + n,
                                   std::memory_order_relaxed);
        }
        counters.busy_ns.store(
            counters.busy_ns.load(std::memory_order_relaxed) + static_cast<std::uint64_t>(t1 - t0),
            std::memory_order_relaxed);
        if (stopping && n == 0) break;
      }
      Sweep(SteadyNs(), 0, true);
      CloseAllPasses();
    } catch (...) {
      Bump(counters.errors);  // a bug: counted and visible in /metrics, never a crash
    }
  }

  // One channel's failure must not stop the worker: an exception in its processing (a window it
  // cannot allocate, a bug on its data) fails that channel alone, with the reason in its status.
  void Process(const Message& m, std::int64_t now_ns) {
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

  void ProcessSample(const Message& m, std::int64_t now_ns) {
    ChannelCounters& cc = pool_->channels_[m.channel_index];
    std::unique_ptr<ChannelState>& slot = states_[m.channel_index];
    if (!slot) {  // first sample of the channel: the one allocation per channel
      // The cadence offset uses hash bits that neither the worker nor the shard choice uses.
      const std::uint64_t h = Fnv1a64(pool_->registry_.id(m.channel_index));
      slot = std::make_unique<ChannelState>(pool_->options_.channel,
                                            static_cast<std::uint32_t>(h >> 40));
      owned_.push_back(m.channel_index);
      Bump(counters.channels);
      if (pool_->options_.passes.enabled) StartPasses(m.channel_index, *slot);
    }
    ChannelState& st = *slot;
    const std::uint64_t seq = m.input.seq;
    const std::int64_t t_ns = m.input.sample.t_ns;
    // seq 0: the publisher does not number its samples (before, every sample of such a publisher
    // but its first was refused duplicate_seq): no duplicate or gap logic then.
    if (seq != 0) {
      switch (ClassifySeq(st, cc, seq)) {
        case SeqClass::kNew:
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
            if (t_ns < st.estimator.last_t_ns() && NewTimeline(st, t_ns)) {
              RestartPasses(m.channel_index, st);
              StartTimeline(st, cc, seq);
            } else {
              Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)]);
              return;
            }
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
    st.dirty = true;
    Bump(cc.accepted);
    cc.last_sample_t_ns.store(m.input.sample.t_ns, std::memory_order_relaxed);
    if (st.passes) TrackPass(m.channel_index, st, m.input.sample, now_ns);
    if (st.estimator.EstimateDue()) Estimate(m.channel_index, st, now_ns, false);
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
    }
    st.sensor = &it->second;
    st.sensor_id = it->first;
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
    if (st.passes->Add(s, &finished_passes_)) PublishPasses(idx, st);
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
      if (pool_->sink_ != nullptr) {
        pool_->sink_->OnSensor(st.sensor_id, index_, sensor.combiner.Estimate(), sensor.seq);
      }
    }
    finished_passes_.clear();
  }

  // The pass timeout: a channel idle (wall clock) longer than the timeout has finished its pass.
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

  // Continues the current pass at sweep_pos_, estimating at most `slice` channels that are due
  // (new samples, last estimate older than period_ns). Returns true while the pass is unfinished.
  bool SweepSlice(std::int64_t now_ns, std::int64_t period_ns, int slice) {
    int done = 0;
    while (sweep_pos_ < owned_.size() && done < slice) {
      const std::uint32_t idx = owned_[sweep_pos_++];
      if (!states_[idx]) continue;  // failed
      ChannelState& st = *states_[idx];
      if (!st.dirty || now_ns - st.last_estimate_steady_ns < period_ns) continue;
      Estimate(idx, st, now_ns, false);
      ++done;
    }
    return sweep_pos_ < owned_.size();
  }

  // Estimates channels with samples since their last estimate: all of them when `final`,
  // otherwise those whose last estimate is older than period_ns (wall-clock cadence).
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
    ChannelCounters& cc = pool_->channels_[idx];
    Bump(cc.estimates);
    cc.last_estimate_status.store(static_cast<std::uint8_t>(e.status), std::memory_order_relaxed);
    Bump(counters.estimates);
    if (pool_->sink_ != nullptr) {
      pool_->sink_->OnEstimate(pool_->registry_.id(idx), index_, e, st.estimate_seq,
                               final_estimate);
    }
  }

  WorkerPool* pool_;
  std::uint32_t index_;
  moodycamel::BlockingConcurrentQueue<Message> queue_;
  moodycamel::ProducerToken producer_token_;
  std::vector<std::unique_ptr<ChannelState>> states_;  // by channel index; only ours non-null
  std::vector<std::uint32_t> owned_;
  // Wall-clock sweep in slices (worker thread only).
  static constexpr int kSweepSlice = 16;  // ~1 ms of estimates between two dequeues
  std::size_t sweep_pos_ = 0;
  bool sweeping_ = false;
  std::vector<core::Sample> scratch_;
  // Passes and sensors (worker thread only). A std::map: node addresses are stable (ChannelState
  // points at them) and a string_view finds a sensor without allocating.
  std::map<std::string, SensorState, std::less<>> sensors_;
  std::vector<core::PassEstimate> finished_passes_;
  static constexpr std::int64_t kPassCheckNs = 100'000'000;  // idle-pass scan every 100 ms
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

WorkerPool::WorkerPool(const PoolOptions& options, EstimateSink* sink)
    : options_(options),
      sink_(sink),
      registry_(options.max_channels == 0 ? 1 : options.max_channels),
      channels_(new ChannelCounters[options.max_channels == 0 ? 1 : options.max_channels]),
      owner_(new std::uint32_t[options.max_channels == 0 ? 1 : options.max_channels]) {
  if (options.workers == 0) throw std::invalid_argument("pool: workers must be >= 1");
  if (options.max_channels == 0) throw std::invalid_argument("pool: max_channels must be >= 1");
  if (options.queue_capacity < 64) throw std::invalid_argument("pool: queue_capacity < 64");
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
  }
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
  const ChannelRegistry::Lookup l = registry_.FindOrInsert(channel_id);
  switch (l.outcome) {
    case ChannelRegistry::Outcome::kInvalidId:
      Bump(ingest_.rejected_invalid_channel_id);
      return SubmitResult::kInvalidChannelId;
    case ChannelRegistry::Outcome::kChannelLimit:
      Bump(ingest_.rejected_channel_limit);
      return SubmitResult::kChannelLimit;
    case ChannelRegistry::Outcome::kInserted:
      owner_[l.index] = WorkerOf(l.index);
      break;
    case ChannelRegistry::Outcome::kFound:
      break;
  }
  ChannelCounters& cc = channels_[l.index];
  Bump(cc.received);
  cc.last_receive_wall_ns.store(receive_wall_ns, std::memory_order_relaxed);
  // Compared as t > receive first: the difference of two arbitrary int64 could overflow.
  if (options_.max_future_skew_ns > 0 && sample.sample.t_ns > receive_wall_ns &&
      sample.sample.t_ns - receive_wall_ns > options_.max_future_skew_ns) {
    Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kTimeInFuture)]);
    return SubmitResult::kTimeInFuture;
  }
  if (!workers_[owner_[l.index]]->TryEnqueue(Message{l.index, sample})) {
    Bump(cc.rejected[static_cast<std::size_t>(RejectReason::kQueueOverflow)]);
    return SubmitResult::kQueueFull;
  }
  return SubmitResult::kQueued;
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
