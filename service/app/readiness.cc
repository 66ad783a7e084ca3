// Readiness of `serve` (see readiness.h).
#include "app/readiness.h"

#include <string>

namespace goniobias::service {

HttpEndpoint::Readiness ServeReadiness(const WorkerPool& pool, const ReadinessInputs& in) {
  if (in.shutting_down) return {false, "shutting down"};
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    if (pool.worker_counters(w).errors.load(std::memory_order_relaxed) > 0) {
      return {false, "worker " + std::to_string(w) + " stopped (see the log and /metrics)"};
    }
    // Estimates are shed before samples (their cadence stretches), so a queue this full means
    // ingest itself no longer keeps up.
    if (const std::size_t depth = pool.queue_depth(w);
        depth * 10 >= pool.options().queue_capacity * 9) {
      return {false, "worker " + std::to_string(w) + " queue at least 90 % full (" +
                         std::to_string(depth) + " of " +
                         std::to_string(pool.options().queue_capacity) +
                         " messages): samples are about to be refused as queue_overflow"};
    }
  }
  if (!in.dds_peer) {
    return {false, "no DDS peer (no discovery server, publisher or consumer discovered) in " +
                       std::to_string(in.up_ms / 1000) + " s"};
  }
  // The windows would not survive a restart: the service estimates, but is not what it claims.
  if (in.checkpoint != nullptr) {
    if (const std::string why = in.checkpoint->failure(); !why.empty()) {
      return {false, "window checkpoint failing (" + why +
                         "): a restart would lose the windows since the last one written"};
    }
  }
  // Estimates are published, but a restart would not republish the sensors' latest ones.
  if (in.store != nullptr) {
    if (const std::string why = in.store->failure(); !why.empty()) {
      return {false, "store degraded (" + why +
                         "): passes and sensor estimates are published but not stored"};
    }
  }
  return {true, ""};
}

}  // namespace goniobias::service
