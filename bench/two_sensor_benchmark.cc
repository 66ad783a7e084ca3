// Cost of one two-sensor joint fit (two_sensor.h): two sensors 8 km apart, each with a 300 s leg
// at 10 Hz (3001 + 3000 samples), 5 arcsec noise; the whole EstimateTwoSensor call (validation,
// triangulated start, Levenberg-Marquardt, covariance, clock-offset score test). And the plan
// (expected Fisher information, no data). Run in Release:
//   cmake -S . -B build-rel -G Ninja -DGONIOBIAS_BUILD_SERVICE=OFF -DCMAKE_BUILD_TYPE=Release
//   cmake --build build-rel --target two_sensor_benchmark -j2
//   build-rel/bench/two_sensor_benchmark --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <random>

#include "goniobias/core/synthetic_two_sensor.h"
#include "goniobias/core/two_sensor.h"

namespace goniobias::core {
namespace {

TwoSensorScenario Scenario() {
  TwoSensorScenario sc;
  sc.s_beta_rad = {20.0 * kArcsecToRad, -35.0 * kArcsecToRad};
  sc.s_alpha_rad = {60.0 * kArcsecToRad, -45.0 * kArcsecToRad};
  return sc;
}

void RunFit(benchmark::State& state, const TwoSensorOptions& options) {
  const TwoSensorScenario sc = Scenario();
  std::mt19937_64 rng(1);
  const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
  const SensorTrack a{sc.sensors[0], tracks.samples[0], 0.0};
  const SensorTrack b{sc.sensors[1], tracks.samples[1], 0.0};
  int iterations = 0;
  for (auto _ : state) {
    Result<TwoSensorEstimate> fit = EstimateTwoSensor(a, b, options);
    iterations = fit.ok() ? fit->iterations : -1;
    benchmark::DoNotOptimize(fit);
  }
  state.counters["lm_iterations"] = iterations;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(tracks.samples[0].size() +
                                                                         tracks.samples[1].size()));
}

void BM_TwoSensorFit(benchmark::State& state) { RunFit(state, TwoSensorOptions{}); }
BENCHMARK(BM_TwoSensorFit)->Unit(benchmark::kMillisecond);

void BM_TwoSensorFitQuadratic(benchmark::State& state) {
  TwoSensorOptions options;
  options.model = TrajectoryModel::kQuadratic;
  RunFit(state, options);
}
BENCHMARK(BM_TwoSensorFitQuadratic)->Unit(benchmark::kMillisecond);

void BM_TwoSensorPlan(benchmark::State& state) {
  TwoSensorPlanInput in;
  const TwoSensorScenario sc = Scenario();
  in.sensors = sc.sensors;
  in.leg = sc.leg;
  for (auto _ : state) {
    Result<TwoSensorPlan> plan = PlanTwoSensor(in);
    benchmark::DoNotOptimize(plan);
  }
}
BENCHMARK(BM_TwoSensorPlan)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace goniobias::core

BENCHMARK_MAIN();
