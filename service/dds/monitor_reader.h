// A consumer of the service's output: readers of BiasEstimates, ChannelStatus, ServiceStatus,
// SensorBiasEstimates and PassBiasEstimates (TRANSIENT_LOCAL: a late joiner receives the latest
// sample of every instance, the latest kSensorHistoryDepth estimates of every sensor and
// kPassHistoryDepth passes of every channel), polled.
//
// Consumer-side order: with order_estimates an estimate is delivered only when it is newer than
// the last delivered one of its channel by the rule of dds/estimate_order.h (the same service
// instance: estimate_seq; a restarted one: always; an overlapping replica: t_ns); the rest is
// counted. During an ownership fail-over or take-over the new owner's first estimate can be older
// than the old owner's last (docs/service.md), and Fast DDS 2.9 refuses DESTINATION_ORDER
// BY_SOURCE_TIMESTAMP.
//
// Threads: Take* from one thread at a time; counters() and WaitEstimateWritersMatched from any.
// Errors: the constructor throws std::runtime_error naming the entity that failed.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>

#include "dds/participant.h"
#include "dds/records.h"

namespace goniobias::service {

struct MonitorReaderOptions {
  EstimateTopics topics;
  std::uint32_t max_channels = 1024;  // instances the per-channel readers hold
  bool exclusive_ownership = false;   // must match the writers' ownership kind
  bool order_estimates = true;
  // Also read CorrectedAngleSamples (BEST_EFFORT, VOLATILE: only what is published after the
  // reader matched). Off by default: it is a stream as heavy as the service's input.
  bool corrected = false;
};

class MonitorReader {
 public:
  struct Counters {
    std::uint64_t estimates_out_of_order = 0;  // dropped: not newer (see above)
    std::uint32_t estimate_writers_matched = 0;
    std::uint32_t corrected_writers_matched = 0;  // with options.corrected
  };

  // `participant` must outlive this object.
  MonitorReader(Participant& participant, const MonitorReaderOptions& options);
  ~MonitorReader();
  MonitorReader(const MonitorReader&) = delete;
  MonitorReader& operator=(const MonitorReader&) = delete;

  // Each takes everything available and calls `sink` once per record; returns how many.
  // Records carry the publishing participant's GUID prefix (publisher).
  std::size_t TakeEstimates(const std::function<void(const EstimateRecord&)>& sink);
  std::size_t TakeChannelStatus(const std::function<void(const ChannelStatusRecord&)>& sink);
  std::size_t TakeServiceStatus(const std::function<void(const ServiceStatusRecord&)>& sink);
  std::size_t TakeSensorEstimates(const std::function<void(const SensorEstimateRecord&)>& sink);
  std::size_t TakePassEstimates(const std::function<void(const PassEstimateRecord&)>& sink);
  // One record per corrected sample (0 without options.corrected).
  std::size_t TakeCorrectedSamples(const std::function<void(const CorrectedSampleRecord&)>& sink);

  // Waits (condition, not sleep) until `n` estimate writers matched, or the timeout.
  bool WaitEstimateWritersMatched(std::uint32_t n, std::int64_t timeout_ms);

  Counters counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace goniobias::service
