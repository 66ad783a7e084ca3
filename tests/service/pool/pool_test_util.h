// Helpers shared by the pool tests: a planar trajectory generator (docs/method.md §1.3, eq. 5) with
// known S_beta, and a thread-safe sink that records estimates. No DDS.
#pragma once

#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include "pool/worker_pool.h"

namespace goniobias::service::testing {

struct PlanarChannel {
  double s_beta_rad, inclination_rad, node_rad, alpha0_rad;
  double sigma_rad = 10.0 * core::kArcsecToRad;

  InputSample At(std::uint64_t i, std::mt19937_64& rng) const {
    std::normal_distribution<double> n(0.0, 1.0);
    const double alpha = alpha0_rad + 0.01 * static_cast<double>(i);  // 0.57 deg per sample
    const double beta = std::atan(std::tan(inclination_rad) * std::sin(alpha + node_rad));
    InputSample s;
    s.seq = i + 1;
    s.sample.t_ns = 1'000'000'000LL + static_cast<std::int64_t>(i) * 50'000'000LL;
    s.sample.beta_rad = beta + s_beta_rad + sigma_rad * n(rng);
    s.sample.alpha_rad = alpha + 0.3 * core::kDegToRad + sigma_rad * n(rng);
    s.sample.sigma_beta_rad = sigma_rad;
    s.sample.sigma_alpha_rad = sigma_rad;
    return s;
  }
};

inline PlanarChannel MakeChannel(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PlanarChannel c;
  c.s_beta_rad = 0.3 * core::kDegToRad * u(rng);
  c.inclination_rad = (45.0 + 20.0 * u(rng)) * core::kDegToRad;
  c.node_rad = 180.0 * core::kDegToRad * u(rng);
  c.alpha0_rad = -c.node_rad - 0.5 + 0.2 * u(rng);
  return c;
}

class RecordingSink : public ForwardingSink {
 public:
  struct Entry {
    core::BiasEstimate last;
    std::uint64_t count = 0;
    std::uint64_t last_seq = 0;
    bool seq_monotonic = true;
    bool final_seen = false;
    std::uint32_t worker = 0;
    bool worker_stable = true;
  };
  void OnEstimate(std::string_view id, std::uint32_t worker, const core::BiasEstimate& e,
                  std::uint64_t seq, bool final_estimate) noexcept override {
    std::lock_guard<std::mutex> lock(m_);  // test only
    Entry& x = by_channel_[std::string(id)];
    if (x.count > 0 && x.worker != worker) x.worker_stable = false;
    if (seq <= x.last_seq) x.seq_monotonic = false;
    x.worker = worker;
    x.last = e;
    x.last.reason = {};
    x.last_seq = seq;
    x.final_seen = x.final_seen || final_estimate;
    ++x.count;
  }
  std::map<std::string, Entry> snapshot() {
    std::lock_guard<std::mutex> lock(m_);
    return by_channel_;
  }

 private:
  std::mutex m_;
  std::map<std::string, Entry> by_channel_;
};

// Polls a condition with a generous deadline (never a fixed sleep).
template <typename F>
bool WaitFor(F&& cond, std::chrono::milliseconds deadline = std::chrono::seconds(30)) {
  const auto end = std::chrono::steady_clock::now() + deadline;
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return cond();
}

inline std::uint64_t Processed(const WorkerPool& pool) {
  std::uint64_t n = 0;
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    n += pool.worker_counters(w).processed.load(std::memory_order_relaxed);
  }
  return n;
}

}  // namespace goniobias::service::testing
