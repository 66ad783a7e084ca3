#include "pool/channel_registry.h"

#include <cstring>

#include "pool/channel_hash.h"

namespace goniobias::service {

namespace {
std::uint64_t TableSizeFor(std::uint32_t max_channels) {
  std::uint64_t n = 16;
  while (n < 2ULL * max_channels) n <<= 1;  // load factor <= 1/2: short probe sequences
  return n;
}
}  // namespace

ChannelRegistry::ChannelRegistry(std::uint32_t max_channels)
    : max_channels_(max_channels == 0 ? 1 : max_channels),
      mask_(TableSizeFor(max_channels_) - 1),
      keys_(new Key[max_channels_]),
      table_(new std::uint32_t[mask_ + 1]),
      free_(new std::uint32_t[max_channels_]) {
  for (std::uint64_t i = 0; i <= mask_; ++i) table_[i] = kNone;
}

ChannelRegistry::Lookup ChannelRegistry::Find(std::string_view id) const {
  if (id.empty() || id.size() > kMaxChannelIdLength) return {Outcome::kInvalidId, kNone};
  const std::uint64_t h = Fnv1a64(id);
  for (std::uint64_t slot = ProbeStart(h);; slot = (slot + 1) & mask_) {
    const std::uint32_t idx = table_[slot];
    if (idx == kNone) return {Outcome::kChannelLimit, kNone};
    if (idx == kTombstone) continue;
    const Key& k = keys_[idx];
    if (k.hash.load(std::memory_order_relaxed) == h && k.length == id.size() &&
        std::memcmp(k.bytes, id.data(), id.size()) == 0) {
      return {Outcome::kFound, idx};
    }
  }
}

ChannelRegistry::Lookup ChannelRegistry::FindOrInsert(std::string_view id) {
  if (id.empty() || id.size() > kMaxChannelIdLength) return {Outcome::kInvalidId, kNone};
  const std::uint64_t h = Fnv1a64(id);
  std::uint64_t first_tombstone = ~std::uint64_t{0};
  std::uint64_t slot = ProbeStart(h);
  for (;; slot = (slot + 1) & mask_) {
    const std::uint32_t idx = table_[slot];
    if (idx == kNone) break;
    if (idx == kTombstone) {
      if (first_tombstone == ~std::uint64_t{0}) first_tombstone = slot;
      continue;
    }
    const Key& k = keys_[idx];
    if (k.hash.load(std::memory_order_relaxed) == h && k.length == id.size() &&
        std::memcmp(k.bytes, id.data(), id.size()) == 0) {
      return {Outcome::kFound, idx};
    }
  }
  // New id: a freed slot first, so that size() (what readers iterate) stays small.
  const std::uint32_t n = size_.load(std::memory_order_relaxed);  // we are the only writer
  std::uint32_t index;
  if (free_count_ > 0) {
    index = free_[--free_count_];
  } else if (n < max_channels_) {
    index = n;
  } else {
    return {Outcome::kChannelLimit, kNone};
  }
  Key& k = keys_[index];
  std::memcpy(k.bytes, id.data(), id.size());
  k.length = static_cast<std::uint8_t>(id.size());
  k.hash.store(h, std::memory_order_relaxed);
  // Seqlock writer: the slot's generation is even since Release(). Each word is a release store,
  // so a reader whose acquire load sees a new word also sees that generation store (or a later
  // one) when it loads the generation again: its copy is discarded. The ordering lives in the
  // atomics themselves, not in a stand-alone fence, which TSan does not model.
  char padded[kMaxChannelIdLength] = {};
  std::memcpy(padded, id.data(), id.size());
  for (std::size_t w = 0; w < kWords; ++w) {
    std::uint64_t word;
    std::memcpy(&word, padded + 8 * w, 8);
    k.words[w].store(word, std::memory_order_release);
  }
  k.shared_length.store(k.length, std::memory_order_release);
  // SYNC POINT: an odd generation published with release: a reader that acquires it sees the
  // words above (CopyId).
  k.generation.store(k.generation.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  if (first_tombstone != ~std::uint64_t{0}) {
    slot = first_tombstone;
    --tombstones_;
  }
  table_[slot] = index;
  live_.store(live_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  // SYNC POINT: publishes keys_[index] to readers that load size() with acquire.
  if (index == n) size_.store(n + 1, std::memory_order_release);
  return {Outcome::kInserted, index};
}

void ChannelRegistry::Release(std::uint32_t index) {
  Key& k = keys_[index];
  const std::uint32_t g = k.generation.load(std::memory_order_relaxed);
  if (!IsLive(g)) return;
  const std::uint64_t h = k.hash.load(std::memory_order_relaxed);
  for (std::uint64_t slot = ProbeStart(h);; slot = (slot + 1) & mask_) {
    if (table_[slot] == index) {
      table_[slot] = kTombstone;
      ++tombstones_;
      break;
    }
    if (table_[slot] == kNone) break;  // not in the table: cannot happen for a live slot
  }
  // SYNC POINT: an even generation, release: a CopyId that started before sees the change.
  k.generation.store(g + 1, std::memory_order_release);
  free_[free_count_++] = index;
  live_.store(live_.load(std::memory_order_relaxed) - 1, std::memory_order_relaxed);
  // Tombstones lengthen every probe that crosses them and a table without kNone would never end
  // a probe: rebuild once they fill a quarter of the table (amortised over as many releases).
  if (tombstones_ * 4 > mask_ + 1) Rebuild();
}

void ChannelRegistry::Rebuild() {
  for (std::uint64_t i = 0; i <= mask_; ++i) table_[i] = kNone;
  tombstones_ = 0;
  const std::uint32_t n = size_.load(std::memory_order_relaxed);
  for (std::uint32_t idx = 0; idx < n; ++idx) {
    if (!IsLive(keys_[idx].generation.load(std::memory_order_relaxed))) continue;
    std::uint64_t slot = ProbeStart(keys_[idx].hash.load(std::memory_order_relaxed));
    while (table_[slot] != kNone) slot = (slot + 1) & mask_;
    table_[slot] = idx;
  }
}

bool ChannelRegistry::CopyId(std::uint32_t index, ChannelIdCopy* out) const {
  const Key& k = keys_[index];
  const std::uint32_t g1 = k.generation.load(std::memory_order_acquire);
  if (!IsLive(g1)) return false;
  // Seqlock reader: acquire loads, so the second generation load below cannot be satisfied from
  // before a word store it read (FindOrInsert), and is not reordered before them.
  char buf[kMaxChannelIdLength];
  for (std::size_t w = 0; w < kWords; ++w) {
    const std::uint64_t word = k.words[w].load(std::memory_order_acquire);
    std::memcpy(buf + 8 * w, &word, 8);
  }
  const std::uint8_t length = k.shared_length.load(std::memory_order_acquire);
  if (k.generation.load(std::memory_order_relaxed) != g1) return false;
  std::memcpy(out->bytes, buf, sizeof buf);
  out->length = length;
  out->generation = g1;
  return true;
}

}  // namespace goniobias::service
