// Stale Fast DDS shared-memory files in /dev/shm: what a process killed with -9 leaves behind.
// Fast DDS's SHM transport keeps, per participant, a data segment `fastrtps_<16 chars>` and per
// listening port `fastrtps_port<N>` (+ `sem.fastrtps_port<N>_mutex`), each with a lock file
// (`_el`: held exclusively by the owner; `_sl`: held shared by every listener of a multicast
// port). The owner holds its flock(2) while alive and the kernel drops it when the process dies,
// so a lock file that can be locked exclusively belongs to no live process. A restarted service
// that finds its port's files from a dead predecessor waits for Fast DDS's zombie detection
// before data flows (seconds, docs/fastdds.md); removing them first, as `fastdds shm clean`
// does, avoids that. This does the same, in process, before the participant is created.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace goniobias::service {

struct ShmCleanup {
  int segments_removed = 0;         // dead participants' data segments
  int ports_removed = 0;            // dead listeners' ports
  int in_use = 0;                   // lock files a live process holds (left alone)
  int too_recent = 0;               // unlocked but younger than the minimum age (left alone)
  std::vector<std::string> errors;  // "file: what failed" (e.g. another user's file)
};

// Removes the files of every segment and port in `dir` whose lock no live process holds. A lock
// file younger than `min_age_ms` is left alone even when unlocked: a process that is creating it
// right now has not taken its lock yet. Never throws.
ShmCleanup CleanStaleShm(const std::string& dir = "/dev/shm", std::int64_t min_age_ms = 1000);

}  // namespace goniobias::service
