// One channel's accounting: why a sample was refused, and the counters of a channel that its
// driver (a pool worker, `goniobias estimate`) writes and the reporters (status topic, /metrics)
// read. Every counter has exactly one writing thread, so relaxed atomics suffice: readers only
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

// +1 on a counter with a single writer; relaxed: readers want totals, not ordering.
inline void Bump(std::atomic<std::uint64_t>& c, std::uint64_t by = 1) {
  c.store(c.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

}  // namespace goniobias::service
