// A producer of the service's input (the simulator, a replay tool): writers of AngleSamples and
// AngleSampleBatches.
//
// Threads: Write* are thread-safe (serialised by one mutex: one generated PubSubType is not safe
// for concurrent key computation, docs/fastdds.md) and never throw: they return false and count.
// Errors: the constructor throws std::runtime_error naming the entity that failed.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "dds/participant.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct SampleWriterOptions {
  SampleTopics topics;
  std::uint32_t max_channels = 1024;  // instances of each writer
  // 0: best effort, no history (the goniobias_samples_writer profile). N > 0: RELIABLE +
  // TRANSIENT_LOCAL keeping the last N samples per channel (goniobias_samples_writer_history),
  // which a service with dds.refill_history_depth >= N takes again after its restart.
  std::uint32_t history_depth = 0;
};

class SampleWriter {
 public:
  // Samples one AngleSampleBatch carries at most (idl/goniobias.idl kBatchMaxSamples).
  static constexpr std::uint32_t kMaxBatchSamples = 1024;

  struct Counters {
    std::uint64_t write_failures = 0;
    std::uint32_t sample_readers_matched = 0;  // subscriptions matched by the AngleSamples writer
  };

  // `participant` must outlive this object.
  SampleWriter(Participant& participant, const SampleWriterOptions& options);
  ~SampleWriter();
  SampleWriter(const SampleWriter&) = delete;
  SampleWriter& operator=(const SampleWriter&) = delete;

  bool WriteSample(std::string_view channel_id, const InputSample& s);
  // One AngleSampleBatch of at most kMaxBatchSamples samples: the rest is not sent.
  // Reuses one batch object: does not allocate once it held the largest batch.
  bool WriteBatch(std::string_view channel_id, std::span<const InputSample> samples);

  // Waits (condition, not sleep) until both writers matched at least `n` readers, or the timeout.
  bool WaitReadersMatched(std::uint32_t n, std::int64_t timeout_ms);

  Counters counters() const;  // any thread

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace goniobias::service
