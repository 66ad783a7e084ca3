// Sample writing (see sample_writer.h).
#include "dds/sample_writer.h"

#include <atomic>
#include <mutex>

#include "common/clock.h"
#include "dds/endpoints.h"
#include "dds/wire.h"

namespace goniobias::service {

static_assert(SampleWriter::kMaxBatchSamples == wire::idl::kBatchMaxSamples,
              "SampleWriter::kMaxBatchSamples must equal the IDL's kBatchMaxSamples");

struct SampleWriter::Impl {
  explicit Impl(Participant& p) : e(p.entities()) {}

  bool Write(fdds::DataWriter* writer, void* w) {  // under `mutex`
    if (writer->write(w)) return true;
    write_failures.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  Participant::Entities& e;
  endpoints::MatchListener sample_matches, batch_matches;
  fdds::DataWriter* sample_writer = nullptr;
  fdds::DataWriter* batch_writer = nullptr;
  std::mutex mutex;  // both writers and the two wire objects
  wire::idl::AngleSample sample;
  wire::idl::AngleSampleBatch batch;
  std::atomic<std::uint64_t> write_failures{0};
};

SampleWriter::SampleWriter(Participant& participant, const SampleWriterOptions& options)
    : impl_(std::make_unique<Impl>(participant)) {
  Impl& d = *impl_;
  const std::int32_t channels = endpoints::Instances(options.max_channels, false);
  const bool history = options.history_depth > 0;
  const char* profile = history ? "goniobias_samples_writer_history" : "goniobias_samples_writer";
  const auto depth = static_cast<std::int32_t>(history ? options.history_depth : 1);
  try {
    d.sample_writer = endpoints::MakeWriter(d.e, d.e.Topic(options.topics.samples, d.e.sample_type),
                                            endpoints::WriterQos(d.e, profile, depth, channels),
                                            &d.sample_matches, options.topics.samples);
    fdds::DataWriterQos batch_qos = endpoints::WriterQos(d.e, profile, depth, channels);
    endpoints::GrowBatchSlotsOnDemand(endpoints::kBatchSlotsPreallocated, &batch_qos);
    d.batch_writer = endpoints::MakeWriter(d.e, d.e.Topic(options.topics.batches, d.e.batch_type),
                                           batch_qos, &d.batch_matches, options.topics.batches);
  } catch (...) {
    endpoints::DeleteWriter(d.e, d.sample_writer);
    throw;
  }
}

SampleWriter::~SampleWriter() {
  endpoints::DeleteWriter(impl_->e, impl_->batch_writer);
  endpoints::DeleteWriter(impl_->e, impl_->sample_writer);
}

bool SampleWriter::WriteSample(std::string_view channel_id, const InputSample& s) {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.mutex);
  wire::ToWire(channel_id, s, &d.sample);
  return d.Write(d.sample_writer, &d.sample);
}

bool SampleWriter::WriteBatch(std::string_view channel_id, std::span<const InputSample> samples) {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.mutex);
  wire::ToWire(channel_id, samples, &d.batch);
  return d.Write(d.batch_writer, &d.batch);
}

bool SampleWriter::WaitReadersMatched(std::uint32_t n, std::int64_t timeout_ms) {
  const std::int64_t deadline = SteadyMs() + timeout_ms;
  return impl_->sample_matches.WaitAtLeast(n, deadline) &&
         impl_->batch_matches.WaitAtLeast(n, deadline);
}

SampleWriter::Counters SampleWriter::counters() const {
  Counters c;
  c.write_failures = impl_->write_failures.load(std::memory_order_relaxed);
  c.sample_readers_matched = impl_->sample_matches.matched();
  return c;
}

}  // namespace goniobias::service
