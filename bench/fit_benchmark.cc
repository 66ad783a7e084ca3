// Cost of the likelihood fit (target: <= 20 us for a 200-sample window), the CRLB,
// the drifting-plane fit, the whole EstimateBias pipeline, and the streaming per-channel costs
// (ChannelEstimator::Add, ::Estimate). Run in Release:
//   cmake -S . -B build-fit-rel -G Ninja -DGONIOBIAS_BUILD_SERVICE=OFF -DCMAKE_BUILD_TYPE=Release
//   cmake --build build-fit-rel -j2 && build-fit-rel/bench/fit_benchmark
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic.h"
#include "goniobias/core/synthetic_nonplanar.h"
#include "goniobias/core/window.h"

namespace goniobias::core {
namespace {

std::vector<Sample> Track(int n, unsigned seed = 1) {
  TrackSpec spec;
  spec.n_samples = n;
  spec.s_beta_rad = 0.3 * kDegToRad;
  spec.s_alpha_rad = 1.0 * kDegToRad;
  std::mt19937_64 rng(seed);
  return MakeTrack(spec, rng);
}

// The fit alone, started where the pipeline starts it (triple estimate, algebraic plane).
void BM_FitPlane(benchmark::State& state) {
  const std::vector<Sample> s = Track(static_cast<int>(state.range(0)));
  const double s0 = EstimateByTriples(s)->s_beta_rad;
  const Eigen::Vector3d n0 = AlgebraicPlaneNormal(s, s0);
  FitWorkspace ws;
  int iterations = 0;
  for (auto _ : state) {
    auto fit = FitPlane(s, s0, n0, FitOptions{}, ws);
    iterations = fit->iterations;
    benchmark::DoNotOptimize(fit);
  }
  state.counters["lm_iterations"] = iterations;
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_FitPlane)->Arg(200)->Arg(500)->Unit(benchmark::kMicrosecond);

// Fit including its start: the algebraic plane normal (one pass, 3x3 eigenproblem).
void BM_FitPlaneWithStart(benchmark::State& state) {
  const std::vector<Sample> s = Track(200);
  const double s0 = EstimateByTriples(s)->s_beta_rad;
  FitWorkspace ws;
  for (auto _ : state) {
    auto fit = FitPlane(s, s0, AlgebraicPlaneNormal(s, s0), FitOptions{}, ws);
    benchmark::DoNotOptimize(fit);
  }
}
BENCHMARK(BM_FitPlaneWithStart)->Unit(benchmark::kMicrosecond);

// Drift model: arg 0 = one step (score test, what EstimateBias runs on every window), 1 = the
// iterated fit (run when a test rejects; capped, creeps in the flat confounded valley).
void BM_FitDriftingPlane(benchmark::State& state) {
  const std::vector<Sample> s = Track(200);
  const double s0 = EstimateByTriples(s)->s_beta_rad;
  FitWorkspace ws;
  const PlaneFit planar = *FitPlane(s, s0, AlgebraicPlaneNormal(s, s0), FitOptions{}, ws);
  const DriftFitMode mode = state.range(0) == 0 ? DriftFitMode::kOneStep : DriftFitMode::kIterate;
  for (auto _ : state)
    benchmark::DoNotOptimize(FitDriftingPlane(s, planar, FitOptions{}, ws, mode));
}
BENCHMARK(BM_FitDriftingPlane)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_CrlbPassGeometry(benchmark::State& state) {
  PassGeometry g;
  g.n_samples = static_cast<int>(state.range(0));
  g.node_rad = 0.3;
  for (auto _ : state) {
    benchmark::DoNotOptimize(g.arc_rad);
    benchmark::DoNotOptimize(CrlbSigmaSBetaRad(g));
  }
}
BENCHMARK(BM_CrlbPassGeometry)->Arg(200)->Unit(benchmark::kMicrosecond);

// The same with `vzeroupper` before each call. In this benchmark process the upper YMM state is
// dirty (origin not found), and the SSE2 code of core interleaved with libm's VEX-encoded sincos
// then pays a transition penalty: ~100 us instead of ~8-10 us (a standalone loop measures 10 us
// without this). Kept to document the effect; see docs/accuracy.md.
void BM_CrlbPassGeometryVzu(benchmark::State& state) {
  PassGeometry g;
  g.n_samples = static_cast<int>(state.range(0));
  for (auto _ : state) {
    asm volatile("vzeroupper");
    benchmark::DoNotOptimize(CrlbSigmaSBetaRad(g));
  }
}
BENCHMARK(BM_CrlbPassGeometryVzu)->Arg(200)->Unit(benchmark::kMicrosecond);

// The pipeline: triples + fit + drift model + tests + observability.
void BM_EstimateBias(benchmark::State& state) {
  const std::vector<Sample> s = Track(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(EstimateBias(s));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_EstimateBias)->Arg(200)->Arg(500)->Unit(benchmark::kMicrosecond);

// Worst case of the pipeline: a window with a manoeuvre (0.3 deg at mid-window): rejection,
// iterated drift fit, change-point search with its relocation passes, the segment's own pipeline.
void BM_EstimateBiasManoeuvre(benchmark::State& state) {
  NonPlanarSpec spec;
  spec.base.n_samples = 200;
  spec.base.s_beta_rad = 0.3 * kDegToRad;
  spec.manoeuvre_fraction = 0.5;
  spec.manoeuvre_turn_rad = 0.3 * kDegToRad;
  std::mt19937_64 rng(1);
  const std::vector<Sample> s = MakeNonPlanarTrack(spec, rng);
  EstimateStatus status = EstimateStatus::kOk;
  for (auto _ : state) {
    const BiasEstimate e = EstimateBias(s);
    status = e.status;
    benchmark::DoNotOptimize(e);
  }
  state.counters["segmented"] = status == EstimateStatus::kSegmented ? 1 : 0;
}
BENCHMARK(BM_EstimateBiasManoeuvre)->Unit(benchmark::kMicrosecond);

void BM_EstimateBiasTriplesOnly(benchmark::State& state) {
  const std::vector<Sample> s = Track(200);
  EstimatorOptions o;
  o.use_fit = false;
  for (auto _ : state) benchmark::DoNotOptimize(EstimateBias(s, o));
}
BENCHMARK(BM_EstimateBiasTriplesOnly)->Unit(benchmark::kMicrosecond);

// Streaming: cost of one Add on a full 256-sample ring (by count and by time).
void BM_ChannelAdd(benchmark::State& state) {
  ChannelConfig cfg;
  cfg.window_samples = 256;
  cfg.window_ns = state.range(0) != 0 ? 200'000'000'000LL : 0;
  ChannelEstimator sut(cfg);
  const std::vector<Sample> s = Track(1000);
  std::int64_t t = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    Sample x = s[i];
    x.t_ns = t;
    t += 1'000'000'000;
    i = (i + 1) % s.size();
    benchmark::DoNotOptimize(sut.Add(x));
  }
}
BENCHMARK(BM_ChannelAdd)->Arg(0)->Arg(1);

// Streaming: one re-estimation of a full 256-sample window (copy out of the ring + pipeline).
void BM_ChannelEstimate(benchmark::State& state) {
  ChannelConfig cfg;
  cfg.window_samples = 256;
  ChannelEstimator sut(cfg);
  for (const Sample& x : Track(256)) (void)sut.Add(x);
  std::vector<Sample> scratch;
  scratch.reserve(256);
  for (auto _ : state) benchmark::DoNotOptimize(sut.Estimate(scratch));
}
BENCHMARK(BM_ChannelEstimate)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace goniobias::core

BENCHMARK_MAIN();
