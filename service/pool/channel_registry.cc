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
      table_(new std::uint32_t[mask_ + 1]) {
  for (std::uint64_t i = 0; i <= mask_; ++i) table_[i] = kNone;
}

ChannelRegistry::Lookup ChannelRegistry::FindOrInsert(std::string_view id) {
  if (id.empty() || id.size() > kMaxChannelIdLength) return {Outcome::kInvalidId, kNone};
  const std::uint64_t h = Fnv1a64(id);
  const std::uint32_t n = size_.load(std::memory_order_relaxed);  // we are the only writer
  for (std::uint64_t slot = h & mask_;; slot = (slot + 1) & mask_) {
    const std::uint32_t idx = table_[slot];
    if (idx == kNone) {
      if (n >= max_channels_) return {Outcome::kChannelLimit, kNone};
      Key& k = keys_[n];
      std::memcpy(k.bytes, id.data(), id.size());
      k.length = static_cast<std::uint8_t>(id.size());
      k.hash = h;
      table_[slot] = n;
      size_.store(n + 1, std::memory_order_release);  // SYNC POINT: publishes keys_[n]
      return {Outcome::kInserted, n};
    }
    const Key& k = keys_[idx];
    if (k.hash == h && k.length == id.size() && std::memcmp(k.bytes, id.data(), id.size()) == 0) {
      return {Outcome::kFound, idx};
    }
  }
}

}  // namespace goniobias::service
