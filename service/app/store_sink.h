// The sensor store in `serve` (docs/sensors.md "Store"): an EstimateSink in front of the DDS one
// that records every finished pass and the sensor estimate it led to, then forwards both.
//
// Where the write happens, and why: on the worker that owns the sensor, synchronously, in one
// transaction per pass (pass row + sensor row), BEFORE the sensor estimate is published. So every
// sensor estimate a reader saw is in the store when a kill -9 comes, and the restart republishes
// exactly it. The ingest thread never waits for the store: samples keep queueing while a worker
// commits (tens of microseconds per pass in WAL mode, docs/performance.md), and a pass is rare
// next to samples (one per channel every few minutes). A failed write is counted (the estimate is
// still published): the store must not stop the service. It is logged once per condition (disk
// full, read-only, ...: SensorStore::condition()), not once per write, and /readyz says "store
// degraded" (failure()) until a write succeeds again, which is logged once too; the store itself
// retries at every pass (docs/service.md "Full or read-only disk").
//
// Threads: OnPass/OnSensor for one worker are sequential (the worker's thread), so the pass that
// OnSensor records is the one its worker's last OnPass stashed: no lock of our own.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "dds/estimate_publisher.h"
#include "pool/worker_pool.h"
#include "store/sensor_store.h"

namespace goniobias::service {

class StoringSink final : public ForwardingSink {
 public:
  // `next` and `store` must outlive every call (declare the pool after them).
  // A store that is degraded already (loaded read-only: the disk refused at start, which
  // RestoreFromStore logged) is reported by failure() from the start, and its condition is not
  // logged again at the first refused write.
  StoringSink(EstimateSink* next, SensorStore* store, std::uint32_t workers);

  // Estimates, corrected samples and pass samples: nothing to store, passed on (ForwardingSink).
  void OnPass(std::string_view channel_id, std::string_view sensor_id, std::uint32_t worker,
              const core::PassEstimate& pass) noexcept override;
  void OnSensor(std::string_view sensor_id, std::uint32_t worker, const core::SensorEstimate& e,
                std::uint64_t sensor_seq) noexcept override;

  std::uint64_t writes() const { return writes_.load(std::memory_order_relaxed); }
  std::uint64_t write_failures() const { return failures_.load(std::memory_order_relaxed); }
  // "" while the last write succeeded (or none was tried); else the store's condition and error.
  // Any thread (the HTTP thread's /readyz).
  std::string failure() const;

 private:
  struct Pending {
    bool has = false;
    std::string channel_id;
    core::PassEstimate pass;
  };
  SensorStore* const store_;
  std::vector<Pending> pending_;  // per worker
  std::atomic<std::uint64_t> writes_{0}, failures_{0};
  // Set with the first failure, cleared by the first write after: a write that succeeds while
  // it is clear takes no lock (relaxed: failure_ itself is read under the mutex).
  std::atomic<bool> degraded_{false};
  mutable std::mutex condition_mutex_;
  std::string condition_logged_;  // guarded: the condition the log last said
  std::string failure_;           // guarded
  // Guarded: write_failures() before the first refused write since the store last wrote.
  std::uint64_t failures_before_degraded_ = 0;
  std::uint64_t recreations_seen_ = 0;  // guarded
};

// At start, before the pool exists: logs what opening the store found (created, rebuilt from an
// unreadable file: path and what SQLite said, loaded), and fills options->restored_* so that each
// sensor's combiner starts from its stored passes replayed with the current sensors.* config.
void RestoreFromStore(const SensorStore::OpenReport& report, PassOptions* options);

// Publishes every stored sensor's latest estimate as it was published before the restart (same
// numbers, same estimate_seq; published_t_ns is now). Before ingest starts, so before any new
// sample. Returns how many were written.
std::size_t RepublishStoredSensors(const SensorStore::OpenReport& report,
                                   EstimatePublisher& publisher);

}  // namespace goniobias::service
