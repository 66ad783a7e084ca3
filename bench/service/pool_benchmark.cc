// Throughput of WorkerPool::Submit -> bounded queue -> worker -> ChannelEstimator::Add, without
// DDS. Arguments: workers, channels, and whether estimation runs on its default cadence (every
// 32 samples) or is out of reach (hot path only). Reports samples/s processed by the workers
// (the producer retries on a full queue and waits for the drain before the clock stops).
// Note: a retried Submit counts the sample as received again and its refusal as an overflow in
// the pool's counters; only the rate matters here.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "pool/worker_pool.h"

namespace goniobias::service {
namespace {

std::vector<InputSample> PlanarSamples(int channels, int per_channel, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double sigma = 10.0 * core::kArcsecToRad;
  std::vector<InputSample> out;
  out.reserve(static_cast<std::size_t>(channels) * per_channel);
  std::vector<double> incl(channels), node(channels), bias(channels);
  for (int k = 0; k < channels; ++k) {
    incl[k] = (45.0 + 20.0 * u(rng)) * core::kDegToRad;
    node[k] = core::kPi * u(rng);
    bias[k] = 0.3 * core::kDegToRad * u(rng);
  }
  for (int i = 0; i < per_channel; ++i) {
    for (int k = 0; k < channels; ++k) {
      const double alpha = -node[k] - 0.5 + 0.01 * i;
      InputSample s;
      s.seq = static_cast<std::uint64_t>(i) + 1;
      s.sample.t_ns = 1'000'000'000LL + i * 50'000'000LL;
      s.sample.beta_rad =
          std::atan(std::tan(incl[k]) * std::sin(alpha + node[k])) + bias[k] + sigma * n(rng);
      s.sample.alpha_rad = alpha + sigma * n(rng);
      s.sample.sigma_beta_rad = s.sample.sigma_alpha_rad = sigma;
      out.push_back(s);
    }
  }
  return out;
}

void BM_PoolThroughput(benchmark::State& state) {
  const auto workers = static_cast<std::uint32_t>(state.range(0));
  const auto channels = static_cast<int>(state.range(1));
  const bool estimate = state.range(2) != 0;
  constexpr int kPerChannel = 512;
  const std::vector<InputSample> samples = PlanarSamples(channels, kPerChannel, 1);
  std::vector<std::string> ids;
  for (int k = 0; k < channels; ++k) ids.push_back("bench/" + std::to_string(k));
  std::uint64_t processed_total = 0, overflow_total = 0;
  for (auto _ : state) {
    PoolOptions o;
    o.workers = workers;
    o.queue_capacity = 1 << 16;
    o.max_channels = static_cast<std::uint32_t>(channels);
    o.channel.recompute_every_samples = estimate ? 32u : (1u << 30);
    o.estimate_period_ms = 0;
    WorkerPool pool(o, nullptr);
    pool.Start();
    for (std::size_t j = 0; j < samples.size(); ++j) {
      // Back-pressure for the benchmark only (the service counts and drops instead): every
      // sample is processed, so the rate is the workers' capacity.
      while (pool.Submit(ids[j % channels], samples[j], 1) == SubmitResult::kQueueFull) {
        ++overflow_total;
        std::this_thread::yield();
      }
    }
    pool.StopAndDrain();  // the clock includes draining: processed, not merely queued
    for (std::uint32_t w = 0; w < workers; ++w)
      processed_total += pool.worker_counters(w).processed;
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(processed_total), benchmark::Counter::kIsRate);
  state.counters["full_retries"] = static_cast<double>(overflow_total);
}
BENCHMARK(BM_PoolThroughput)
    ->ArgNames({"workers", "channels", "estimate"})
    ->Args({1, 1000, 0})
    ->Args({2, 1000, 0})
    ->Args({1, 1000, 1})
    ->Args({2, 1000, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The window checkpoint of a running pool: every channel's full 256-sample window copied by
// its worker (Snapshot) and written to a file (encode, write, fsync, rename), then read back and
// refilled into a new pool (what a restarted service does before it starts). Arguments: channels.
// The file goes to $TMPDIR (default /tmp): a tmpfs measures the copy, a disk adds its fsync.
std::vector<ChannelCheckpoint> FullWindows(int channels) {
  const std::vector<InputSample> samples = PlanarSamples(channels, 256, 2);
  std::vector<ChannelCheckpoint> out(static_cast<std::size_t>(channels));
  for (int k = 0; k < channels; ++k) out[k].channel_id = "bench/" + std::to_string(k);
  for (std::size_t j = 0; j < samples.size(); ++j) {
    ChannelCheckpoint& c = out[j % static_cast<std::size_t>(channels)];
    c.window.push_back(samples[j].sample);
    c.sigma_defaulted.push_back(0);
    c.last_seq = samples[j].seq;
    c.has_seq = true;
  }
  return out;
}

PoolOptions CheckpointBenchOptions(int channels) {
  PoolOptions o;
  o.workers = 2;
  o.max_channels = static_cast<std::uint32_t>(channels);
  o.channel.recompute_every_samples = 1u << 30;  // the restored windows' estimates aside
  o.estimate_period_ms = 0;
  return o;
}

std::string CheckpointPath() {
  const char* tmp = std::getenv("TMPDIR");
  return std::string(tmp != nullptr ? tmp : "/tmp") + "/goniobias_bench_windows.ckpt";
}

void BM_CheckpointWrite(benchmark::State& state) {
  const auto channels = static_cast<int>(state.range(0));
  WorkerPool pool(CheckpointBenchOptions(channels), nullptr);
  pool.Restore(FullWindows(channels));
  pool.Start();
  std::vector<ChannelCheckpoint> windows;
  // Not timed: the first answer waits for the restored windows' estimates (due at once).
  if (!pool.Snapshot(&windows, 600000)) state.SkipWithError("snapshot timed out");
  std::size_t bytes = 0;
  double snapshot_s = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!pool.Snapshot(&windows, 60000)) state.SkipWithError("snapshot timed out");
    snapshot_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!WriteCheckpointFile(CheckpointPath(), windows).empty()) state.SkipWithError("write");
  }
  bytes = std::filesystem::file_size(CheckpointPath());
  pool.StopAndDrain();
  state.counters["file_MB"] = static_cast<double>(bytes) / 1e6;
  // The part the workers spend copying (samples wait meanwhile); the rest is the writer's.
  state.counters["snapshot_ms"] = 1e3 * snapshot_s / static_cast<double>(state.iterations());
}
BENCHMARK(BM_CheckpointWrite)
    ->ArgNames({"channels"})
    ->Arg(1000)
    ->Arg(10000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_CheckpointRestore(benchmark::State& state) {
  const auto channels = static_cast<int>(state.range(0));
  if (!WriteCheckpointFile(CheckpointPath(), FullWindows(channels)).empty()) {
    state.SkipWithError("write");
  }
  for (auto _ : state) {
    bool missing = false;
    const CheckpointReadResult r = ReadCheckpointFile(CheckpointPath(), &missing);
    WorkerPool pool(CheckpointBenchOptions(channels), nullptr);
    const RestoreReport rep = pool.Restore(r.channels);
    benchmark::DoNotOptimize(rep.samples);
    state.PauseTiming();  // the pool's teardown is not part of a restart's delay
    pool.StopAndDrain();
    state.ResumeTiming();
  }
}
BENCHMARK(BM_CheckpointRestore)
    ->ArgNames({"channels"})
    ->Arg(1000)
    ->Arg(10000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace goniobias::service

BENCHMARK_MAIN();
