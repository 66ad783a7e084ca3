// Stable channel -> shard mapping. FNV-1a (64 bit) of the id bytes: the same id maps to the same
// worker in every process and every run, so the mapping can also be used to shard k-of-n across
// service instances (ShardOf(hash, n) == k). Across instances the hashed id is the channel's
// sensor id (shard/shard_filter.h: shards follow sensors).
#pragma once

#include <cstdint>
#include <string_view>

namespace goniobias::service {

inline constexpr std::uint64_t kFnv1a64Offset = 14695981039346656037ULL;
inline constexpr std::uint64_t kFnv1a64Prime = 1099511628211ULL;

// FNV-1a 64 of the bytes of `id`. Thread-safe, never allocates.
constexpr std::uint64_t Fnv1a64(std::string_view id) {
  std::uint64_t h = kFnv1a64Offset;
  for (char c : id) {
    h ^= static_cast<std::uint8_t>(c);
    h *= kFnv1a64Prime;
  }
  return h;
}

// Shard in [0, n) of a hash; n > 0. The high bits are folded in because FNV-1a's low bits are
// weak for short ids that differ only in their last character.
constexpr std::uint32_t ShardOf(std::uint64_t hash, std::uint32_t n) {
  return static_cast<std::uint32_t>((hash ^ (hash >> 32)) % n);
}

}  // namespace goniobias::service
