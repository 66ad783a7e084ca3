// The pool's own accounting beside its channels' (pipeline/channel_counters.h), shared between the
// ingest thread, the workers and the reporters (status topic, /metrics). Every counter has exactly
// one writing thread, so relaxed atomics suffice: readers only need eventually-consistent totals,
// never a consistent snapshot across counters.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string_view>

#include "pipeline/channel_counters.h"

namespace goniobias::service {

// Per-worker counters; writer: the worker (queue depth is read from the queue itself).
struct alignas(64) WorkerCounters {
  std::atomic<std::uint64_t> processed{0};  // messages taken from the queue
  std::atomic<std::uint64_t> busy_ns{0};    // time spent processing (excludes parked time)
  std::atomic<std::uint64_t> estimates{0};
  std::atomic<std::uint64_t> channels{0};
  // Exceptions caught at the thread entry: the worker stopped estimating (it then only refuses
  // what its queue gets, counted rejected{worker_stopped}, so that nothing is lost uncounted).
  std::atomic<std::uint64_t> errors{0};
  std::atomic<std::uint64_t> channel_errors{0};  // channels failed by an exception (worker lives)
  std::atomic<std::uint64_t> estimates_deferred{0};  // sum of its channels' estimates_deferred
  std::atomic<std::uint64_t> estimates_pending{0};   // gauge: channels due, waiting for an estimate
  // Passes and sensors (PoolOptions::passes): finished passes estimated, sensor updates made.
  std::atomic<std::uint64_t> passes{0};
  std::atomic<std::uint64_t> sensor_estimates{0};
  std::atomic<std::uint64_t> snapshot_errors{0};  // checkpoint copies that failed (no memory)
  // Compensation (PoolOptions::compensation): corrected samples handed to the sink.
  std::atomic<std::uint64_t> corrected_samples{0};
};

// Totals that belong to no known channel; writer: the ingest thread.
struct alignas(64) IngestCounters {
  std::atomic<std::uint64_t> rejected_channel_limit{0};
  std::atomic<std::uint64_t> rejected_invalid_channel_id{0};
  // Samples of a new channel refused because its sensor already holds max_channels_per_sensor
  // slots (one misbehaving source cannot take every slot).
  std::atomic<std::uint64_t> rejected_sensor_quota{0};
  // Channels whose slot was freed after channel_expiry idle (their counters are in
  // RetiredCounters from then on).
  std::atomic<std::uint64_t> channels_expired{0};
};

// The counters of every channel whose slot was freed, folded in when the slot is freed so that
// service totals (received = accepted + rejected) survive the release. Writer: the ingest thread
// (it frees slots); readers add them to the live channels' sums.
struct alignas(64) RetiredCounters {
  std::atomic<std::uint64_t> received{0};
  std::atomic<std::uint64_t> accepted{0};
  std::array<std::atomic<std::uint64_t>, kRejectReasonCount> rejected{};
  std::atomic<std::uint64_t> estimates{0};
  std::atomic<std::uint64_t> seq_gaps{0};
  std::atomic<std::uint64_t> seq_reordered{0};
  std::atomic<std::uint64_t> timeline_resets{0};
};

}  // namespace goniobias::service
