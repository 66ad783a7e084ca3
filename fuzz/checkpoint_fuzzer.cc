// Fuzzes the window checkpoint reader (a file a restarted service reads before anything else):
// DecodeCheckpoint must refuse damage with a message and never a partial list; what it accepts
// must encode back to the same bytes and refill a pool without a crash, every channel either
// restored or refused with a reason.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pool/checkpoint.h"
#include "pool/worker_pool.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace goniobias::service;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const CheckpointReadResult r = DecodeCheckpoint(bytes);
  if (!r.error.empty()) {
    if (!r.channels.empty()) std::abort();  // refused whole
    return 0;
  }
  if (EncodeCheckpoint(r.channels) != bytes) std::abort();
  PoolOptions o;
  o.workers = 1;
  o.max_channels = 8;
  o.queue_capacity = 64;
  o.channel.window_samples = 16;
  o.channel.min_samples = 3;
  WorkerPool pool(o, nullptr);
  const RestoreReport rep = pool.Restore(r.channels);
  std::uint64_t nonempty = 0;
  for (const ChannelCheckpoint& c : r.channels) nonempty += c.window.empty() ? 0 : 1;
  if (rep.channels + rep.channels_refused != nonempty) std::abort();
  if (rep.channels_refused > 0 && rep.first_refusal.empty()) std::abort();
  pool.StopAndDrain();
  return 0;
}
