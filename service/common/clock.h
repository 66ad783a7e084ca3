// The two clocks goniobias reads, as integer counts since their epochs. Wall time stamps what
// leaves the process (published_t_ns, last_receive_t_ns, a sample's t_ns in the simulator);
// steady time measures durations and deadlines (never affected by clock steps).
// Header-only, no dependencies: used by the pool, the DDS adapter, the subcommands and the
// benchmarks alike. Thread-safe, never allocates.
#pragma once

#include <chrono>
#include <cstdint>

namespace goniobias::service {

// Nanoseconds since the Unix epoch (UTC), system_clock.
inline std::int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Nanoseconds of steady_clock (arbitrary epoch): for durations only.
inline std::int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Milliseconds of steady_clock (arbitrary epoch): for durations and deadlines only.
inline std::int64_t SteadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace goniobias::service
