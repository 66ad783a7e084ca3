// The registry's lock-free id copy under contention: one writer inserting and freeing ids (slots
// reused under new generations) while readers copy ids out of every slot. A copy is either
// refused or a whole id that was inserted, never a mix of two. Runs under TSan (label pool),
// where the seqlock's ordering must be visible through its atomics alone.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "pool/channel_registry.h"

namespace goniobias::service {
namespace {

// An id that tells whether it is whole: its number, then a run whose length and letter follow
// from the number (1 to 49 bytes: one to seven of the registry's 8-byte words).
std::string IdOf(std::uint32_t n) {
  const std::string head = "c" + std::to_string(n) + ":";
  return head + std::string(n % 41, static_cast<char>('a' + n % 26));
}

bool IsWholeId(std::string_view id) {
  const std::size_t colon = id.find(':');
  if (id.size() < 3 || id[0] != 'c' || colon == std::string_view::npos) return false;
  std::uint32_t n = 0;
  for (std::size_t i = 1; i < colon; ++i) {
    if (id[i] < '0' || id[i] > '9') return false;
    n = n * 10 + static_cast<std::uint32_t>(id[i] - '0');
  }
  return id == IdOf(n);
}

TEST(ChannelRegistryStress, ConcurrentCopiesSeeWholeIdsWhileTheWriterInsertsAndFrees) {
  constexpr std::uint32_t kSlots = 16;
  constexpr int kOperations = 60000;
  ChannelRegistry registry(kSlots);
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> copies{0}, torn{0}, even_generation{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r) {
    readers.emplace_back([&, r] {
      std::uint64_t mine = 0;
      std::uint32_t i = static_cast<std::uint32_t>(r);
      while (!done.load(std::memory_order_acquire)) {
        const std::uint32_t n = registry.size();
        if (n == 0) continue;
        ChannelIdCopy copy;
        if (registry.CopyId(i % n, &copy)) {
          ++mine;
          if (!IsWholeId(copy.view())) torn.fetch_add(1, std::memory_order_relaxed);
          if (!ChannelRegistry::IsLive(copy.generation)) {
            even_generation.fetch_add(1, std::memory_order_relaxed);
          }
        }
        ++i;
      }
      copies.fetch_add(mine, std::memory_order_relaxed);
    });
  }
  // The single writer: fills the table, then frees a random live slot and inserts a new id,
  // over and over (every slot is reused thousands of times).
  std::mt19937 rng(26);
  std::vector<std::uint32_t> live_index;
  std::uint32_t next = 0;
  std::uint64_t inserted = 0, freed = 0;
  for (int op = 0; op < kOperations; ++op) {
    if (live_index.size() == kSlots || (!live_index.empty() && rng() % 3 == 0)) {
      const std::size_t k = rng() % live_index.size();
      registry.Release(live_index[k]);
      live_index[k] = live_index.back();
      live_index.pop_back();
      ++freed;
    } else {
      const ChannelRegistry::Lookup l = registry.FindOrInsert(IdOf(next++));
      ASSERT_EQ(l.outcome, ChannelRegistry::Outcome::kInserted);
      live_index.push_back(l.index);
      ++inserted;
    }
  }
  done.store(true, std::memory_order_release);
  for (auto& t : readers) t.join();
  EXPECT_EQ(torn.load(), 0u) << "of " << copies.load() << " copies";
  EXPECT_EQ(even_generation.load(), 0u);
  EXPECT_GT(copies.load(), 0u);
  EXPECT_GT(freed, static_cast<std::uint64_t>(kOperations) / 4);
  EXPECT_EQ(registry.live(), live_index.size());
  EXPECT_EQ(inserted - freed, live_index.size());
  // After the writer stopped, every live slot copies out whole.
  for (const std::uint32_t index : live_index) {
    ChannelIdCopy copy;
    ASSERT_TRUE(registry.CopyId(index, &copy));
    EXPECT_TRUE(IsWholeId(copy.view())) << copy.view();
    EXPECT_EQ(copy.view(), registry.id(index));
  }
}

}  // namespace
}  // namespace goniobias::service
