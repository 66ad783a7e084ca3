// Service-wide totals summed over the pool's counters: for /metrics, ServiceStatus and the
// shutdown log line. Any thread (relaxed loads: eventually-consistent totals).
#pragma once

#include <cstdint>
#include <string>

#include "pool/counters.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

// The one place the service's accounting is summed: /metrics, ServiceStatus and the stop log line
// render these fields and nothing else, so that received = accepted + rejected_all holds on each
// of them (once nothing is in flight: a sample queued to a worker is received, not yet decided).
struct PoolTotals {
  // Every sample this instance took in: those of channels that held a slot (live or freed since)
  // and those refused before any channel state (the rejected_* fields below). Not other shards'.
  std::uint64_t received = 0;
  std::uint64_t accepted = 0, estimates = 0, timeline_resets = 0;
  std::uint32_t channels_failed = 0;
  std::uint64_t rejected[kRejectReasonCount] = {};
  std::uint64_t rejected_channel_limit = 0, rejected_invalid_channel_id = 0;
  std::uint64_t rejected_sensor_quota = 0;
  // Refused by the DDS ingest before the pool (secure profile: SampleIngest's count).
  std::uint64_t rejected_sensor_not_permitted = 0;
  std::uint64_t rejected_all = 0;  // every reason above, including the service-wide ones
  // Live channels (slots held now) and channels whose slot was freed after their expiry; the
  // sums above include the freed channels' counters (RetiredCounters).
  std::uint32_t channels_live = 0;
  std::uint64_t channels_expired = 0;
};

// rejected_sensor_not_permitted: SampleIngest::Counters::samples_sensor_not_permitted (0 when
// there is no DDS ingest).
PoolTotals SumPoolCounters(const WorkerPool& pool, std::uint64_t rejected_sensor_not_permitted);

// "received N accepted N rejected N": the stop log line's accounting.
std::string AccountingSummary(const PoolTotals& t);

}  // namespace goniobias::service
