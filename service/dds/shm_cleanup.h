// Stale Fast DDS shared-memory files in /dev/shm: what a process killed with -9 leaves behind.
// Fast DDS's SHM transport keeps, per participant, a data segment `fastrtps_<16 chars>` and per
// listening port `fastrtps_port<N>` (+ `sem.fastrtps_port<N>_mutex`), each with a lock file
// (`_el`: held exclusively by the owner; `_sl`: held shared by every listener of a multicast
// port). The owner holds its flock(2) while alive and the kernel drops it when the process dies,
// so a lock file that can be locked exclusively belongs to no live process. A restarted service
// that finds its port's files from a dead predecessor waits for Fast DDS's zombie detection
// before data flows (seconds, docs/fastdds.md); removing them first, as `fastdds shm clean`
// does, avoids that. This does the same, in process, before the participant is created. Removing
// them is not enough on its own: a publisher that outlived the dead service still maps the removed
// port files, and a participant that takes the same ports again (Fast DDS's automatic participant
// id picks the lowest free one: the dead one's) gets nothing until the publisher's port health
// check gives up on them (1.1-1.6 s measured). ParticipantIdAvoiding picks an id whose ports are
// new to every peer (0.3-0.6 s).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace goniobias::service {

struct ShmCleanup {
  int segments_removed = 0;         // dead participants' data segments
  int ports_removed = 0;            // dead listeners' ports
  int in_use = 0;                   // segments and ports a live process holds (left alone)
  int too_recent = 0;               // unlocked but younger than the minimum age (left alone)
  int multicast_kept = 0;           // multicast (discovery) ports: never removed here
  std::vector<std::string> errors;  // "file: what failed" (e.g. another user's file)
  std::vector<int> removed_ports;   // the port numbers of ports_removed, ascending
  std::vector<int> live_ports;      // port numbers whose lock a live process holds, ascending
};

// The participant id to ask Fast DDS for on `domain_id` so that the participant's unicast ports
// (metatraffic 7410 + 250 d + 2 p, user 7411 + 250 d + 2 p: the RTPS port mapping's defaults) are
// none of `avoid` (a dead predecessor's, still mapped by its peers) and none of `live`: the lowest
// such p < 120. -1 (Fast DDS chooses) when no port of `avoid` belongs to this domain's unicast
// ports, or no id is left.
int ParticipantIdAvoiding(int domain_id, const std::vector<int>& avoid,
                          const std::vector<int>& live);

// Removes the files of every segment and port in `dir` whose lock no live process holds. A lock
// file younger than `min_age_ms` is left alone even when unlocked: a process that is creating it
// right now has not taken its lock yet. Never throws.
ShmCleanup CleanStaleShm(const std::string& dir = "/dev/shm", std::int64_t min_age_ms = 1000);

}  // namespace goniobias::service
