// Monitor reading (see monitor_reader.h).
#include "dds/monitor_reader.h"

#include <atomic>
#include <string>
#include <vector>

#include "common/clock.h"
#include "dds/endpoints.h"
#include "dds/estimate_order.h"
#include "dds/estimate_publisher.h"
#include "dds/wire.h"

namespace goniobias::service {

struct MonitorReader::Impl {
  Impl(Participant& p, const MonitorReaderOptions& o) : e(p.entities()), opt(o) {}

  // Delivers `r` unless it is out of order for its channel (dds/estimate_order.h).
  bool InOrder(const EstimateRecord& r) {
    if (!opt.order_estimates) return true;
    if (order.Accept(r)) return true;
    out_of_order.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  Participant::Entities& e;
  const MonitorReaderOptions opt;
  endpoints::MatchListener estimate_matches;
  fdds::DataReader* estimate_reader = nullptr;
  fdds::DataReader* channel_status_reader = nullptr;
  fdds::DataReader* service_status_reader = nullptr;
  EstimateOrder order;  // per channel, what was delivered
  fdds::DataReader* sensor_reader = nullptr;
  fdds::DataReader* pass_reader = nullptr;
  endpoints::MatchListener corrected_matches;
  fdds::DataReader* corrected_reader = nullptr;  // null unless options.corrected
  std::vector<CorrectedSampleRecord> corrected_batch;
  std::atomic<std::uint64_t> out_of_order{0};
};

MonitorReader::MonitorReader(Participant& participant, const MonitorReaderOptions& options)
    : impl_(std::make_unique<Impl>(participant, options)) {
  Impl& d = *impl_;
  OwnershipOptions ownership;
  ownership.exclusive = options.exclusive_ownership;
  const std::int32_t channels = endpoints::Instances(options.max_channels, false);
  auto make = [&](const std::string& topic, const fdds::TypeSupport& type, std::int32_t depth,
                  std::int32_t instances, fdds::DataReaderListener* listener) {
    fdds::DataReaderQos qos =
        endpoints::ReaderQos(d.e, "goniobias_estimates_reader", depth, instances);
    endpoints::ApplyOwnership(ownership, &qos);
    return endpoints::MakeReader(d.e, d.e.Topic(topic, type), qos, listener, topic);
  };
  try {
    d.estimate_reader =
        make(options.topics.estimates, d.e.estimate_type, 4, channels, &d.estimate_matches);
    d.channel_status_reader =
        make(options.topics.channel_status, d.e.channel_status_type, 1, channels, nullptr);
    d.service_status_reader =
        make(options.topics.service_status, d.e.service_status_type, 1, 64, nullptr);
    // As deep as the writer: a burst of one sensor between two takes must not overwrite itself.
    d.sensor_reader = make(options.topics.sensor_estimates, d.e.sensor_estimate_type,
                           kSensorHistoryDepth, channels, nullptr);
    d.pass_reader = make(options.topics.pass_estimates, d.e.pass_estimate_type, kPassHistoryDepth,
                         channels, nullptr);
    if (options.corrected) {
      // Batches of a channel between two takes (the monitor takes every 20 ms).
      constexpr std::int32_t kCorrectedDepth = 64;
      fdds::DataReaderQos qos =
          endpoints::ReaderQos(d.e, "goniobias_corrected_reader", kCorrectedDepth, channels);
      endpoints::GrowBatchSlotsOnDemand(endpoints::kBatchSlotsPreallocated, &qos);
      d.corrected_reader = endpoints::MakeReader(
          d.e, d.e.Topic(options.topics.corrected_samples, d.e.corrected_type), qos,
          &d.corrected_matches, options.topics.corrected_samples);
    }
  } catch (...) {
    endpoints::DeleteReader(d.e, d.pass_reader);
    endpoints::DeleteReader(d.e, d.sensor_reader);
    endpoints::DeleteReader(d.e, d.service_status_reader);
    endpoints::DeleteReader(d.e, d.channel_status_reader);
    endpoints::DeleteReader(d.e, d.estimate_reader);
    throw;
  }
}

MonitorReader::~MonitorReader() {
  Impl& d = *impl_;
  endpoints::DeleteReader(d.e, d.corrected_reader);
  endpoints::DeleteReader(d.e, d.pass_reader);
  endpoints::DeleteReader(d.e, d.sensor_reader);
  endpoints::DeleteReader(d.e, d.service_status_reader);
  endpoints::DeleteReader(d.e, d.channel_status_reader);
  endpoints::DeleteReader(d.e, d.estimate_reader);
}

std::size_t MonitorReader::TakeEstimates(const std::function<void(const EstimateRecord&)>& sink) {
  Impl& d = *impl_;
  return endpoints::TakeLoaned<wire::idl::BiasEstimate>(
      d.estimate_reader, 1024, [&](const wire::idl::BiasEstimate& w, const fdds::SampleInfo& info) {
        EstimateRecord r = wire::FromWire(w);
        if (!d.InOrder(r)) return false;
        r.publisher = endpoints::PublisherOf(info);
        sink(r);
        return true;
      });
}

std::size_t MonitorReader::TakeChannelStatus(
    const std::function<void(const ChannelStatusRecord&)>& sink) {
  return endpoints::TakeLoaned<wire::idl::ChannelStatus>(
      impl_->channel_status_reader, 1024,
      [&](const wire::idl::ChannelStatus& w, const fdds::SampleInfo& info) {
        ChannelStatusRecord r = wire::FromWire(w);
        r.publisher = endpoints::PublisherOf(info);
        sink(r);
        return true;
      });
}

std::size_t MonitorReader::TakeServiceStatus(
    const std::function<void(const ServiceStatusRecord&)>& sink) {
  return endpoints::TakeLoaned<wire::idl::ServiceStatus>(
      impl_->service_status_reader, 64,
      [&](const wire::idl::ServiceStatus& w, const fdds::SampleInfo& info) {
        ServiceStatusRecord r = wire::FromWire(w);
        r.publisher = endpoints::PublisherOf(info);
        sink(r);
        return true;
      });
}

std::size_t MonitorReader::TakeSensorEstimates(
    const std::function<void(const SensorEstimateRecord&)>& sink) {
  return endpoints::TakeLoaned<wire::idl::SensorBiasEstimate>(
      impl_->sensor_reader, 1024,
      [&](const wire::idl::SensorBiasEstimate& w, const fdds::SampleInfo& info) {
        SensorEstimateRecord r = wire::FromWire(w);
        r.publisher = endpoints::PublisherOf(info);
        sink(r);
        return true;
      });
}

std::size_t MonitorReader::TakePassEstimates(
    const std::function<void(const PassEstimateRecord&)>& sink) {
  return endpoints::TakeLoaned<wire::idl::PassBiasEstimate>(
      impl_->pass_reader, 1024,
      [&](const wire::idl::PassBiasEstimate& w, const fdds::SampleInfo& info) {
        PassEstimateRecord r = wire::FromWire(w);
        r.publisher = endpoints::PublisherOf(info);
        sink(r);
        return true;
      });
}

std::size_t MonitorReader::TakeCorrectedSamples(
    const std::function<void(const CorrectedSampleRecord&)>& sink) {
  Impl& d = *impl_;
  if (d.corrected_reader == nullptr) return 0;
  std::size_t n = 0;
  endpoints::TakeLoaned<wire::idl::CorrectedAngleSampleBatch>(
      d.corrected_reader, 256,
      [&](const wire::idl::CorrectedAngleSampleBatch& w, const fdds::SampleInfo& info) {
        d.corrected_batch.clear();
        wire::FromWire(w, &d.corrected_batch);
        const std::string publisher = endpoints::PublisherOf(info);
        for (CorrectedSampleRecord& r : d.corrected_batch) {
          r.publisher = publisher;
          sink(r);
          ++n;
        }
        return true;
      });
  return n;
}

bool MonitorReader::WaitEstimateWritersMatched(std::uint32_t n, std::int64_t timeout_ms) {
  return impl_->estimate_matches.WaitAtLeast(n, SteadyMs() + timeout_ms);
}

MonitorReader::Counters MonitorReader::counters() const {
  Counters c;
  c.estimates_out_of_order = impl_->out_of_order.load(std::memory_order_relaxed);
  c.estimate_writers_matched = impl_->estimate_matches.matched();
  c.corrected_writers_matched = impl_->corrected_matches.matched();
  return c;
}

}  // namespace goniobias::service
