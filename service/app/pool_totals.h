// Service-wide totals summed over the pool's per-channel counters: for /metrics, ServiceStatus
// and the shutdown log line. Any thread (relaxed loads: eventually-consistent totals).
#pragma once

#include <cstdint>

#include "pool/counters.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct PoolTotals {
  std::uint64_t received = 0, accepted = 0, estimates = 0, timeline_resets = 0;
  std::uint32_t channels_failed = 0;
  std::uint64_t rejected[kRejectReasonCount] = {};
  std::uint64_t rejected_channel_limit = 0, rejected_invalid_channel_id = 0;
  std::uint64_t rejected_sensor_quota = 0;
  std::uint64_t rejected_all = 0;  // every reason above, including the service-wide ones
  // Live channels (slots held now) and channels whose slot was freed after their expiry; the
  // sums above include the freed channels' counters (RetiredCounters).
  std::uint32_t channels_live = 0;
  std::uint64_t channels_expired = 0;
};

PoolTotals SumPoolCounters(const WorkerPool& pool);

}  // namespace goniobias::service
