// Cost and memory of a pass estimate per channel (core/pass.h) at 50 Hz passes of 10 minutes
// (30,000 samples): PassTracker::Add per sample (binning), Close (manoeuvre scan + the estimate
// of the whole pass from at most max_pass_bins bins), and the sensor combiner per pass. Run in
// Release:
//   cmake -S . -B build-fit-rel -G Ninja -DGONIOBIAS_BUILD_SERVICE=OFF -DCMAKE_BUILD_TYPE=Release
//   cmake --build build-fit-rel --target pass_benchmark -j2 && build-fit-rel/bench/pass_benchmark
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/synthetic.h"

namespace goniobias::core {
namespace {

std::vector<Sample> Pass50Hz(double minutes, unsigned seed = 1) {
  TrackSpec spec;
  spec.n_samples = static_cast<int>(minutes * 60.0 * 50.0);
  spec.dt_ns = 20'000'000;
  spec.arc_rad = 60.0 * kDegToRad;
  spec.s_beta_rad = -75.0 * kArcsecToRad;
  spec.sigma_beta_rad = spec.sigma_alpha_rad = 4.0 * kArcsecToRad;
  std::mt19937_64 rng(seed);
  return MakeTrack(spec, rng);
}

// Per-sample cost of feeding a 10 min, 50 Hz pass (binning and the occasional pairwise merge).
void BM_PassAdd(benchmark::State& state) {
  const std::vector<Sample> s = Pass50Hz(10.0);
  PassConfig config;
  config.max_pass_bins = static_cast<std::size_t>(state.range(0));
  std::vector<PassEstimate> out;
  for (auto _ : state) {
    PassTracker tracker(config);
    for (const Sample& x : s) tracker.Add(x, &out);
    benchmark::DoNotOptimize(tracker.open_bins().data());
    state.counters["heap_bytes_per_channel"] = static_cast<double>(tracker.heap_bytes());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.size()));
}
BENCHMARK(BM_PassAdd)->Arg(1024)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);

// Closing the pass: manoeuvre scan + EstimateBias over the bins (once per pass).
void BM_PassClose(benchmark::State& state) {
  const std::vector<Sample> s = Pass50Hz(10.0);
  PassConfig config;
  config.max_pass_bins = static_cast<std::size_t>(state.range(0));
  PassTracker filled(config);
  std::vector<PassEstimate> out;
  for (const Sample& x : s) filled.Add(x, &out);
  for (auto _ : state) {
    state.PauseTiming();
    PassTracker tracker = filled;
    out.clear();
    state.ResumeTiming();
    tracker.Close(PassEnd::kGap, &out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["bins"] = out.empty() ? 0 : out[0].n_bins;
  state.counters["bin_size"] = out.empty() ? 0 : out[0].bin_size;
}
BENCHMARK(BM_PassClose)->Arg(1024)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);

// The sensor combiner: one Add per finished pass, and an Estimate.
void BM_SensorCombinerAddAndEstimate(benchmark::State& state) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<PassObservation> passes;
  for (int k = 0; k < 64; ++k) {
    const std::int64_t t = k * 3'600'000'000'000LL;
    passes.push_back({k, t, t + 300'000'000'000LL, 1e-4 + 1e-5 * unit(rng), 1e-5});
  }
  for (auto _ : state) {
    SensorCombiner c;
    for (const PassObservation& p : passes) c.Add(p);
    benchmark::DoNotOptimize(c.Estimate());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(passes.size()));
}
BENCHMARK(BM_SensorCombinerAddAndEstimate)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace goniobias::core

BENCHMARK_MAIN();
