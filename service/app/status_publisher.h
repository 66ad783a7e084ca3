// ChannelStatus and ServiceStatus of `serve`, built from the pool's counters and published
// through the EstimatePublisher. A channel's status is published when its counters or its
// staleness changed since the last publication (or for all channels when forced), so that a
// quiet service does not repeat itself.
//
// Threads: one caller at a time (the main thread); reads the pool's counters with relaxed loads.
// Allocates (records, strings): status cadence only.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "app/pool_totals.h"
#include "dds/estimate_publisher.h"
#include "dds/sample_ingest.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

// The sample accounting and channel counts of a ServiceStatus, from `t`.
void SetServiceTotals(const PoolTotals& t, ServiceStatusRecord* r);

class StatusPublisher {
 public:
  // stale_after_ms: a channel with nothing received for longer is published as stale. `pool`,
  // `publisher` and `ingest` (when given: its refusals before the pool, secure profile) must
  // outlive this object.
  StatusPublisher(std::string service_name, std::int64_t stale_after_ms, const WorkerPool& pool,
                  EstimatePublisher& publisher, const SampleIngest* ingest = nullptr);

  void Publish(bool force, bool shutting_down) {
    PublishChannels(force);
    PublishService(shutting_down);
  }
  void PublishChannels(bool force);
  void PublishService(bool shutting_down);

 private:
  // What the last published status of a channel said (valid = published at least once).
  struct Snapshot {
    bool valid = false;
    std::uint32_t generation = 0;  // the slot's channel the snapshot is of
    std::string channel_id;
    std::uint64_t received = 0, rejected = 0, estimates = 0, timeline_resets = 0;
    bool stale = false, failed = false;
  };
  const SampleIngest* ingest_;
  const std::string service_name_;
  const std::int64_t stale_ns_;
  const WorkerPool& pool_;
  EstimatePublisher& publisher_;
  std::vector<Snapshot> last_;  // per channel index, sized for max_channels
  // Expired channels whose last estimate and status are still in the writers, oldest first.
  // Beyond retain_expired_ the oldest is unregistered (EstimatePublisher::Forget): the writers
  // hold 2 x max_channels + 256 instances, max_channels of them for the live channels.
  std::deque<std::string> expired_;
  std::size_t retain_expired_;
  void Expired(Snapshot& s);
};

}  // namespace goniobias::service
