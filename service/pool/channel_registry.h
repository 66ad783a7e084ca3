// Channel id -> dense index, sized once for max_channels. Written by one thread only (the ingest
// thread), read by any thread: the dense arrays are published by a release store of size_, so a
// reader that loads size() with acquire may read id(i) and hash(i) for every i < size().
// Open addressing with linear probing over a power-of-two table at most half full.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

namespace goniobias::service {

// Bound of a channel id in bytes: the IDL's kChannelIdMaxLength (idl/goniobias.idl). The pool
// cannot include generated code; dds/wire.cc static_asserts that the two agree.
inline constexpr std::size_t kMaxChannelIdLength = 64;

class ChannelRegistry {
 public:
  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;

  // Allocates everything it will ever use. max_channels >= 1.
  explicit ChannelRegistry(std::uint32_t max_channels);

  enum class Outcome : std::uint8_t { kFound, kInserted, kChannelLimit, kInvalidId };
  struct Lookup {
    Outcome outcome;
    std::uint32_t index;  // kNone unless kFound / kInserted
  };

  // Single writer. Returns the index of `id`, inserting it when new and there is room.
  // An empty id or one longer than kMaxChannelIdLength is kInvalidId. Never allocates.
  Lookup FindOrInsert(std::string_view id);

  // Any thread. Never allocates.
  std::uint32_t size() const { return size_.load(std::memory_order_acquire); }
  std::uint32_t capacity() const { return max_channels_; }
  std::string_view id(std::uint32_t index) const {
    return {keys_[index].bytes, keys_[index].length};
  }
  std::uint64_t hash(std::uint32_t index) const { return keys_[index].hash; }

 private:
  struct Key {
    char bytes[kMaxChannelIdLength];
    std::uint8_t length;
    std::uint64_t hash;
  };
  std::uint32_t max_channels_;
  std::uint64_t mask_;
  std::unique_ptr<Key[]> keys_;             // dense, in insertion order
  std::unique_ptr<std::uint32_t[]> table_;  // slot -> dense index or kNone
  // Release store in FindOrInsert pairs with the acquire load in size(): SYNC POINT for keys_.
  std::atomic<std::uint32_t> size_{0};
};

}  // namespace goniobias::service
