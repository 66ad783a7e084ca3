// Prometheus text of `serve` (see metrics.h).
#include "app/metrics.h"

#include <sstream>

namespace goniobias::service {

namespace {
void Head(std::ostream& os, const char* name, const char* type, const char* help) {
  os << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}
}  // namespace

void AppendSampleAccounting(const PoolTotals& t, std::ostream& os) {
  auto head = [&](const char* name, const char* type, const char* help) {
    Head(os, name, type, help);
  };
  head("goniobias_samples_received_total", "counter",
       "samples received: accepted plus every refusal, those before any channel state included");
  os << "goniobias_samples_received_total " << t.received << '\n';
  head("goniobias_samples_accepted_total", "counter", "samples stored in a channel window");
  os << "goniobias_samples_accepted_total " << t.accepted << '\n';
  head("goniobias_samples_rejected_total", "counter", "samples refused, by reason");
  for (std::size_t r = 0; r < kRejectReasonCount; ++r) {
    os << "goniobias_samples_rejected_total{reason=\"" << ToString(static_cast<RejectReason>(r))
       << "\"} " << t.rejected[r] << '\n';
  }
  os << "goniobias_samples_rejected_total{reason=\"channel_limit\"} " << t.rejected_channel_limit
     << '\n';
  os << "goniobias_samples_rejected_total{reason=\"invalid_channel_id\"} "
     << t.rejected_invalid_channel_id << '\n';
  os << "goniobias_samples_rejected_total{reason=\"sensor_quota\"} " << t.rejected_sensor_quota
     << '\n';
  // Secure profile: samples of a channel whose sensor the writer is not permitted for, refused
  // by the ingest before any channel state (dds/sample_ingest.h).
  os << "goniobias_samples_rejected_total{reason=\"sensor_not_permitted\"} "
     << t.rejected_sensor_not_permitted << '\n';
}

std::string PrometheusText(const MetricsSources& m, bool shutting_down) {
  const WorkerPool& pool = m.pool;
  const SampleIngest::Counters in = m.ingest.counters();
  const PoolTotals t = SumPoolCounters(pool, in.samples_sensor_not_permitted);
  const EstimatePublisher::Counters out = m.publisher.counters();
  std::ostringstream os;
  auto head = [&](const char* name, const char* type, const char* help) {
    Head(os, name, type, help);
  };
  // One sample per worker, labelled worker="w".
  auto per_worker = [&](const char* name, auto value) {
    for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
      os << name << "{worker=\"" << w << "\"} " << value(w) << '\n';
    }
  };
  head("goniobias_up", "gauge", "1 while serving, 0 while shutting down");
  os << "goniobias_up " << (shutting_down ? 0 : 1) << '\n';
  head("goniobias_channels_active", "gauge", "channels holding a slot");
  os << "goniobias_channels_active " << t.channels_live << '\n';
  head("goniobias_channels_expired_total", "counter",
       "channels whose slot was freed after pool.channel_expiry_s without a sample");
  os << "goniobias_channels_expired_total " << t.channels_expired << '\n';
  head("goniobias_channels_max", "gauge", "configured max_channels");
  os << "goniobias_channels_max " << pool.registry().capacity() << '\n';
  AppendSampleAccounting(t, os);
  head("goniobias_timeline_resets_total", "counter",
       "channel windows restarted on a publisher's new timeline (clock reset, replay)");
  os << "goniobias_timeline_resets_total " << t.timeline_resets << '\n';
  head("goniobias_channels_failed", "gauge",
       "channels stopped by an exception in their processing (ChannelStatus.error says why)");
  os << "goniobias_channels_failed " << t.channels_failed << '\n';
  head("goniobias_samples_other_shard_total", "counter",
       "samples of channels another shard owns (not refusals: dropped before any channel state)");
  os << "goniobias_samples_other_shard_total " << m.shard.other_shard_samples() << '\n';
  head("goniobias_shard_index", "gauge", "this instance's shard (shard.index)");
  os << "goniobias_shard_index " << m.shard.index() << '\n';
  head("goniobias_shards", "gauge", "number of shards (shard.count)");
  os << "goniobias_shards " << m.shard.count() << '\n';
  head("goniobias_ownership_strength", "gauge", "OWNERSHIP_STRENGTH of the estimate writers");
  os << "goniobias_ownership_strength " << m.ownership_strength << '\n';
  head("goniobias_estimates_held_warmup_total", "counter",
       "estimates not published because the channel's window was warming up");
  os << "goniobias_estimates_held_warmup_total " << m.sink.held() << '\n';
  head("goniobias_estimates_total", "counter", "estimates computed");
  os << "goniobias_estimates_total " << t.estimates << '\n';
  head("goniobias_estimates_published_total", "counter", "estimates written to DDS");
  os << "goniobias_estimates_published_total " << out.estimates_written << '\n';
  head("goniobias_estimates_deferred_total", "counter",
       "estimates run later than due because the worker drained samples first (overload: the "
       "channel's estimate cadence stretched instead of samples being dropped)");
  std::uint64_t deferred = 0;
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    deferred += pool.worker_counters(w).estimates_deferred.load(std::memory_order_relaxed);
  }
  os << "goniobias_estimates_deferred_total " << deferred << '\n';
  std::uint64_t passes = 0, sensor_updates = 0, corrected = 0;
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    passes += pool.worker_counters(w).passes.load(std::memory_order_relaxed);
    sensor_updates += pool.worker_counters(w).sensor_estimates.load(std::memory_order_relaxed);
    corrected += pool.worker_counters(w).corrected_samples.load(std::memory_order_relaxed);
  }
  head("goniobias_passes_total", "counter", "finished passes estimated (docs/sensors.md)");
  os << "goniobias_passes_total " << passes << '\n';
  head("goniobias_pass_estimates_published_total", "counter", "pass estimates written to DDS");
  os << "goniobias_pass_estimates_published_total " << out.pass_estimates_written << '\n';
  head("goniobias_sensor_updates_total", "counter",
       "sensor estimates updated from a finished pass (every channel of a sensor on one worker)");
  os << "goniobias_sensor_updates_total " << sensor_updates << '\n';
  head("goniobias_sensor_estimates_published_total", "counter", "sensor estimates written to DDS");
  os << "goniobias_sensor_estimates_published_total " << out.sensor_estimates_written << '\n';
  head("goniobias_corrected_samples_total", "counter",
       "accepted samples corrected by the workers (compensation.enabled)");
  os << "goniobias_corrected_samples_total " << corrected << '\n';
  head("goniobias_corrected_samples_published_total", "counter",
       "corrected samples written to CorrectedAngleSamples");
  os << "goniobias_corrected_samples_published_total " << out.corrected_samples_written << '\n';
  head("goniobias_corrected_samples_failed_total", "counter",
       "corrected samples DDS refused to write (lost: best effort, never retried)");
  os << "goniobias_corrected_samples_failed_total " << out.corrected_samples_failed << '\n';
  head("goniobias_corrected_messages_published_total", "counter",
       "CorrectedAngleSamples messages written (one per channel per worker round)");
  os << "goniobias_corrected_messages_published_total " << out.corrected_messages_written << '\n';
  head("goniobias_estimates_pending", "gauge", "channels due for an estimate, waiting (a worker)");
  per_worker("goniobias_estimates_pending", [&](std::uint32_t w) {
    return pool.worker_counters(w).estimates_pending.load(std::memory_order_relaxed);
  });
  head("goniobias_queue_depth", "gauge", "messages waiting in a worker queue (approximate)");
  per_worker("goniobias_queue_depth", [&](std::uint32_t w) { return pool.queue_depth(w); });
  head("goniobias_queue_capacity", "gauge", "capacity of each worker queue");
  os << "goniobias_queue_capacity " << pool.options().queue_capacity << '\n';
  head("goniobias_worker_processed_total", "counter", "messages processed by a worker");
  per_worker("goniobias_worker_processed_total", [&](std::uint32_t w) {
    return pool.worker_counters(w).processed.load(std::memory_order_relaxed);
  });
  head("goniobias_worker_busy_seconds_total", "counter", "time a worker spent processing");
  per_worker("goniobias_worker_busy_seconds_total", [&](std::uint32_t w) {
    return static_cast<double>(pool.worker_counters(w).busy_ns.load(std::memory_order_relaxed)) *
           1e-9;
  });
  head("goniobias_worker_channels", "gauge", "channels owned by a worker");
  per_worker("goniobias_worker_channels", [&](std::uint32_t w) {
    return pool.worker_counters(w).channels.load(std::memory_order_relaxed);
  });
  head("goniobias_worker_errors_total", "counter",
       "exceptions that stopped a worker (its channels are no longer estimated)");
  per_worker("goniobias_worker_errors_total", [&](std::uint32_t w) {
    return pool.worker_counters(w).errors.load(std::memory_order_relaxed);
  });
  head("goniobias_channel_errors_total", "counter",
       "channels failed by an exception in their processing (the worker goes on)");
  per_worker("goniobias_channel_errors_total", [&](std::uint32_t w) {
    return pool.worker_counters(w).channel_errors.load(std::memory_order_relaxed);
  });
  head("goniobias_dds_samples_lost_total", "counter", "samples DDS reported lost before us");
  os << "goniobias_dds_samples_lost_total " << in.samples_lost << '\n';
  head("goniobias_dds_samples_rejected_total", "counter",
       "samples the DDS reader refused (resource limits)");
  os << "goniobias_dds_samples_rejected_total " << in.samples_rejected << '\n';
  head("goniobias_dds_write_failures_total", "counter", "DDS write() calls that failed");
  os << "goniobias_dds_write_failures_total " << out.write_failures + m.sink.failures() << '\n';
  if (m.participant != nullptr) {
    head("goniobias_dds_secure", "gauge", "1 when the DDS Security profile is on");
    os << "goniobias_dds_secure " << (m.participant->secure() ? 1 : 0) << '\n';
    head("goniobias_dds_participants_unauthorized_total", "counter",
         "failed DDS Security authentications of remote participants (each handshake attempt; "
         "a refused peer retries about once a second)");
    os << "goniobias_dds_participants_unauthorized_total "
       << m.participant->participants_unauthorized() << '\n';
  }
  if (m.joint != nullptr) {
    const JointTrackCounters& j = m.joint->counters();
    const auto counter = [&](const char* name, const char* help,
                             const std::atomic<std::uint64_t>& a) {
      head(name, "counter", help);
      os << name << ' ' << a.load(std::memory_order_relaxed) << '\n';
    };
    counter("goniobias_joint_passes_received_total",
            "closed passes of station channels handed to the joint-track stage", j.passes_received);
    counter("goniobias_joint_passes_dropped_total",
            "closed passes the joint-track stage refused (inbox full or stopped)",
            j.passes_dropped);
    counter("goniobias_joint_passes_truncated_total",
            "closed passes longer than station.max_pass_samples: not joint-fitted",
            j.passes_truncated);
    counter("goniobias_joint_fits_run_total",
            "two-sensor fits of overlapping passes of one target, any outcome", j.fits_run);
    counter("goniobias_joint_fits_ok_total", "two-sensor fits with status ok", j.fits_ok);
    counter("goniobias_joint_fits_refused_total",
            "two-sensor fits not ok (chi-square, geometry, fit error): published, never used",
            j.fits_refused);
  }
  if (m.store != nullptr) {
    head("goniobias_store_writes_total", "counter",
         "finished passes recorded in the sensor store with their sensor estimate");
    os << "goniobias_store_writes_total " << m.store->writes() << '\n';
    head("goniobias_store_write_failures_total", "counter",
         "sensor estimates published but not stored (SQLite refused the write; logged)");
    os << "goniobias_store_write_failures_total " << m.store->write_failures() << '\n';
  }
  head("goniobias_dds_sample_writers_matched", "gauge", "sample publishers matched");
  os << "goniobias_dds_sample_writers_matched " << in.sample_writers_matched << '\n';
  return os.str();
}

}  // namespace goniobias::service
