// Estimate and status publication (see estimate_publisher.h).
#include "dds/estimate_publisher.h"

#include <atomic>
#include <mutex>
#include <random>

#include "common/clock.h"
#include "dds/endpoints.h"
#include "dds/wire.h"

namespace goniobias::service {

struct EstimatePublisher::Impl {
  explicit Impl(Participant& p) : e(p.entities()) {}

  // Writes `w` with `writer` under `mutex`; counts the outcome.
  template <typename Wire>
  bool Write(fdds::DataWriter* writer, std::mutex& mutex, Wire* w) {
    std::lock_guard<std::mutex> lock(mutex);
    if (writer->write(w)) return true;
    write_failures.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  Participant::Entities& e;
  // Logs consumers that do not match for a QoS reason (a SHARED writer and an EXCLUSIVE reader):
  // the commonest reason a consumer sees no estimates. Outlives the writers (declared first).
  endpoints::QosMismatchLogger qos_mismatch_logger;
  fdds::DataWriter* estimate_writer = nullptr;
  fdds::DataWriter* channel_status_writer = nullptr;
  fdds::DataWriter* service_status_writer = nullptr;
  fdds::DataWriter* sensor_writer = nullptr;  // null unless options.passes
  fdds::DataWriter* pass_writer = nullptr;
  fdds::DataWriter* corrected_writer = nullptr;  // null unless options.compensation
  std::mutex estimate_mutex;
  std::mutex sensor_mutex, pass_mutex;
  std::mutex status_mutex;  // both status writers: the status cadence is one thread anyway
  std::atomic<std::uint64_t> write_failures{0}, estimates_written{0};
  ServiceInstance instance;
  std::atomic<std::uint64_t> sensor_estimates_written{0}, pass_estimates_written{0};
  // The corrected batch is built under the writer's mutex into one message kept here, so that its
  // sequence storage is reused instead of allocated per message.
  std::mutex corrected_mutex;
  wire::idl::CorrectedAngleSampleBatch corrected_message;
  std::atomic<std::uint64_t> corrected_written{0}, corrected_failed{0}, corrected_messages{0};
};

ServiceInstance ServiceInstance::New() {
  std::random_device rd;
  ServiceInstance s;
  // Two 32-bit draws: random_device yields unsigned int. 0 is kept for "not set".
  while (s.id == 0) s.id = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  s.start_t_ns = WallNs();
  return s;
}

EstimatePublisher::EstimatePublisher(Participant& participant,
                                     const EstimatePublisherOptions& options)
    : impl_(std::make_unique<Impl>(participant)) {
  Impl& d = *impl_;
  d.instance = options.instance.id != 0 ? options.instance : ServiceInstance::New();
  // Headroom beyond max_channels: expired channels keep their last estimate and status published
  // while new channels take their slots (StatusPublisher unregisters the oldest beyond it).
  const std::int32_t channels = endpoints::Instances(options.max_channels, true);
  auto make = [&](const std::string& topic, const fdds::TypeSupport& type, const char* profile,
                  std::int32_t instances, std::int32_t depth = 1) {
    fdds::DataWriterQos qos = endpoints::WriterQos(d.e, profile, depth, instances);
    endpoints::ApplyOwnership(options.ownership, &qos);
    return endpoints::MakeWriter(d.e, d.e.Topic(topic, type), qos, &d.qos_mismatch_logger, topic);
  };
  try {
    d.estimate_writer =
        make(options.topics.estimates, d.e.estimate_type, "goniobias_estimates_writer", channels);
    d.channel_status_writer = make(options.topics.channel_status, d.e.channel_status_type,
                                   "goniobias_status_writer", channels);
    // One instance per service name; a few in case a process publishes under more than one.
    d.service_status_writer =
        make(options.topics.service_status, d.e.service_status_type, "goniobias_status_writer", 4);
    if (options.passes) {
      // A sensor has at least one channel: the channel bound bounds the sensors too.
      d.sensor_writer = make(options.topics.sensor_estimates, d.e.sensor_estimate_type,
                             "goniobias_sensors_writer", channels, kSensorHistoryDepth);
      d.pass_writer = make(options.topics.pass_estimates, d.e.pass_estimate_type,
                           "goniobias_passes_writer", channels, kPassHistoryDepth);
    }
    if (options.compensation) {
      // No ownership: a stream of samples, not a latest value a standby could take over.
      fdds::DataWriterQos qos =
          endpoints::WriterQos(d.e, "goniobias_corrected_writer", kCorrectedHistoryDepth, channels);
      endpoints::GrowBatchSlotsOnDemand(endpoints::kBatchSlotsPreallocated, &qos);
      d.corrected_writer = endpoints::MakeWriter(
          d.e, d.e.Topic(options.topics.corrected_samples, d.e.corrected_type), qos,
          &d.qos_mismatch_logger, options.topics.corrected_samples);
      d.corrected_message.samples().reserve(kMaxCorrectedBatch);
    }
  } catch (...) {
    endpoints::DeleteWriter(d.e, d.pass_writer);
    endpoints::DeleteWriter(d.e, d.sensor_writer);
    endpoints::DeleteWriter(d.e, d.service_status_writer);
    endpoints::DeleteWriter(d.e, d.channel_status_writer);
    endpoints::DeleteWriter(d.e, d.estimate_writer);
    throw;
  }
}

EstimatePublisher::~EstimatePublisher() {
  Impl& d = *impl_;
  endpoints::DeleteWriter(d.e, d.corrected_writer);
  endpoints::DeleteWriter(d.e, d.pass_writer);
  endpoints::DeleteWriter(d.e, d.sensor_writer);
  endpoints::DeleteWriter(d.e, d.service_status_writer);
  endpoints::DeleteWriter(d.e, d.channel_status_writer);
  endpoints::DeleteWriter(d.e, d.estimate_writer);
}

void EstimatePublisher::Forget(std::string_view channel_id) {
  Impl& d = *impl_;
  {
    wire::idl::BiasEstimate w;
    wire::ToWire(wire::ToRecord(channel_id, core::BiasEstimate{}, 0, 0), &w);
    std::lock_guard<std::mutex> lock(d.estimate_mutex);  // getKey is not reentrant
    (void)d.estimate_writer->unregister_instance(&w, fdds::HANDLE_NIL);
  }
  ChannelStatusRecord r;
  r.channel_id = std::string(channel_id);
  wire::idl::ChannelStatus w;
  wire::ToWire(r, &w);
  std::lock_guard<std::mutex> lock(d.status_mutex);
  (void)d.channel_status_writer->unregister_instance(&w, fdds::HANDLE_NIL);
}

bool EstimatePublisher::WriteEstimate(std::string_view channel_id, const core::BiasEstimate& e,
                                      std::uint64_t estimate_seq, std::int64_t published_t_ns) {
  Impl& d = *impl_;
  wire::idl::BiasEstimate w;
  EstimateRecord r = wire::ToRecord(channel_id, e, estimate_seq, published_t_ns);
  r.service_instance_id = d.instance.id;
  r.service_start_t_ns = d.instance.start_t_ns;
  wire::ToWire(r, &w);
  if (!d.Write(d.estimate_writer, d.estimate_mutex, &w)) return false;
  d.estimates_written.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool EstimatePublisher::WriteChannelStatus(const ChannelStatusRecord& r) {
  Impl& d = *impl_;
  wire::idl::ChannelStatus w;
  wire::ToWire(r, &w);
  return d.Write(d.channel_status_writer, d.status_mutex, &w);
}

bool EstimatePublisher::WriteServiceStatus(const ServiceStatusRecord& r) {
  Impl& d = *impl_;
  wire::idl::ServiceStatus w;
  wire::ToWire(r, &w);
  return d.Write(d.service_status_writer, d.status_mutex, &w);
}

bool EstimatePublisher::WriteSensorEstimate(std::string_view sensor_id,
                                            const core::SensorEstimate& e,
                                            std::uint64_t estimate_seq,
                                            std::int64_t published_t_ns) {
  return WriteSensorEstimate(wire::ToRecord(sensor_id, e, estimate_seq, published_t_ns));
}

bool EstimatePublisher::WriteSensorEstimate(const SensorEstimateRecord& r) {
  Impl& d = *impl_;
  if (d.sensor_writer == nullptr) return false;
  wire::idl::SensorBiasEstimate w;
  wire::ToWire(r, &w);
  if (!d.Write(d.sensor_writer, d.sensor_mutex, &w)) return false;
  d.sensor_estimates_written.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool EstimatePublisher::WritePassEstimate(std::string_view channel_id, std::string_view sensor_id,
                                          const core::PassEstimate& p,
                                          std::int64_t published_t_ns) {
  Impl& d = *impl_;
  if (d.pass_writer == nullptr) return false;
  wire::idl::PassBiasEstimate w;
  wire::ToWire(wire::ToRecord(channel_id, sensor_id, p, published_t_ns), &w);
  if (!d.Write(d.pass_writer, d.pass_mutex, &w)) return false;
  d.pass_estimates_written.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool EstimatePublisher::WriteCorrectedSamples(std::string_view channel_id,
                                              std::string_view sensor_id,
                                              std::span<const CorrectedSample> samples) {
  Impl& d = *impl_;
  if (d.corrected_writer == nullptr || samples.empty()) return false;
  std::lock_guard<std::mutex> lock(d.corrected_mutex);
  const std::size_t n = wire::ToWire(channel_id, sensor_id, samples, &d.corrected_message);
  // Beyond the IDL bound (never, with the pool's kMaxCorrectedBatch): counted as failed.
  const std::size_t dropped = samples.size() - n;
  if (!d.corrected_writer->write(&d.corrected_message)) {
    d.corrected_failed.fetch_add(samples.size(), std::memory_order_relaxed);
    d.write_failures.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  d.corrected_written.fetch_add(n, std::memory_order_relaxed);
  if (dropped > 0) d.corrected_failed.fetch_add(dropped, std::memory_order_relaxed);
  d.corrected_messages.fetch_add(1, std::memory_order_relaxed);
  return dropped == 0;
}

void EstimatePublisher::Flush(std::int64_t timeout_ms) {
  Impl& d = *impl_;
  const std::int64_t deadline = SteadyMs() + timeout_ms;
  for (fdds::DataWriter* w : {d.estimate_writer, d.channel_status_writer, d.service_status_writer,
                              d.sensor_writer, d.pass_writer}) {
    if (w == nullptr) continue;
    (void)w->wait_for_acknowledgments(endpoints::DurationMs(deadline - SteadyMs()));
  }
}

const ServiceInstance& EstimatePublisher::instance() const { return impl_->instance; }

EstimatePublisher::Counters EstimatePublisher::counters() const {
  Counters c;
  c.write_failures = impl_->write_failures.load(std::memory_order_relaxed);
  c.estimates_written = impl_->estimates_written.load(std::memory_order_relaxed);
  c.sensor_estimates_written = impl_->sensor_estimates_written.load(std::memory_order_relaxed);
  c.pass_estimates_written = impl_->pass_estimates_written.load(std::memory_order_relaxed);
  c.corrected_samples_written = impl_->corrected_written.load(std::memory_order_relaxed);
  c.corrected_samples_failed = impl_->corrected_failed.load(std::memory_order_relaxed);
  c.corrected_messages_written = impl_->corrected_messages.load(std::memory_order_relaxed);
  return c;
}

}  // namespace goniobias::service
