// The two clocks goniobias reads, as integer counts since their epochs. Wall time stamps what
// leaves the process (published_t_ns, last_receive_t_ns, a sample's t_ns in the simulator);
// steady time measures durations and deadlines (never affected by clock steps).
// Header-only, no dependencies: used by the pool, the DDS adapter, the subcommands and the
// benchmarks alike. Thread-safe, never allocates. A component whose behaviour under a clock step
// is tested reads its clocks through a Clock (below), so that a test can step the wall clock
// while the component runs (docs/service.md "Clock steps").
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

// The two clocks behind one interface, for components that take them injected (the worker pool:
// PoolOptions::clock). Implementations must be thread-safe: any thread may read them at any time.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t WallNs() const = 0;    // ns since the Unix epoch; may step
  virtual std::int64_t SteadyNs() const = 0;  // ns, arbitrary epoch; never goes back
};

// The host's clocks (WallNs(), SteadyNs() above). One instance for the whole program.
class SystemClock final : public Clock {
 public:
  std::int64_t WallNs() const override { return ::goniobias::service::WallNs(); }
  std::int64_t SteadyNs() const override { return ::goniobias::service::SteadyNs(); }
  static const SystemClock& Instance() {
    static const SystemClock clock;
    return clock;
  }
};

}  // namespace goniobias::service
