// Fuzzes the sample path of the service without DDS: arbitrary samples and channel ids into
// WorkerPool::Submit, then StopAndDrain, which runs the estimator on every channel's window.
// Invariants: no crash or sanitizer finding; every estimate whose status carries numbers has a
// finite S_beta and a finite, positive sigma (the service must never publish a NaN); every
// submitted sample is accounted for (accepted + rejected by reason + refused at the door).
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "pool/worker_pool.h"

namespace {

using goniobias::service::InputSample;
using goniobias::service::WorkerPool;

class CheckingSink final : public goniobias::service::ForwardingSink {
 public:
  void OnEstimate(std::string_view, std::uint32_t, const goniobias::core::BiasEstimate& e,
                  std::uint64_t, bool) noexcept override {
    if (goniobias::core::HasEstimate(e.status) &&
        !(std::isfinite(e.s_beta_rad) && std::isfinite(e.sigma_s_beta_rad) &&
          e.sigma_s_beta_rad > 0.0)) {
      std::abort();
    }
  }
};

// Reads a T from the input, or zeros when the input is exhausted.
template <typename T>
T Take(const std::uint8_t*& p, const std::uint8_t* end) {
  T v{};
  const std::size_t n = std::min<std::size_t>(sizeof(T), static_cast<std::size_t>(end - p));
  std::memcpy(&v, p, n);
  p += n;
  return v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  goniobias::service::PoolOptions options;
  options.workers = 1;
  options.queue_capacity = 4096;
  options.max_channels = 4;
  options.channel.window_samples = 48;
  options.channel.min_samples = 3;
  options.channel.recompute_every_samples = 16;
  options.estimate_period_ms = 0;
  CheckingSink sink;
  WorkerPool pool(options, &sink);
  pool.Start();
  // Channel ids of varied validity: empty, ordinary, at and over the id bound.
  static const std::string kIds[] = {
      "", "a", "sensor/obj", std::string(64, 'x'), std::string(65, 'y'), "b", "c", "d"};
  const std::uint8_t* p = data;
  const std::uint8_t* end = data + size;
  std::uint64_t submitted = 0;
  while (p < end && submitted < 2000) {
    const std::uint8_t id = Take<std::uint8_t>(p, end);
    InputSample s;
    s.seq = Take<std::uint64_t>(p, end);
    s.sample.t_ns = Take<std::int64_t>(p, end);
    s.sample.beta_rad = Take<double>(p, end);
    s.sample.alpha_rad = Take<double>(p, end);
    s.sample.sigma_beta_rad = Take<double>(p, end);
    s.sample.sigma_alpha_rad = Take<double>(p, end);
    (void)pool.Submit(kIds[id % 8], s, 0);
    ++submitted;
  }
  pool.StopAndDrain();
  // Accounting: what reached a channel is accepted or rejected by reason; the rest was refused at
  // the door (channel limit, invalid id).
  std::uint64_t received = 0;
  for (std::uint32_t i = 0; i < pool.registry().size(); ++i) {
    const auto& c = pool.channel_counters(i);
    const std::uint64_t r = c.received.load();
    if (r != c.accepted.load() + c.rejected_total()) std::abort();
    received += r;
  }
  const auto& door = pool.ingest_counters();
  if (received + door.rejected_channel_limit.load() + door.rejected_invalid_channel_id.load() !=
      submitted) {
    std::abort();
  }
  return 0;
}
