// Proof that the per-sample hot path allocates nothing: this executable (only) replaces the
// global operator new/delete with counting versions. After every channel has received its first
// sample (the one allocation per channel: its estimator window), N samples are pushed through
// Submit() -> bounded queue -> worker -> ChannelEstimator::Add() with the estimation cadence out
// of reach, and the allocation count over that interval, in every thread, must be zero.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "pool/worker_pool.h"
#include "pool_test_util.h"

// GCC flags free() on memory from our own operator new as "mismatched": it is not (both are
// malloc/free underneath), and this file is where that pairing is defined.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
  return std::malloc(n == 0 ? 1 : n);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace goniobias::service {
namespace {

TEST(WorkerPoolAllocations, HotPathAllocatesNothingPerSample) {
  PoolOptions o;
  o.workers = 2;
  o.queue_capacity = 1 << 15;
  o.max_channels = 128;
  o.channel.window_samples = 256;
  o.channel.recompute_every_samples = 1u << 30;  // estimation cadence out of reach
  o.estimate_period_ms = 0;
  o.idle_wait_us = 1000;
  WorkerPool sut(o, nullptr);
  sut.Start();

  std::mt19937_64 rng(1);
  constexpr int kChannels = 100;
  std::vector<testing::PlanarChannel> ch;
  std::vector<std::string> ids;
  for (int k = 0; k < kChannels; ++k) {
    ch.push_back(testing::MakeChannel(rng));
    ids.push_back("alloc/" + std::to_string(k));
  }
  // Precompute the samples so that the generator (std::normal_distribution) is not measured.
  constexpr std::uint64_t kPerChannel = 2000;
  std::vector<InputSample> samples;
  samples.reserve(kChannels * kPerChannel);
  for (std::uint64_t i = 0; i < kPerChannel; ++i) {
    for (int k = 0; k < kChannels; ++k) samples.push_back(ch[k].At(i, rng));
  }
  // Warm-up: the first sample of each channel creates its state (one allocation per channel).
  for (int k = 0; k < kChannels; ++k) sut.Submit(ids[k], samples[k], 1);
  ASSERT_TRUE(testing::WaitFor([&] { return testing::Processed(sut) == kChannels; }));

  g_allocations.store(0);
  g_counting.store(true);
  std::uint64_t queued = 0;
  bool drained = true;
  for (std::size_t j = kChannels; j < samples.size(); ++j) {
    const SubmitResult r = sut.Submit(ids[j % kChannels], samples[j], 1);
    if (r == SubmitResult::kQueued) ++queued;
    // Chunks well below the queues' capacity: this test measures allocation, not overflow.
    if (j % 20000 == 0) {
      drained = drained &&
                testing::WaitFor([&] { return testing::Processed(sut) == kChannels + queued; });
    }
  }
  drained =
      drained && testing::WaitFor([&] { return testing::Processed(sut) == kChannels + queued; });
  g_counting.store(false);
  const std::uint64_t allocations = g_allocations.load();
  ASSERT_TRUE(drained);
  EXPECT_EQ(queued, samples.size() - kChannels);  // nothing overflowed in this setup
  EXPECT_EQ(allocations, 0u) << "allocations during " << queued << " samples";
  std::uint64_t accepted = 0;
  for (std::uint32_t i = 0; i < sut.registry().size(); ++i) {
    accepted += sut.channel_counters(i).accepted.load();
  }
  EXPECT_EQ(accepted, samples.size());
  std::printf("[ info ] %llu samples through the hot path, %llu allocations\n",
              static_cast<unsigned long long>(queued),
              static_cast<unsigned long long>(allocations));
  sut.StopAndDrain();
}

TEST(WorkerPoolAllocations, OverflowPathAllocatesNothingEither) {
  PoolOptions o;
  o.workers = 1;
  o.queue_capacity = 64;
  o.max_channels = 4;
  o.channel.recompute_every_samples = 1u << 30;
  o.estimate_period_ms = 0;
  WorkerPool sut(o, nullptr);  // not started: the queue fills and stays full
  std::mt19937_64 rng(2);
  const testing::PlanarChannel c = testing::MakeChannel(rng);
  std::vector<InputSample> samples;
  for (std::uint64_t i = 0; i < 2000; ++i) samples.push_back(c.At(i, rng));
  sut.Submit("x", samples[0], 1);
  g_allocations.store(0);
  g_counting.store(true);
  std::uint64_t full = 0;
  for (std::size_t i = 1; i < samples.size(); ++i) {
    full += sut.Submit("x", samples[i], 1) == SubmitResult::kQueueFull ? 1 : 0;
    full += sut.Submit("beyond-limit-" + std::string(1, static_cast<char>('a' + i % 8)), samples[i],
                       1) == SubmitResult::kQueueFull
                ? 1
                : 0;
  }
  g_counting.store(false);
  // The std::string temporaries above are short (SSO): any count here is the pool's.
  EXPECT_EQ(g_allocations.load(), 0u);
  EXPECT_GT(full, 0u);
  sut.Start();
}

}  // namespace
}  // namespace goniobias::service
