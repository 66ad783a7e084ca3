// Pool totals (see pool_totals.h).
#include "app/pool_totals.h"

#include <fmt/format.h>

namespace goniobias::service {

PoolTotals SumPoolCounters(const WorkerPool& pool, std::uint64_t rejected_sensor_not_permitted) {
  PoolTotals t;
  t.rejected_sensor_not_permitted = rejected_sensor_not_permitted;
  const std::uint32_t n = pool.registry().size();
  for (std::uint32_t i = 0; i < n; ++i) {
    const ChannelCounters& c = pool.channel_counters(i);
    t.received += c.received.load(std::memory_order_relaxed);
    t.accepted += c.accepted.load(std::memory_order_relaxed);
    t.estimates += c.estimates.load(std::memory_order_relaxed);
    t.timeline_resets += c.timeline_resets.load(std::memory_order_relaxed);
    if (c.failed.load(std::memory_order_relaxed)) ++t.channels_failed;
    for (std::size_t r = 0; r < kRejectReasonCount; ++r) {
      t.rejected[r] += c.rejected[r].load(std::memory_order_relaxed);
    }
  }
  t.rejected_channel_limit =
      pool.ingest_counters().rejected_channel_limit.load(std::memory_order_relaxed);
  t.rejected_invalid_channel_id =
      pool.ingest_counters().rejected_invalid_channel_id.load(std::memory_order_relaxed);
  t.rejected_sensor_quota =
      pool.ingest_counters().rejected_sensor_quota.load(std::memory_order_relaxed);
  // Freed slots read zero (their counters were folded in here when freed).
  const RetiredCounters& gone = pool.retired_counters();
  t.received += gone.received.load(std::memory_order_relaxed);
  t.accepted += gone.accepted.load(std::memory_order_relaxed);
  t.estimates += gone.estimates.load(std::memory_order_relaxed);
  t.timeline_resets += gone.timeline_resets.load(std::memory_order_relaxed);
  for (std::size_t r = 0; r < kRejectReasonCount; ++r) {
    t.rejected[r] += gone.rejected[r].load(std::memory_order_relaxed);
  }
  t.channels_live = pool.registry().live();
  t.channels_expired = pool.ingest_counters().channels_expired.load(std::memory_order_relaxed);
  for (std::uint64_t r : t.rejected) t.rejected_all += r;
  // Refused before any channel state: received and rejected both (the identity counts every
  // sample the instance was given, docs/service.md "Input validation and accounting").
  const std::uint64_t before_state = t.rejected_channel_limit + t.rejected_invalid_channel_id +
                                     t.rejected_sensor_quota + t.rejected_sensor_not_permitted;
  t.received += before_state;
  t.rejected_all += before_state;
  return t;
}

std::string AccountingSummary(const PoolTotals& t) {
  return fmt::format("received {} accepted {} rejected {}", t.received, t.accepted, t.rejected_all);
}

}  // namespace goniobias::service
