// One worker of the pool (worker_pool.h): its thread, its queue, and the channels it owns. The
// per-channel work is the pipeline's (service/pipeline/channel_pipeline.h); the worker schedules
// it: the run loop and its parking (worker.cc), the channels' lifecycle, passes and estimates
// (worker_channels.cc), the due-estimate queue (due_queue.h), and the checkpoint's seed and
// snapshot (worker_checkpoint.cc). Private to the pool.
#pragma once

#include <concurrentqueue/blockingconcurrentqueue.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/channel_pipeline.h"
#include "pipeline/sensor_pipeline.h"
#include "pool/due_queue.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

// A sample for a channel slot, as it crosses the queue: fixed size, trivially copyable.
struct WorkerMessage {
  std::uint32_t channel_index;
  InputSample input;
};
static_assert(std::is_trivially_copyable_v<WorkerMessage>, "messages are copied through the queue");

class WorkerPool::Worker {
 public:
  Worker(WorkerPool* pool, std::uint32_t index);

  // Producer side (the single ingest thread). Never allocates: the blocks were preallocated by
  // the queue's constructor and the explicit producer's index covers all of them.
  bool TryEnqueue(const WorkerMessage& m) { return queue_.try_enqueue(producer_token_, m); }
  // Producer side: the next slot this worker retired (RetireChannel), if any.
  bool TakeRetired(RetireNote* note) {
    return retire_queue_.try_dequeue_from_producer(retire_token_, *note);
  }

  void Start();
  void Stop();
  std::size_t depth() const { return queue_.size_approx(); }
  WorkerCounters counters;

  // --- Checkpoints (worker_checkpoint.cc) ----------------------------------------------------
  // Before Start() only (no worker thread yet; std::thread's start publishes what is written
  // here): the channel's state as its first sample would create it, refilled from `c`.
  void Seed(std::uint32_t idx, const ChannelCheckpoint& c, RestoreReport* r);
  // The windows of this worker's live channels, appended to `out`. The worker's own thread (or
  // any thread while none runs). Allocates.
  bool TakeSnapshot(std::vector<ChannelCheckpoint>* out) noexcept;
  void RequestSnapshot() { snapshot_requested_.fetch_add(1, std::memory_order_relaxed); }
  bool SnapshotReady() const {
    return snapshot_done_.load(std::memory_order_acquire) ==
           snapshot_requested_.load(std::memory_order_relaxed);
  }
  // After SnapshotReady(): false when the copy failed.
  bool MoveSnapshot(std::vector<ChannelCheckpoint>* out);

 private:
  // --- The loop (worker.cc) ------------------------------------------------------------------
  void Run() noexcept;
  void RefuseUntilStopped() noexcept;
  void AnswerSnapshot();

  // --- Channels (worker_channels.cc) ---------------------------------------------------------
  void Process(const WorkerMessage& m, std::int64_t now_ns);
  void ProcessSample(const WorkerMessage& m, std::int64_t now_ns);
  void Fail(std::uint32_t idx, const char* what) noexcept;
  ChannelPipeline& CreateState(std::uint32_t idx);
  void StartPasses(std::uint32_t idx, ChannelPipeline& st);
  void AddCorrected(std::uint32_t idx, const ChannelPipeline& st, const InputSample& in,
                    const core::Sample& resolved);
  void FlushCorrected() noexcept;
  void CloseIdlePasses(std::int64_t now_ns);
  void CloseAllPasses();
  void GuardedClose(std::uint32_t idx, ChannelPipeline& st, core::PassEnd end) noexcept;
  void TrackActivity(std::uint32_t idx, std::int64_t now_ns);
  void ExpireIdle(std::int64_t now_ns, std::int64_t expiry_ns);
  bool RetireChannel(std::uint32_t idx, std::int64_t now_ns);
  void ReleaseChannelState(std::uint32_t idx);
  void MarkDue(std::uint32_t idx, bool by_period);
  void MarkPeriodDue(std::int64_t now_ns, std::int64_t period_ns);
  void RunDue(std::size_t taken);
  void RunOneDue(const DueQueue::Due& due);
  void Sweep(std::int64_t now_ns, std::int64_t period_ns, bool final_estimate);
  void Estimate(std::uint32_t idx, ChannelPipeline& st, std::int64_t now_ns, bool final_estimate);

  // The pool's steady clock (PoolOptions::clock): every duration the worker decides on.
  std::int64_t Now() const { return pool_->clock_->SteadyNs(); }

  WorkerPool* pool_;
  std::uint32_t index_;
  moodycamel::BlockingConcurrentQueue<WorkerMessage> queue_;
  moodycamel::ProducerToken producer_token_;
  std::vector<std::unique_ptr<ChannelPipeline>> states_;  // by channel index; only ours non-null
  std::vector<std::uint32_t> owned_;
  DueQueue due_;                           // channels whose estimate is due
  std::uint64_t round_ = 0;                // dequeue rounds of the worker loop
  std::vector<std::int64_t> activity_ns_;  // by slot: steady time of its last dequeued message
  std::vector<std::uint8_t> tracked_;      // by slot: in owned_
  moodycamel::ConcurrentQueue<RetireNote> retire_queue_;  // to the producer
  moodycamel::ProducerToken retire_token_;
  std::vector<core::Sample> scratch_;
  // Passes and sensors (worker thread only). A std::map: node addresses are stable (a channel's
  // pipeline points at its sensor) and a string_view finds a sensor without allocating.
  std::map<std::string, SensorPipeline, std::less<>> sensors_;
  PipelineOutput out_;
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

}  // namespace goniobias::service
