// The worker's thread: the run loop (dequeue, process, then the periodic jobs: period cadence,
// idle passes, channel expiry, due estimates, snapshot requests), its parking, and what is left
// of it after a bug stopped it.
#include "pool/worker.h"

#include <algorithm>
#include <chrono>

namespace goniobias::service {
namespace {

// Messages a worker takes per dequeue: amortises the queue's per-call cost and the two clock
// reads of the busy-time accounting.
constexpr std::size_t kBulk = 64;

}  // namespace

WorkerPool::Worker::Worker(WorkerPool* pool, std::uint32_t index)
    : pool_(pool),
      index_(index),
      queue_(pool->options_.queue_capacity),
      producer_token_(queue_),
      states_(pool->options_.max_channels),
      due_(pool->options_.max_channels,
           pool->options_.estimate_defer_depth > 0 ? pool->options_.estimate_defer_depth
                                                   : pool->options_.queue_capacity / 16,
           pool->options_.estimate_forced_every),
      activity_ns_(pool->options_.max_channels, 0),
      tracked_(pool->options_.max_channels, 0),
      // Each slot is retired at most once per message it received, and a note is taken at the
      // producer's next Submit: max_channels notes suffice; a full queue only delays a
      // retirement.
      retire_queue_(pool->options_.max_channels + 64),
      retire_token_(retire_queue_) {
  owned_.reserve(pool->options_.max_channels);
  out_.sink = pool->sink_;
  out_.worker = index;
  out_.passes = &counters.passes;
  out_.sensor_estimates = &counters.sensor_estimates;
  out_.finished.reserve(pool->options_.passes.config.max_manoeuvres_per_pass + 2);
  // Capped: a window too large to allocate must fail its channels (Fail), not the pool.
  scratch_.reserve(std::min<std::size_t>(pool->options_.channel.window_samples, 1 << 16));
  if (pool->options_.compensation) corrected_.reserve(kMaxCorrectedBatch);
}

void WorkerPool::Worker::Start() {
  thread_ = std::thread([this] { Run(); });
}

void WorkerPool::Worker::Stop() {
  // Release pairs with the acquire load in Run(): everything enqueued before Stop() is seen by
  // the worker's final drain. SYNC POINT.
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void WorkerPool::Worker::Run() noexcept {
  try {
    moodycamel::ConsumerToken ctok(queue_);
    WorkerMessage buf[kBulk];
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
      if (due_.size() > 0) {
        RunDue(n);
        t1 = SteadyNs();
      }
      if (snapshot_requested_.load(std::memory_order_acquire) !=
          snapshot_done_.load(std::memory_order_relaxed)) {
        AnswerSnapshot();
        t1 = SteadyNs();
      }
      ++round_;
      if (n > 0) {
        Bump(counters.processed, n);
        if (pool_->options_.fault_hook) {
          pool_->options_.fault_hook(index_, counters.processed.load(std::memory_order_relaxed));
        }
      }
      Bump(counters.busy_ns, static_cast<std::uint64_t>(t1 - t0));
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
void WorkerPool::Worker::RefuseUntilStopped() noexcept {
  WorkerMessage buf[kBulk];
  for (;;) {
    const bool stopping = stop_.load(std::memory_order_acquire);
    const std::size_t n = queue_.try_dequeue_bulk(buf, kBulk);
    for (std::size_t i = 0; i < n; ++i) {
      Bump(pool_->channels_[buf[i].channel_index]
               .rejected[static_cast<std::size_t>(RejectReason::kWorkerStopped)]);
    }
    if (n > 0) Bump(counters.processed, n);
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

}  // namespace goniobias::service
