// Input accounting shared between the ingest thread, the workers and the reporters (status topic,
// /metrics). Every counter has exactly one writing thread, so relaxed atomics suffice: readers only
// need eventually-consistent totals, never a consistent snapshot across counters.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string_view>

namespace goniobias::service {

// Why a sample was refused. Stable names: they appear in /metrics and docs/service.md.
enum class RejectReason : std::uint8_t {
  kNonFinite,         // NaN or infinite angle or sigma
  kBetaOutOfRange,    // |beta| > pi/2
  kInvalidSigma,      // negative sigma
  kTimeBackwards,     // t_ns older than the newest accepted sample of the channel
  kDuplicateSeq,      // seq equal to the last accepted one, or lower while time does not advance
  kQueueOverflow,     // the owning worker's queue was full (service overloaded)
  kTimeInFuture,      // t_ns further ahead of the receive clock than the configured skew
  kSigmaOutOfBounds,  // a sigma outside the configured plausible range
  kAlphaOutOfRange,   // |alpha| beyond the configured number of turns
  kChannelError,      // the channel failed (an exception in its processing): see its status
  kOutOfOrder,        // arrived after a later seq and is older than the window's newest sample
  kWorkerStopped,     // the owning worker thread stopped (a bug): it only counts what it gets
  kTimeOutOfRange,    // |t_ns| >= 2^62 ns (core::kMaxAbsTimeNs): differences would overflow
  kOther,             // a refusal code the core added later; counted, never lost
  kCount
};
inline constexpr std::size_t kRejectReasonCount = static_cast<std::size_t>(RejectReason::kCount);

constexpr std::string_view ToString(RejectReason r) {
  switch (r) {
    case RejectReason::kNonFinite:
      return "non_finite";
    case RejectReason::kBetaOutOfRange:
      return "beta_out_of_range";
    case RejectReason::kInvalidSigma:
      return "invalid_sigma";
    case RejectReason::kTimeBackwards:
      return "time_backwards";
    case RejectReason::kDuplicateSeq:
      return "duplicate_seq";
    case RejectReason::kQueueOverflow:
      return "queue_overflow";
    case RejectReason::kTimeInFuture:
      return "time_in_future";
    case RejectReason::kSigmaOutOfBounds:
      return "sigma_out_of_bounds";
    case RejectReason::kAlphaOutOfRange:
      return "alpha_out_of_range";
    case RejectReason::kChannelError:
      return "channel_error";
    case RejectReason::kOutOfOrder:
      return "out_of_order";
    case RejectReason::kWorkerStopped:
      return "worker_stopped";
    case RejectReason::kTimeOutOfRange:
      return "time_out_of_range";
    case RejectReason::kOther:
      return "other";
    case RejectReason::kCount:
      break;
  }
  return "unknown";
}

// Per-channel counters. Writers: `received`, `last_receive_wall_ns`, rejected[kQueueOverflow] and
// rejected[kTimeInFuture] by the ingest thread; everything else by the worker owning the channel.
// Cache-line aligned so two channels of two workers never share a line (false sharing).
struct alignas(64) ChannelCounters {
  std::atomic<std::uint64_t> received{0};
  std::atomic<std::int64_t> last_receive_wall_ns{0};
  std::atomic<std::uint64_t> accepted{0};
  std::array<std::atomic<std::uint64_t>, kRejectReasonCount> rejected{};
  std::atomic<std::int64_t> last_sample_t_ns{0};
  std::atomic<std::uint64_t> estimates{0};
  // seq values never received (loss upstream or in DDS): not our own queue_overflow drops, and
  // taken back when a late sample fills its gap (then counted in seq_reordered).
  std::atomic<std::uint64_t> seq_gaps{0};
  std::atomic<std::uint64_t> seq_reordered{0};           // samples that arrived after a later seq
  std::atomic<std::uint8_t> last_estimate_status{0xFF};  // core::EstimateStatus, 0xFF = none yet
  // Times the channel's window restarted on a new timeline (a publisher's clock reset, a replay).
  std::atomic<std::uint64_t> timeline_resets{0};
  // Set once, when an exception in the channel's processing failed it: `failure` (NUL-terminated,
  // written before the release store) says why. Its later samples are refused kChannelError.
  std::atomic<bool> failed{false};
  char failure[96] = {};
  // Estimates that ran later than the worker round in which they fell due, because the worker
  // drained its queue first (overload: the channel's estimate cadence stretched).
  std::atomic<std::uint64_t> estimates_deferred{0};

  std::uint64_t rejected_total() const {
    std::uint64_t sum = 0;
    for (const auto& r : rejected) sum += r.load(std::memory_order_relaxed);
    return sum;
  }
};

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
