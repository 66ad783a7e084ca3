// /readyz of `serve`: ready while the service can do its job, else the first reason found.
// Called on the HTTP thread; reads the pool's counters with relaxed loads.
#pragma once

#include <cstdint>

#include "app/http_endpoint.h"
#include "app/store_sink.h"
#include "app/window_checkpoint.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct ReadinessInputs {
  bool shutting_down = false;
  std::int64_t up_ms = 0;  // since the endpoint started
  // A remote participant (a discovery server, a consumer) or a matched sample publisher.
  bool dds_peer = false;
  const WindowCheckpoint* checkpoint = nullptr;  // null: checkpoints off
  const StoringSink* store = nullptr;            // null: no store
};

// Not ready when the service is shutting down, a worker has stopped (an exception at its thread
// entry: its channels are no longer estimated), a worker's queue is 90 % full (samples are about
// to be refused), no DDS peer has been discovered (liveness, /healthz, stays 200 then:
// restarting the process would not help), the last window checkpoint write failed, or the last
// store write failed ("store degraded"; both until a write succeeds again).
HttpEndpoint::Readiness ServeReadiness(const WorkerPool& pool, const ReadinessInputs& in);

}  // namespace goniobias::service
