// The producer's side of a channel's slot (the single ingest thread): admission of a channel id
// (the registry, the worker that owns it, the per-sensor quota), the future check of its samples'
// stamps, and the slots given back: those the workers retired, and those no message ever reached
// (every sample refused at ingest).
#include <algorithm>

#include "pool/worker.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

ChannelRegistry::Lookup WorkerPool::Admit(std::string_view channel_id, bool* quota_refused) {
  *quota_refused = false;
  ChannelRegistry::Lookup l{ChannelRegistry::Outcome::kChannelLimit, ChannelRegistry::kNone};
  std::uint32_t sensor = ChannelRegistry::kNone;
  if (sensors_ != nullptr) {
    // Quota: only a channel not yet known costs a second probe (the quota check sits between).
    l = registry_.Find(channel_id);
    if (l.outcome == ChannelRegistry::Outcome::kChannelLimit) {  // not present
      if (!QuotaAdmits(channel_id, &sensor)) {
        *quota_refused = true;
        return l;
      }
      l = registry_.FindOrInsert(channel_id);
      if (l.outcome != ChannelRegistry::Outcome::kInserted && sensor != ChannelRegistry::kNone &&
          sensor_slots_[sensor] == 0) {
        sensors_->Release(sensor);  // admitted a new sensor, but the channel got no slot
      }
    }
  } else {
    l = registry_.FindOrInsert(channel_id);
  }
  if (l.outcome == ChannelRegistry::Outcome::kInserted) {
    owner_[l.index] = WorkerOf(l.index);
    handed_[l.index] = false;
    if (sensors_ != nullptr) {
      sensor_of_[l.index] = sensor;  // kNone: an id with an empty sensor part, not counted
      if (sensor != ChannelRegistry::kNone) ++sensor_slots_[sensor];
    }
  }
  return l;
}

// --- Channel lifecycle (producer side) ------------------------------------------------------

void WorkerPool::ReclaimRetired() {
  std::uint64_t taken = 0;
  RetireNote note{};
  for (auto& w : workers_) {
    while (w->TakeRetired(&note)) {
      ++taken;
      // The worker processed every message we enqueued for the slot: nothing is in flight and
      // nothing can be enqueued any more once the id is out of the table. Otherwise a sample
      // arrived after the worker decided: the channel lives on and the note is void.
      if (registry_.generation(note.channel_index) == note.generation &&
          enqueued_[note.channel_index] == note.processed) {
        FreeSlot(note.channel_index);
      }
    }
  }
  if (taken > 0) retire_pending_.fetch_sub(taken, std::memory_order_relaxed);
}

void WorkerPool::FreeSlot(std::uint32_t index) {
  // The generation turns even first; the counters are then zeroed with release stores, so a
  // reader that saw a zeroed counter (acquire load) and re-checks the generation knows the slot
  // changed and drops what it read (StatusPublisher). No stand-alone fence: TSan models none.
  registry_.Release(index);
  ChannelCounters& cc = channels_[index];
  // Fold into the retired totals, then zero: the service-wide identity received = accepted +
  // rejected keeps holding after the release (readers may see a sample twice for an instant).
  auto fold = [](std::atomic<std::uint64_t>& into, std::atomic<std::uint64_t>& from) {
    into.store(into.load(std::memory_order_relaxed) + from.load(std::memory_order_relaxed),
               std::memory_order_relaxed);
    from.store(0, std::memory_order_release);
  };
  fold(retired_.received, cc.received);
  fold(retired_.accepted, cc.accepted);
  for (std::size_t r = 0; r < kRejectReasonCount; ++r) fold(retired_.rejected[r], cc.rejected[r]);
  fold(retired_.estimates, cc.estimates);
  fold(retired_.seq_gaps, cc.seq_gaps);
  fold(retired_.seq_reordered, cc.seq_reordered);
  fold(retired_.timeline_resets, cc.timeline_resets);
  cc.last_receive_wall_ns.store(0, std::memory_order_release);
  cc.last_sample_t_ns.store(0, std::memory_order_release);
  cc.last_estimate_status.store(0xFF, std::memory_order_release);
  // `failure` keeps its old text until a new failure rewrites it: readers only read it after an
  // acquire of failed == true of the current generation.
  cc.failed.store(false, std::memory_order_relaxed);
  if (sensors_ != nullptr) {
    const std::uint32_t s = sensor_of_[index];
    if (s != ChannelRegistry::kNone && --sensor_slots_[s] == 0) {
      sensors_->Release(s);  // the sensor holds no slot: forget it (and its log-once mark)
      sensor_quota_logged_[s] = false;
    }
  }
  Bump(ingest_.channels_expired);
}

