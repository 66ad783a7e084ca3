// The service's input: readers of AngleSamples and AngleSampleBatches that hand every sample to
// one callback, taken on the Fast DDS receive threads as data arrives.
//
// Why the receive thread takes: Fast DDS 2.9 searches a reader's history linearly for every
// received change, so a history that a separate thread drains later grows and makes every
// sample dearer; taken in the listener it stays near empty (docs/performance.md).
//
// Threads: the callback is only ever called by one thread at a time, with happens-before between
// consecutive callers (a lock-free combining guard, see TakeSamples), so it may feed a
// single-producer queue. Per sample: no lock, no allocation (the wire objects taken into are
// reused). Errors: the constructor throws std::runtime_error naming the entity that failed.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string_view>

#include "dds/participant.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct SampleIngestOptions {
  SampleTopics topics;
  std::uint32_t max_channels = 1024;        // sizes the readers (with headroom: endpoints.h)
  std::uint32_t sample_history_depth = 64;  // per channel, single samples; batches: depth / 8
  // RELIABLE + TRANSIENT_LOCAL readers with KEEP_ALL history (goniobias_samples_reader_refill):
  // publishers that keep history deliver it again after a restart, and a full reader history
  // makes them resend rather than lose samples. Only such publishers match.
  bool refill = false;
  // Secure profile: deliver a sample only if its channel's sensor (SensorOfChannel) is one its
  // writer is permitted for (the writer's sensor.<ID> partitions, dds/endpoints.h WriterSensors);
  // the others are refused and counted as samples_sensor_not_permitted. Off: no check (without
  // authentication a partition proves nothing).
  bool check_sensor = false;
};

class SampleIngest {
 public:
  using SampleCallback = std::function<void(std::string_view channel_id, const InputSample&)>;

  struct Counters {
    std::uint64_t samples_lost = 0;      // DDS-level loss reported by the readers
    std::uint64_t samples_rejected = 0;  // refused by the readers' resource limits
    // Current publications matched: on either input topic (the larger count), and per topic.
    std::uint32_t sample_writers_matched = 0;
    std::uint32_t single_writers_matched = 0, batch_writers_matched = 0;
    std::uint64_t listener_errors = 0;  // exceptions caught around the callback
    // check_sensor: samples whose channel belongs to a sensor their writer is not permitted for
    // (reason sensor_not_permitted in /metrics); each offending writer is also logged once.
    std::uint64_t samples_sensor_not_permitted = 0;
  };

  // `participant` must outlive this object.
  SampleIngest(Participant& participant, const SampleIngestOptions& options);
  ~SampleIngest();  // Stop(), then deletes the readers
  SampleIngest(const SampleIngest&) = delete;
  SampleIngest& operator=(const SampleIngest&) = delete;

  // From now on the listeners call `sink` for every sample as it arrives, and a fallback thread
  // takes what arrives around Start and Stop (woken by the listeners while not started, and every
  // 50 ms). `idle` (optional) is called by the fallback thread on each of its wake-ups, as the
  // sink's single producer (under the same guard, skipped when a taker is at work): the pool
  // frees retired channel slots there while no sample arrives. Call once.
  void Start(SampleCallback sink, std::function<void()> idle = {});
  // After it returns `sink` is no longer called: the listeners have left it and the fallback
  // thread made a last take and exited. Call it before stopping what `sink` feeds. Idempotent.
  void Stop();

  // Without Start: waits until a reader signals data (or the timeout), then TakeSamples.
  bool WaitForData(std::int64_t timeout_us);
  // Takes everything available from both readers and calls `sink` once per sample, in arrival
  // order per reader. Returns the number delivered. Any thread may call it; a caller that finds
  // another taker at work leaves a mark and returns 0 at once, and the taker takes again for it.
  std::size_t TakeSamples(const SampleCallback& sink);

  Counters counters() const;  // any thread

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace goniobias::service
