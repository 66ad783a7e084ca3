// Cost of the paper's method: one triple solve (cubic + roots in bound), its delta-method sigma,
// and the window estimator over 200 samples. Run in Release:
//   cmake -S . -B build-rel -G Ninja -DCMAKE_BUILD_TYPE=Release && cmake --build build-rel
//   build-rel/bench/triple_benchmark
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "goniobias/core/cubic.h"
#include "goniobias/core/synthetic.h"
#include "goniobias/core/triple.h"
#include "goniobias/core/window.h"

namespace goniobias::core {
namespace {

std::vector<Sample> Track(int n) {
  TrackSpec spec;
  spec.n_samples = n;
  spec.s_beta_rad = 0.3 * kDegToRad;
  std::mt19937_64 rng(1);
  return MakeTrack(spec, rng);
}

void BM_SolveRealCubic(benchmark::State& state) {
  double a = 1e-3, b = -0.7, c = 1.3, d = -0.01;
  for (auto _ : state) {
    benchmark::DoNotOptimize(a);
    benchmark::DoNotOptimize(SolveRealCubic(a, b, c, d));
  }
}
BENCHMARK(BM_SolveRealCubic);

void BM_SolveTriple(benchmark::State& state) {
  const std::vector<Sample> s = Track(201);
  std::size_t r = 0;
  for (auto _ : state) {
    const std::size_t i = r++ % 67;
    benchmark::DoNotOptimize(SolveTriple(s[i], s[i + 67], s[i + 134]));
  }
}
BENCHMARK(BM_SolveTriple);

void BM_TripleSigma(benchmark::State& state) {
  const std::vector<Sample> s = Track(201);
  for (auto _ : state) {
    benchmark::DoNotOptimize(TripleSigma(s[0], s[100], s[200], 0.3 * kDegToRad));
  }
}
BENCHMARK(BM_TripleSigma);

void BM_EstimateByTriples(benchmark::State& state) {
  const std::vector<Sample> s = Track(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(EstimateByTriples(s));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_EstimateByTriples)->Arg(200)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace goniobias::core

BENCHMARK_MAIN();