// The receive clock minus the steady clock is constant while the wall clock runs (NTP's slew
// moves it by at most 0.5 ms/s); a step moves it by the step. Its highest value so far carries the
// latest timeline the host has shown: a step back leaves the reference on the timeline before the
// step (the publishers' clocks did not step with ours), a step forward moves it on.
std::int64_t WorkerPool::FutureCheckNowNs(std::int64_t receive_wall_ns) {
  const std::int64_t steady_ns = clock_->SteadyNs();
  const std::int64_t offset_ns = receive_wall_ns - steady_ns;
  if (!wall_offset_seen_ || offset_ns > wall_offset_high_ns_) {
    wall_offset_high_ns_ = offset_ns;
    wall_offset_seen_ = true;
  }
  return steady_ns + wall_offset_high_ns_;  // >= receive_wall_ns
}

bool WorkerPool::InFuture(std::int64_t t_ns, std::int64_t receive_wall_ns) {
  const std::int64_t skew_ns = options_.max_future_skew_ns;
  // Compared as t > now first: the difference of two arbitrary int64 could overflow.
  const bool ahead_of_receive = t_ns > receive_wall_ns && t_ns - receive_wall_ns > skew_ns;
  // The reference is never behind the receive clock, so a sample within the skew of it is not
  // in the future: the steady clock is read only to sample the offset (every 64th) and for a
  // sample the receive clock alone would refuse.
  if (!ahead_of_receive && (future_checks_++ & 63) != 0) return false;
  const std::int64_t now_ns = FutureCheckNowNs(receive_wall_ns);
  return t_ns > now_ns && t_ns - now_ns > skew_ns;
}

void WorkerPool::NoteIngestRefusal(std::uint32_t index) {
  if (handed_[index] || options_.channel_expiry_ns == 0) return;
  unhanded_activity_ns_[index] = clock_->SteadyNs();
  if (!unhanded_listed_[index]) {
    unhanded_listed_[index] = true;
    unhanded_.push_back(index);  // reserved for max_channels, listed once: never allocates
  }
}

void WorkerPool::ExpireUnhanded(std::int64_t now_ns) {
  const std::int64_t expiry_ns = options_.channel_expiry_ns;
  // As often as a worker looks for its idle channels (Worker::Run).
  if (now_ns - unhanded_checked_ns_ <
      std::clamp<std::int64_t>(expiry_ns / 4, 1'000'000, 1'000'000'000)) {
    return;
  }
  unhanded_checked_ns_ = now_ns;
  std::size_t keep = 0;
  for (const std::uint32_t idx : unhanded_) {
    if (handed_[idx]) {
      unhanded_listed_[idx] = false;  // a worker has it now, and expires it when idle
    } else if (now_ns - unhanded_activity_ns_[idx] >= expiry_ns) {
      // Nothing of it was ever enqueued: no message in flight, no worker state to retire.
      unhanded_listed_[idx] = false;
      FreeSlot(idx);
    } else {
      unhanded_[keep++] = idx;
    }
  }
  unhanded_.resize(keep);  // shrinking: never allocates
}

bool WorkerPool::QuotaAdmits(std::string_view channel_id, std::uint32_t* sensor) {
  const std::string_view sensor_id = core::SensorIdOf(channel_id, options_.sensor_map);
  const ChannelRegistry::Lookup s = sensors_->FindOrInsert(sensor_id);
  // No sensor slot (more sensors than channels: impossible while the channel table has room) or
  // an invalid id: the channel lookup decides (channel limit, invalid id).
  if (s.index == ChannelRegistry::kNone) return true;
  if (sensor_slots_[s.index] < options_.max_channels_per_sensor) {
    *sensor = s.index;
    return true;
  }
  if (!sensor_quota_logged_[s.index]) {
    sensor_quota_logged_[s.index] = true;
    if (options_.on_sensor_quota) options_.on_sensor_quota(sensor_id);
  }
  return false;
}

}  // namespace goniobias::service
