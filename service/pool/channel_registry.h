// Channel id -> dense index, sized once for max_channels. Written by one thread only (the ingest
// thread), read by any thread. Slots are reused: Release() frees one and a later FindOrInsert of
// a new id may take it again.
//
// Concurrency. The hash table is the writer's alone (only the ingest thread looks ids up). The
// dense slots are read by other threads:
//  - the thread that owns a live slot (the ingest thread, the worker the slot's messages go to)
//    reads id() / hash(): it has happens-before with the insertion (the worker through its
//    queue) and the slot is not rewritten before its owner handed it back (WorkerPool's
//    retirement handshake), so plain bytes suffice;
//  - every other thread (status, /metrics, logs) uses generation() and CopyId(): each slot has a
//    generation, odd while live and even while free, bumped with a release store at insertion and
//    at release. CopyId is a seqlock read over atomic words: a copy taken while the slot changed
//    is discarded, never torn.
// Open addressing with linear probing over a power-of-two table at most half full of live ids;
// a released id leaves a tombstone that the next insertion on its probe path reuses, and the
// table is rebuilt in place (no allocation) when tombstones make up a quarter of it.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string_view>

namespace goniobias::service {

// Bound of a channel id in bytes: the IDL's kChannelIdMaxLength (idl/goniobias.idl). The pool
// cannot include generated code; dds/wire.cc static_asserts that the two agree.
inline constexpr std::size_t kMaxChannelIdLength = 64;

// A channel id copied out of the registry by a thread that does not own the slot.
struct ChannelIdCopy {
  char bytes[kMaxChannelIdLength];
  std::uint8_t length = 0;
  std::uint32_t generation = 0;
  std::string_view view() const { return {bytes, length}; }
};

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

  // Single writer. Returns the index of `id`, inserting it when new and there is room (a freed
  // slot first). An empty id or one longer than kMaxChannelIdLength is kInvalidId. Never
  // allocates.
  Lookup FindOrInsert(std::string_view id);
  // Single writer. Only looks up: kFound, kInvalidId, or kChannelLimit meaning "not present".
  Lookup Find(std::string_view id) const;
  // Single writer. Frees a live slot: its id is no longer found, its generation becomes even,
  // and a later insertion may take the index. The caller guarantees nobody still uses the old
  // channel through this index (nothing queued for it). Never allocates.
  void Release(std::uint32_t index);

  // Any thread. Never allocates.
  // Indices below size() have been used at least once (live or free now).
  std::uint32_t size() const { return size_.load(std::memory_order_acquire); }
  std::uint32_t live() const { return live_.load(std::memory_order_relaxed); }
  std::uint32_t capacity() const { return max_channels_; }
  std::uint32_t generation(std::uint32_t index) const {
    return keys_[index].generation.load(std::memory_order_acquire);
  }
  static bool IsLive(std::uint32_t generation) { return (generation & 1U) != 0; }
  // The id of a live slot, or false when the slot is free or was reused while copying.
  bool CopyId(std::uint32_t index, ChannelIdCopy* out) const;
  std::uint64_t hash(std::uint32_t index) const {
    return keys_[index].hash.load(std::memory_order_relaxed);
  }

  // The owner of a live slot only (see above).
  std::string_view id(std::uint32_t index) const {
    return {keys_[index].bytes, keys_[index].length};
  }

 private:
  static constexpr std::uint32_t kTombstone = 0xFFFFFFFEu;
  static constexpr std::size_t kWords = kMaxChannelIdLength / 8;
  struct Key {
    char bytes[kMaxChannelIdLength];  // the owners' copy
    std::uint8_t length;
    std::atomic<std::uint64_t> hash{0};
    // The readers' copy (seqlock under `generation`).
    std::atomic<std::uint64_t> words[kWords];
    std::atomic<std::uint8_t> shared_length{0};
    std::atomic<std::uint32_t> generation{0};  // odd = live
  };
  std::uint64_t ProbeStart(std::uint64_t h) const { return h & mask_; }
  void Rebuild();  // drops the tombstones, in place

  std::uint32_t max_channels_;
  std::uint64_t mask_;
  std::unique_ptr<Key[]> keys_;             // dense
  std::unique_ptr<std::uint32_t[]> table_;  // slot -> dense index, kNone or kTombstone
  std::unique_ptr<std::uint32_t[]> free_;   // stack of released indices (writer only)
  std::uint32_t free_count_ = 0;
  std::uint64_t tombstones_ = 0;
  // Release store in FindOrInsert pairs with the acquire load in size(): SYNC POINT for keys_.
  std::atomic<std::uint32_t> size_{0};
  std::atomic<std::uint32_t> live_{0};
};

}  // namespace goniobias::service
