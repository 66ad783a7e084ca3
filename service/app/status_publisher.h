// ChannelStatus and ServiceStatus of `serve`, built from the pool's counters and published
// through the EstimatePublisher. A channel's status is published when its counters or its
// staleness changed since the last publication (or for all channels when forced), so that a
// quiet service does not repeat itself.
//
// Staleness is judged on the steady clock, so that a step of the host's wall clock neither marks
// every channel stale nor hides one that went silent (docs/service.md "Clock steps"): each look
// (PublishChannels) notes, per slot, when the channel's `received` last moved, placing the
// receipt between the previous look and this one by its wall age (last_receive_wall_ns against
// the wall clock now). Without a wall step in between the age is exact, so a channel goes stale
// at the first look more than stale_after_ms after its last sample (within one status period, as
// the cadence allows). A step between a channel's last sample and the next look can move its
// flag by less than the time between two looks; a step at any other time moves nothing. The
// ingest path does no work for this: its counters are read as they were.
//
// Threads: one caller at a time (the main thread); reads the pool's counters with relaxed loads.
// Allocates (records, strings): status cadence only.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "app/pool_totals.h"
#include "common/clock.h"
#include "dds/estimate_publisher.h"
#include "dds/sample_ingest.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

// The sample accounting and channel counts of a ServiceStatus, from `t`.
void SetServiceTotals(const PoolTotals& t, ServiceStatusRecord* r);

class StatusPublisher {
 public:
  // stale_after_ms: a channel with nothing received for longer (steady clock) is published as
  // stale. Both clocks are the pool's (WorkerPool::clock(): the host's unless a test injected
  // one): the steady one for staleness, the wall one for published_t_ns. `pool`, `publisher` and
  // `ingest` (when given: its refusals before the pool, secure profile) must outlive this object.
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
  // When a slot's channel last received, as the looks saw it (valid = this generation was seen).
  struct Activity {
    bool valid = false;
    std::uint32_t generation = 0;
    std::uint64_t received = 0;          // `received` at the last look
    std::int64_t receipt_steady_ns = 0;  // the latest receipt, placed by its wall age
  };
  const SampleIngest* ingest_;
  const std::string service_name_;
  const std::int64_t stale_ns_;
  const WorkerPool& pool_;
  const Clock& clock_;  // the pool's
  EstimatePublisher& publisher_;
  std::vector<Snapshot> last_;      // per channel index, sized for max_channels
  std::vector<Activity> activity_;  // per channel index, sized for max_channels
  // Steady time of the previous look (of the construction before the first): a receipt the
  // current look sees for the first time is placed no earlier.
  std::int64_t last_look_steady_ns_;
  // Expired channels whose last estimate and status are still in the writers, oldest first.
  // Beyond retain_expired_ the oldest is unregistered (EstimatePublisher::Forget): the writers
  // hold 2 x max_channels + 256 instances, max_channels of them for the live channels.
  std::deque<std::string> expired_;
  std::size_t retain_expired_;
  void Expired(Snapshot& s);
  // Whether the channel of slot `a` (its generation, `received` and last_receive_wall_ns now) is
  // stale at this look; updates `a`.
  bool Stale(Activity& a, std::uint32_t generation, std::uint64_t received,
             std::int64_t receive_wall_ns, std::int64_t wall_now_ns, std::int64_t steady_now_ns,
             std::int64_t since_last_look_ns) const;
};

}  // namespace goniobias::service
