// Cost of the pointing-model fit over a sensor's passes (core/pointing_model.h): the refit the
// service runs when a pass closes, from every stored pass's bins. Station legs (10-40 km out,
// 1.5-9 km high, 3-5 min at 10 Hz, 5" noise, five pointing terms of tens of arcseconds), each
// pass binned as the service keeps it (PassTracker, 512 bins). Arguments: passes, terms fitted
// (1: s_beta alone, 5: all five), and whether the four others are offered as candidates. Run in
// Release:
//   cmake -S . -B build-fit-rel -G Ninja -DGONIOBIAS_BUILD_SERVICE=OFF -DCMAKE_BUILD_TYPE=Release
//   cmake --build build-fit-rel --target pointing_benchmark -j2
//   build-fit-rel/bench/pointing_benchmark
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <span>
#include <vector>

#include "goniobias/core/pass.h"
#include "goniobias/core/pointing_model.h"
#include "goniobias/core/synthetic_leg.h"

namespace goniobias::core {
namespace {

// Bins of `n` passes, built once per process (generating them takes longer than a fit).
const std::vector<std::vector<Sample>>& BinnedPasses(int n) {
  static std::vector<std::vector<Sample>> passes;
  if (static_cast<int>(passes.size()) >= n) return passes;
  std::mt19937_64 rng(7);
  PassConfig config;
  config.max_pass_bins = 512;
  while (static_cast<int>(passes.size()) < n) {
    StraightLegSpec s = RandomStationLeg(rng);
    s.pointing[PointingTerm::kSBeta] = 60.0 * kArcsecToRad;
    s.pointing[PointingTerm::kRefraction] = 20.0 * kArcsecToRad;
    s.pointing[PointingTerm::kFlexure] = -40.0 * kArcsecToRad;
    s.pointing[PointingTerm::kCollimation] = 30.0 * kArcsecToRad;
    s.pointing[PointingTerm::kAxisSkew] = -25.0 * kArcsecToRad;
    PassTracker tracker(config);
    std::vector<PassEstimate> unused;
    for (const Sample& x : MakeStraightLeg(s, rng)) tracker.Add(x, &unused);
    const std::span<const Sample> bins = tracker.open_bins();
    passes.emplace_back(bins.begin(), bins.end());
  }
  return passes;
}

void BM_PointingRefit(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  const std::vector<std::vector<Sample>>& all = BinnedPasses(n);
  std::vector<std::span<const Sample>> passes(all.begin(), all.begin() + n);
  PointingFitConfig config;
  config.terms =
      state.range(1) == 5 ? PointingTermSet::All() : PointingTermSet{PointingTerm::kSBeta};
  if (state.range(2) != 0)
    config.candidates = {PointingTerm::kRefraction, PointingTerm::kFlexure,
                         PointingTerm::kCollimation, PointingTerm::kAxisSkew};
  std::int64_t rows = 0;
  for (const auto& p : passes) rows += static_cast<std::int64_t>(p.size());
  PointingFit fit;
  for (auto _ : state) {
    fit = FitPointingModel(passes, config);
    benchmark::DoNotOptimize(fit.terms.rad.data());
  }
  state.counters["bins"] = static_cast<double>(rows);
  state.counters["iterations"] = fit.iterations;
  state.counters["estimated_terms"] = static_cast<double>(fit.estimated_order.size());
  state.counters["ok"] = fit.status == PointingFitStatus::kOk ? 1.0 : 0.0;
  state.counters["chi2_per_dof"] = fit.chi2 / static_cast<double>(fit.dof);
  state.counters["status"] = static_cast<double>(fit.status);
}
BENCHMARK(BM_PointingRefit)
    ->Args({100, 5, 0})
    ->Args({1000, 1, 0})
    ->Args({1000, 5, 0})
    ->Args({1000, 1, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace goniobias::core

BENCHMARK_MAIN();
