// The window checkpoint of `serve` (checkpoint.dir, docs/service.md "Restarts"): read once before
// the pool starts, written on its interval by the main thread and once after the drain. Failures
// are logged (once per kind until a write succeeds again) and never stop the service: the
// checkpoint only shortens a restart. /readyz reports a checkpoint that is failing (failure()).
// The directory is created at start (a service that cannot create it does not start) and again
// before each write (one removed under the running service comes back).
//
// Threads: the main thread calls Restore and MaybeWrite; failure() is for any thread.
#pragma once

#include <cstdint>
#include <future>
#include <mutex>
#include <string>

#include "config/service_config.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

class WindowCheckpoint {
 public:
  // Creates c.dir (and its parents) when it does not exist. Throws std::runtime_error naming
  // checkpoint.dir when it cannot be created or written in: the service refuses to start.
  explicit WindowCheckpoint(const CheckpointConfig& c);
  WindowCheckpoint(const WindowCheckpoint&) = delete;
  WindowCheckpoint& operator=(const WindowCheckpoint&) = delete;
  bool enabled() const { return !path_.empty(); }
  const std::string& path() const { return path_; }

  // Before pool.Start(). A file that does not read whole is moved aside (kept for a post-mortem)
  // and the service starts with empty windows.
  void Restore(WorkerPool& pool);

  // Main thread, on the interval (final: after the drain, whatever the interval). The workers
  // copy their windows (Snapshot: tens of ms for 10,000 channels); the file is encoded and
  // written on a thread of its own (seconds for 100 MB with its fsync), so that status
  // publishing does not wait. An interval that comes while the previous write still runs is
  // skipped (logged at debug). The final write waits for any write in flight, then writes.
  void MaybeWrite(WorkerPool& pool, std::int64_t now_ms, bool final_write);

  // Why the last write failed; "" while the last finished write succeeded (or none finished yet).
  std::string failure() const;

 private:
  struct Outcome {
    std::string error;
    std::size_t channels;
    std::int64_t snapshot_ms, total_ms;
  };
  void Finished(const Outcome& o, bool final_write);
  void Failed(const std::string& what);
  void SetFailure(const std::string& what);

  std::string dir_, path_;
  std::int64_t interval_ms_;
  std::int64_t next_ms_;
  std::string last_error_;        // the main thread's copy (log once per kind)
  std::future<Outcome> writing_;  // the write in flight, if any
  mutable std::mutex failure_mutex_;
  std::string failure_;  // guarded: read by the HTTP thread
};

}  // namespace goniobias::service
