// A clock a test moves by hand (common/clock.h): steady time only moves when the test advances
// it, and the wall clock can be stepped on its own, as a host's clock is stepped by an operator or
// NTP. Read by the pool's threads while the test writes it: atomics, so TSan sees no race.
#pragma once

#include <atomic>
#include <cstdint>

#include "common/clock.h"

namespace goniobias::service::testing {

class TestClock final : public Clock {
 public:
  // Steady time starts at an arbitrary non-zero value, as the host's does.
  explicit TestClock(std::int64_t wall_ns, std::int64_t steady_ns = 5'000'000'000)
      : wall_ns_(wall_ns), steady_ns_(steady_ns) {}
  std::int64_t WallNs() const override { return wall_ns_.load(std::memory_order_relaxed); }
  std::int64_t SteadyNs() const override { return steady_ns_.load(std::memory_order_relaxed); }
  // Time passes: both clocks move on.
  void Advance(std::int64_t ns) {
    steady_ns_.fetch_add(ns, std::memory_order_relaxed);
    wall_ns_.fetch_add(ns, std::memory_order_relaxed);
  }
  // The wall clock is stepped: steady time does not move.
  void StepWall(std::int64_t ns) { wall_ns_.fetch_add(ns, std::memory_order_relaxed); }

 private:
  std::atomic<std::int64_t> wall_ns_;
  std::atomic<std::int64_t> steady_ns_;
};

}  // namespace goniobias::service::testing
