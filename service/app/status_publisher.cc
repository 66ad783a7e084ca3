// Status publication of `serve` (see status_publisher.h).
#include "app/status_publisher.h"

#include <atomic>
#include <utility>

#include "common/clock.h"

namespace goniobias::service {

StatusPublisher::StatusPublisher(std::string service_name, std::int64_t stale_after_ms,
                                 const WorkerPool& pool, EstimatePublisher& publisher,
                                 const SampleIngest* ingest)
    : ingest_(ingest),
      service_name_(std::move(service_name)),
      stale_ns_(stale_after_ms * 1'000'000),
      pool_(pool),
      clock_(pool.clock()),
      publisher_(publisher),
      last_(pool.registry().capacity()),
      activity_(pool.registry().capacity()),
      last_look_steady_ns_(clock_.SteadyNs()),
      retain_expired_(pool.registry().capacity() + 256) {}

void StatusPublisher::Expired(Snapshot& s) {
  expired_.push_back(std::move(s.channel_id));
  s = Snapshot{};
  while (expired_.size() > retain_expired_) {
    publisher_.Forget(expired_.front());
    expired_.pop_front();
  }
}

bool StatusPublisher::Stale(Activity& a, std::uint32_t generation, std::uint64_t received,
                            std::int64_t receive_wall_ns, std::int64_t wall_now_ns,
                            std::int64_t steady_now_ns, std::int64_t since_last_look_ns) const {
  if (!a.valid || a.generation != generation || a.received != received) {
    // The latest receipt is new to this look, so it happened since the previous one; its wall
    // age says when. An age outside that span crossed a wall step (or raced the ingest thread's
    // two stores): the previous look is then the earliest the receipt can have been.
    const std::int64_t age_ns = wall_now_ns - receive_wall_ns;
    const bool age_fits = age_ns >= 0 && age_ns <= since_last_look_ns;
    a.valid = true;
    a.generation = generation;
    a.received = received;
    a.receipt_steady_ns = steady_now_ns - (age_fits ? age_ns : since_last_look_ns);
  }
  return received == 0 || steady_now_ns - a.receipt_steady_ns > stale_ns_;
}

void StatusPublisher::PublishChannels(bool force) {
  const std::int64_t now = clock_.WallNs();
  const std::int64_t steady_now_ns = clock_.SteadyNs();
  const std::int64_t since_last_look_ns = steady_now_ns - last_look_steady_ns_;
  last_look_steady_ns_ = steady_now_ns;
  const std::uint32_t n = pool_.registry().size();
  for (std::uint32_t i = 0; i < n; ++i) {
    // A slot may be freed and reused under us (channel expiry): copy the id with its
    // generation, read the counters, and drop the record if the generation moved meanwhile.
    ChannelIdCopy id;
    const bool live = pool_.registry().CopyId(i, &id);
    if (last_[i].valid && (!live || last_[i].generation != id.generation)) Expired(last_[i]);
    if (!live) continue;  // free slot
    const ChannelCounters& c = pool_.channel_counters(i);
    auto rejected = [&](RejectReason why) {
      return c.rejected[static_cast<std::size_t>(why)].load(std::memory_order_acquire);
    };
    ChannelStatusRecord r;
    r.channel_id = std::string(id.view());
    r.published_t_ns = now;
    r.samples_received = c.received.load(std::memory_order_acquire);
    r.samples_accepted = c.accepted.load(std::memory_order_acquire);
    // The wire has no "other" reason: a refusal code core added later counts as non_finite.
    r.rejected.non_finite = rejected(RejectReason::kNonFinite) + rejected(RejectReason::kOther);
    r.rejected.beta_out_of_range = rejected(RejectReason::kBetaOutOfRange);
    r.rejected.invalid_sigma = rejected(RejectReason::kInvalidSigma);
    r.rejected.time_backwards = rejected(RejectReason::kTimeBackwards);
    r.rejected.duplicate_seq = rejected(RejectReason::kDuplicateSeq);
    r.rejected.queue_overflow = rejected(RejectReason::kQueueOverflow);
    r.estimates_published = c.estimates.load(std::memory_order_acquire);
    r.last_sample_t_ns = c.last_sample_t_ns.load(std::memory_order_acquire);
    r.last_receive_t_ns = c.last_receive_wall_ns.load(std::memory_order_acquire);
    const std::uint8_t status = c.last_estimate_status.load(std::memory_order_acquire);
    if (status != 0xFF) r.last_estimate_status = static_cast<core::EstimateStatus>(status);
    r.worker = pool_.WorkerOf(i);
    r.seq_gaps = c.seq_gaps.load(std::memory_order_acquire);
    r.rejected.time_in_future = rejected(RejectReason::kTimeInFuture);
    r.rejected.sigma_out_of_bounds = rejected(RejectReason::kSigmaOutOfBounds);
    r.rejected.alpha_out_of_range = rejected(RejectReason::kAlphaOutOfRange);
    r.rejected.channel_error = rejected(RejectReason::kChannelError);
    r.rejected.out_of_order = rejected(RejectReason::kOutOfOrder);
    r.rejected.worker_stopped = rejected(RejectReason::kWorkerStopped);
    r.rejected.time_out_of_range = rejected(RejectReason::kTimeOutOfRange);
    r.seq_reordered = c.seq_reordered.load(std::memory_order_acquire);
    r.timeline_resets = c.timeline_resets.load(std::memory_order_acquire);
    r.estimates_deferred = c.estimates_deferred.load(std::memory_order_acquire);
    if (c.failed.load(std::memory_order_acquire)) r.error = c.failure;  // written before the flag
    std::uint64_t rejected_total = 0;
    for (const auto& x : c.rejected) rejected_total += x.load(std::memory_order_acquire);
    // Acquire loads pair with the release stores that zero a freed slot's counters
    // (WorkerPool::FreeSlot): a counter read as zeroed implies the generation below has moved.
    if (pool_.registry().generation(i) != id.generation) continue;
    r.stale = Stale(activity_[i], id.generation, r.samples_received, r.last_receive_t_ns, now,
                    steady_now_ns, since_last_look_ns);
    Snapshot& s = last_[i];
    if (!force && s.valid && s.generation == id.generation && s.received == r.samples_received &&
        s.rejected == rejected_total && s.estimates == r.estimates_published &&
        s.stale == r.stale && s.timeline_resets == r.timeline_resets &&
        s.failed == !r.error.empty()) {
      continue;
    }
    if (publisher_.WriteChannelStatus(r)) {
      s.valid = true;
      s.generation = id.generation;
      s.received = r.samples_received;
      s.rejected = rejected_total;
      s.estimates = r.estimates_published;
      s.timeline_resets = r.timeline_resets;
      s.stale = r.stale;
      s.failed = !r.error.empty();
      if (s.channel_id != r.channel_id) s.channel_id = r.channel_id;
    }
  }
}

void SetServiceTotals(const PoolTotals& t, ServiceStatusRecord* r) {
  r->channels_active = t.channels_live;
  r->channels_expired = t.channels_expired;
  r->rejected_sensor_not_permitted = t.rejected_sensor_not_permitted;
  // One identity for the whole service, summed in one place (PoolTotals).
  r->samples_received = t.received;
  r->samples_accepted = t.accepted;
  r->samples_rejected = t.rejected_all;
  r->rejected_channel_limit = t.rejected_channel_limit;
  r->rejected_invalid_channel_id = t.rejected_invalid_channel_id;
  r->rejected_sensor_quota = t.rejected_sensor_quota;
  r->estimates_published = t.estimates;
}

void StatusPublisher::PublishService(bool shutting_down) {
  SampleIngest::Counters in;
  if (ingest_ != nullptr) in = ingest_->counters();
  ServiceStatusRecord r;
  SetServiceTotals(SumPoolCounters(pool_, in.samples_sensor_not_permitted), &r);
  r.service_name = service_name_;
  r.published_t_ns = clock_.WallNs();
  r.max_channels = pool_.registry().capacity();
  r.shutting_down = shutting_down;
  r.dds_samples_lost = in.samples_lost;
  r.dds_samples_rejected = in.samples_rejected;
  publisher_.WriteServiceStatus(r);
}

}  // namespace goniobias::service
