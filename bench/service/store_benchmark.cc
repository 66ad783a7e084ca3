// The sensor store's cost: one finished pass recorded (pass row + sensor row, one WAL
// transaction, what a worker pays per pass in `serve` with store.dir set), and the restart's
// open + check + load of a store of N passes. On the file system of the temp directory.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "store/sensor_store.h"

namespace {

namespace fs = std::filesystem;
using goniobias::service::SensorStore;

std::string Dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() /
                     ("goniobias_store_bench_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p.string();
}

goniobias::core::PassEstimate Pass(std::int64_t i) {
  goniobias::core::PassEstimate p;
  p.index = static_cast<int>(i);
  p.t_first_ns = (i + 1) * 3'600'000'000'000LL;
  p.t_last_ns = p.t_first_ns + 300'000'000'000LL;
  p.n_raw_samples = 15000;
  p.estimate.status = goniobias::core::EstimateStatus::kOk;
  p.estimate.s_beta_rad = 1.5e-4;
  p.estimate.sigma_s_beta_rad = 1.2e-6;
  p.estimate.crlb_sigma_s_beta_rad = 1.2e-6;
  return p;
}

// 100 sensors, passes round robin: the store grows as the benchmark runs.
void BM_RecordPass(benchmark::State& state) {
  const std::string dir = Dir("record");
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  goniobias::core::SensorCombiner c;
  std::int64_t i = 0;
  for (auto _ : state) {
    const goniobias::core::PassEstimate p = Pass(i);
    const std::string sensor = "THEO-" + std::to_string(i % 100);
    const auto seq = static_cast<std::uint64_t>(i / 100 + 1);
    if (!store->Record(sensor, seq, sensor + "/F1", p, c.Estimate(), i)) {
      state.SkipWithError(store->last_error().c_str());
      break;
    }
    ++i;
  }
  state.counters["passes_stored"] = static_cast<double>(i);
  store.reset();
  fs::remove_all(dir);
}
BENCHMARK(BM_RecordPass)->Unit(benchmark::kMicrosecond);

// Restart: open, quick_check and load a store of N passes (100 sensors).
void BM_OpenAndLoad(benchmark::State& state) {
  const std::string dir = Dir("load");
  const std::int64_t n = state.range(0);
  {
    SensorStore::OpenReport r;
    auto store = SensorStore::Open(dir, &r);
    goniobias::core::SensorCombiner c;
    for (std::int64_t i = 0; i < n; ++i) {
      const std::string sensor = "THEO-" + std::to_string(i % 100);
      (void)store->Record(sensor, static_cast<std::uint64_t>(i / 100 + 1), sensor + "/F1", Pass(i),
                          c.Estimate(), i);
    }
  }
  for (auto _ : state) {
    SensorStore::OpenReport r;
    auto store = SensorStore::Open(dir, &r);
    benchmark::DoNotOptimize(r.sensors.size());
  }
  state.counters["file_bytes"] =
      static_cast<double>(fs::file_size(fs::path(dir) / SensorStore::kFileName));
  fs::remove_all(dir);
}
BENCHMARK(BM_OpenAndLoad)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
