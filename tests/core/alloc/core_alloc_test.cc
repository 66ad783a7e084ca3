// Proof that the streaming estimator's per-sample path and the warm fit allocate nothing. This
// executable (only) replaces the global operator new with a counting one, so the count covers
// every allocation of the program; no other test shares the binary.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>

#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic.h"

// GCC flags free() on memory from our own operator new as "mismatched": it is not (both are
// malloc/free underneath), and this file is where that pairing is defined.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// Counts heap allocations of the whole test program (replaceable global operator new), so a test
// can assert that a code path allocates nothing.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace goniobias::core {
namespace {

TEST(ChannelFit, FitAndDriftModelDoNotAllocateWithAWarmWorkspace) {
  TrackSpec spec;
  spec.n_samples = 200;
  std::mt19937_64 rng(3);
  const auto samples = MakeTrack(spec, rng);
  FitWorkspace ws;
  const Eigen::Vector3d n0 = PlaneNormalFromAngles(spec.inclination_rad, spec.node_rad);
  ASSERT_TRUE(FitPlane(samples, 0.0, n0, FitOptions{}, ws).ok());  // warms ws
  const long before = g_allocations.load();
  auto fit = FitPlane(samples, 1e-4, n0, FitOptions{}, ws);
  ASSERT_TRUE(fit.ok());
  auto drift = FitDriftingPlane(samples, *fit, FitOptions{}, ws, DriftFitMode::kIterate);
  ASSERT_TRUE(drift.ok());
  const double crlb = CrlbSigmaSBetaRad(samples, fit->s_beta_rad, fit->normal);
  EXPECT_GT(crlb, 0.0);
  EXPECT_EQ(g_allocations.load() - before, 0);
  // The whole pipeline: only the triple stage allocates (its O(N) candidate vectors).
  (void)EstimateBias(samples);  // warms the thread-local workspace
  const long pipeline_before = g_allocations.load();
  const BiasEstimate e = EstimateBias(samples);
  const long pipeline = g_allocations.load() - pipeline_before;
  std::printf("[ ALLOC    ] EstimateBias, 200 samples, warm: %ld heap allocations\n", pipeline);
  EXPECT_TRUE(HasEstimate(e.status));
  EXPECT_LE(pipeline, 6);
}

TEST(ChannelFit, AddNeverAllocates) {
  ChannelConfig cfg;
  cfg.window_samples = 64;
  cfg.window_ns = 30'000'000'000LL;
  ChannelEstimator sut(cfg);
  TrackSpec spec;
  spec.n_samples = 500;
  std::mt19937_64 rng(3);
  const auto samples = MakeTrack(spec, rng);
  const long before = g_allocations.load();
  for (const Sample& s : samples) (void)sut.Add(s);
  EXPECT_EQ(g_allocations.load() - before, 0);
}

}  // namespace
}  // namespace goniobias::core
