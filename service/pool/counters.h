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
  kNonFinite,       // NaN or infinite angle or sigma
  kBetaOutOfRange,  // |beta| > pi/2
  kInvalidSigma,    // negative sigma
  kTimeBackwards,   // t_ns older than the newest accepted sample of the channel
  kDuplicateSeq,    // seq equal to the last accepted one, or lower while time does not advance
  kQueueOverflow,   // the owning worker's queue was full (service overloaded)
  kOther,           // a refusal code the core added later; counted, never lost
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
    case RejectReason::kOther:
      return "other";
    case RejectReason::kCount:
      break;
  }
  return "unknown";
}

// Per-channel counters. Writers: `received`, `last_receive_wall_ns` and
// rejected[kQueueOverflow] by the ingest thread; everything else by the worker owning the channel.
// Cache-line aligned so two channels of two workers never share a line (false sharing).
struct alignas(64) ChannelCounters {
  std::atomic<std::uint64_t> received{0};
  std::atomic<std::int64_t> last_receive_wall_ns{0};
  std::atomic<std::uint64_t> accepted{0};
  std::array<std::atomic<std::uint64_t>, kRejectReasonCount> rejected{};
  std::atomic<std::int64_t> last_sample_t_ns{0};
  std::atomic<std::uint64_t> estimates{0};
  std::atomic<std::uint64_t> seq_gaps{0};  // seq values never received (loss upstream or in DDS)
  std::atomic<std::uint8_t> last_estimate_status{0xFF};  // core::EstimateStatus, 0xFF = none yet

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
  std::atomic<std::uint64_t> errors{0};  // exceptions caught at the thread entry (bugs)
};

// Totals that belong to no known channel; writer: the ingest thread.
struct alignas(64) IngestCounters {
  std::atomic<std::uint64_t> rejected_channel_limit{0};
  std::atomic<std::uint64_t> rejected_invalid_channel_id{0};
};

}  // namespace goniobias::service
