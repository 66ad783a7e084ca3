// The service's output: writers of BiasEstimates, ChannelStatus and ServiceStatus (RELIABLE,
// TRANSIENT_LOCAL, KEEP_LAST 1 per channel, from the XML profiles), with the configured ownership;
// with passes on, SensorBiasEstimates (KEEP_LAST kSensorHistoryDepth per sensor) and
// PassBiasEstimates (KEEP_LAST kPassHistoryDepth per channel: a late joiner gets each channel's
// latest passes).
//
// Threads: every Write* is thread-safe; writes are serialised per writer by a mutex (one
// generated PubSubType is not safe for concurrent key computation, docs/fastdds.md). They run at
// the estimate and status cadence, never per sample. Write* never throw: they return false and
// count. Errors: the constructor throws std::runtime_error naming the entity that failed.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "dds/participant.h"
#include "dds/records.h"
#include "goniobias/core/estimator.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

// Names one run of the service on every estimate it publishes, so that a consumer can order
// estimates across restarts (estimate_seq starts over at 1 in each instance; docs/service.md,
// "Ordering").
struct ServiceInstance {
  std::uint64_t id = 0;          // random, non-zero
  std::int64_t start_t_ns = 0;   // wall clock when the instance started
  static ServiceInstance New();  // a fresh random id, started now
};

struct EstimatePublisherOptions {
  EstimateTopics topics;
  std::uint32_t max_channels = 1024;  // instances of the per-channel writers
  OwnershipOptions ownership;
  ServiceInstance instance;   // id 0: ServiceInstance::New() when the publisher is made
  bool passes = false;        // create the sensor and pass writers
  bool compensation = false;  // create the CorrectedAngleSamples writer
};

// Passes of one channel a PassBiasEstimates writer keeps for late joiners.
inline constexpr std::int32_t kPassHistoryDepth = 8;
// Estimates of one sensor the SensorBiasEstimates writer keeps. Every one is a state a consumer
// must see (one per finished pass), not a latest value that supersedes the last: a KEEP_LAST
// writer drops its oldest sample of the instance at the next write whether or not every reader
// acknowledged it, and a sample lost on the wire is then never repaired. A sensor writes in bursts
// (at the drain one estimate per channel with an open pass, within a millisecond), while a repair
// over a lossy link takes a heartbeat (50 ms) and a round trip: at depth 1, 10-13 of 72 estimates
// never reached a monitor across 5 % loss and 50 ms jitter (DdsNetemSensors.*, six channels per
// sensor; docs/fastdds.md §5). 16 holds the drain of a sensor of 16 channels with nothing
// acknowledged yet; a late joiner receives up to 16 per sensor, in order, the latest last. A
// reader that must see every estimate is as deep (MonitorReader).
inline constexpr std::int32_t kSensorHistoryDepth = 16;
// Corrected batches of one channel the CorrectedAngleSamples writer holds (best effort: a write
// goes out at once; the history only has to hold what one write() is sending).
inline constexpr std::int32_t kCorrectedHistoryDepth = 4;

class EstimatePublisher {
 public:
  struct Counters {
    std::uint64_t write_failures = 0;  // write() returned an error, any of the three writers
    std::uint64_t estimates_written = 0;
    std::uint64_t sensor_estimates_written = 0, pass_estimates_written = 0;
    // CorrectedAngleSamples, in samples (not messages): written, and refused by write() (those
    // are lost: the stream is best effort and is never retried).
    std::uint64_t corrected_samples_written = 0, corrected_samples_failed = 0;
    std::uint64_t corrected_messages_written = 0;
  };

  // `participant` must outlive this object.
  EstimatePublisher(Participant& participant, const EstimatePublisherOptions& options);
  ~EstimatePublisher();
  EstimatePublisher(const EstimatePublisher&) = delete;
  EstimatePublisher& operator=(const EstimatePublisher&) = delete;

  // Publishes core's estimate under the wire's rules (dds/wire.h: never NaN; a status claiming
  // numbers it does not have goes out as fit_diverged). published_t_ns: wall clock, ns.
  bool WriteEstimate(std::string_view channel_id, const core::BiasEstimate& e,
                     std::uint64_t estimate_seq, std::int64_t published_t_ns);
  bool WriteChannelStatus(const ChannelStatusRecord& r);
  bool WriteServiceStatus(const ServiceStatusRecord& r);
  // Unregisters the channel's instance on the estimate and channel-status writers: their last
  // samples leave the writers' history (consumers see the instance NOT_ALIVE_NO_WRITERS). For
  // expired channels only once the writers' instance room is needed (StatusPublisher). Any
  // thread. A writer that never wrote the instance refuses, harmlessly (a channel without
  // estimates): the results are not counted.
  void Forget(std::string_view channel_id);
  // Only with options.passes (otherwise false, not counted).
  bool WriteSensorEstimate(std::string_view sensor_id, const core::SensorEstimate& e,
                           std::uint64_t estimate_seq, std::int64_t published_t_ns);
  // The same for a record built by the caller (the two-sensor fields set).
  bool WriteSensorEstimate(const SensorEstimateRecord& r);
  bool WritePassEstimate(std::string_view channel_id, std::string_view sensor_id,
                         const core::PassEstimate& p, std::int64_t published_t_ns);

  // Only with options.compensation (otherwise false, not counted). Called by the workers, one
  // message per call (at most kBatchMaxSamples samples; the caller passes at most
  // kMaxCorrectedBatch). BEST_EFFORT: never blocks on a slow reader.
  bool WriteCorrectedSamples(std::string_view channel_id, std::string_view sensor_id,
                             std::span<const CorrectedSample> samples);

  // Blocks until every writer had its samples acknowledged by every matched reader, or the
  // timeout (milliseconds, shared by the three writers).
  void Flush(std::int64_t timeout_ms);

  Counters counters() const;  // any thread
  const ServiceInstance& instance() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace goniobias::service
