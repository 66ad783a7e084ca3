// Sample ingest (see sample_ingest.h).
#include "dds/sample_ingest.h"

#include <concurrentqueue/blockingconcurrentqueue.h>  // LightweightSemaphore (needs its macros)
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <sstream>
#include <stop_token>
#include <thread>

#include "config/security.h"
#include "dds/endpoints.h"
#include "dds/wire.h"

namespace goniobias::service {

using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;

// One listener for both readers: it counts, and either takes (started) or wakes WaitForData; a
// writer with incompatible QoS is logged (endpoints::QosMismatchLogger).
struct SampleIngest::Impl final : endpoints::QosMismatchLogger {
  Impl(Participant& p, const SampleIngestOptions& o) : e(p.entities()), opt(o) {}

  std::size_t TakeSamples(const SampleCallback& sink);
  std::size_t TakeAll(const SampleCallback& sink);  // under TakeSamples' guard
  // check_sensor: whether the writer of `info` may publish `channel_id`; counts and logs a
  // refusal. Under TakeSamples' guard (the cache is the taker's).
  bool Permitted(const fdds::SampleInfo& info, std::string_view channel_id, std::size_t samples);

  void on_data_available(fdds::DataReader*) override {
    // SYNC POINT with Stop(): the increment of in_listener and the load of direct_enabled here,
    // the store of direct_enabled and the load of in_listener there, are seq_cst: at least one
    // side sees the other's write (a store-load pair; acquire/release would allow both to miss).
    if (direct_enabled.load(std::memory_order_seq_cst)) {
      in_listener.fetch_add(1, std::memory_order_seq_cst);
      if (direct_enabled.load(std::memory_order_seq_cst)) {
        try {
          TakeSamples(direct_sink);
        } catch (...) {
          // Never across a listener: counted.
          listener_errors.fetch_add(1, std::memory_order_relaxed);
        }
      }
      in_listener.fetch_sub(1, std::memory_order_release);
      return;
    }
    // Wake WaitForData at most once per burst: the flag collapses repeated signals.
    if (!data_pending.exchange(true, std::memory_order_acq_rel)) data_sem.signal();
  }
  // Per reader: both readers share this listener, and one count for both let the second
  // reader's match report overwrite the first's.
  void on_subscription_matched(fdds::DataReader* r,
                               const fdds::SubscriptionMatchedStatus& s) override {
    writers_matched[ReaderSlot(r)].store(static_cast<std::uint32_t>(s.current_count),
                                         std::memory_order_relaxed);
  }
  // total_count is per reader and both readers share this listener: one total per reader (a
  // single stored total let each reader's report overwrite the other's).
  std::size_t ReaderSlot(const fdds::DataReader* r) const { return r == batch_reader ? 1 : 0; }
  void on_sample_lost(fdds::DataReader* r, const fdds::SampleLostStatus& s) override {
    samples_lost[ReaderSlot(r)].store(static_cast<std::uint64_t>(s.total_count),
                                      std::memory_order_relaxed);
  }
  void on_sample_rejected(fdds::DataReader* r, const fdds::SampleRejectedStatus& s) override {
    samples_rejected[ReaderSlot(r)].store(s.total_count, std::memory_order_relaxed);
  }

  Participant::Entities& e;
  const SampleIngestOptions opt;
  fdds::DataReader* sample_reader = nullptr;
  fdds::DataReader* batch_reader = nullptr;
  // Taken into by whoever holds the take guard: fixed_string ids and a vector whose capacity
  // stays, so a warm take does not allocate.
  wire::idl::AngleSample take_sample;
  wire::idl::AngleSampleBatch take_batch;

  std::atomic<std::uint64_t> samples_lost[2] = {0, 0}, samples_rejected[2] = {0, 0};
  std::atomic<std::uint64_t> listener_errors{0}, sensor_not_permitted{0};
  // The taker's copy of the writers' sensors, dropped whenever discovery changed them: a lookup
  // per sample without a lock.
  struct WriterEntry {
    bool known = false;  // discovered (a sample of an undiscovered writer is refused)
    bool logged = false;
    std::vector<std::string> sensors;
  };
  std::map<eprosima::fastrtps::rtps::GUID_t, WriterEntry> writer_cache;
  std::uint64_t writer_cache_generation = ~std::uint64_t{0};
  std::atomic<std::uint32_t> writers_matched[2] = {0, 0};  // AngleSamples, AngleSampleBatches

  moodycamel::LightweightSemaphore data_sem;
  std::atomic<bool> data_pending{false};
  // The combining guard: `take_busy` is held by the one taker; `take_again` is the mark a caller
  // leaves when it finds the guard held.
  std::atomic<bool> take_busy{false};
  std::atomic<bool> take_again{false};
  // Started: the listeners take with `direct_sink`.
  std::atomic<bool> direct_enabled{false};
  std::atomic<int> in_listener{0};
  SampleCallback direct_sink;
  std::function<void()> idle;
  std::jthread fallback;

  // Runs `idle` as the producer if nobody is taking now (a taker feeds the pool, whose Submit
  // does the same work).
  void RunIdle() {
    if (!idle || take_busy.exchange(true, std::memory_order_acquire)) return;
    try {
      idle();
    } catch (...) {
      listener_errors.fetch_add(1, std::memory_order_relaxed);
    }
    take_busy.store(false, std::memory_order_release);
    // A caller that left a mark while we held the guard returned at once: take for it.
    if (take_again.load(std::memory_order_acquire)) TakeSamples(direct_sink);
  }
};

std::size_t SampleIngest::Impl::TakeSamples(const SampleCallback& sink) {
  // SYNC POINT: the release of take_again pairs with the taker's acq_rel exchange below; the
  // acquire on take_busy pairs with the previous taker's release, so consecutive takers see each
  // other's writes (the sink's queue producer state, the channel registry).
  take_again.store(true, std::memory_order_release);
  std::size_t total = 0;
  while (!take_busy.exchange(true, std::memory_order_acquire)) {
    try {
      while (take_again.exchange(false, std::memory_order_acq_rel)) total += TakeAll(sink);
    } catch (...) {
      take_busy.store(false, std::memory_order_release);  // a throwing sink must not wedge it
      throw;
    }
    take_busy.store(false, std::memory_order_release);
    // A mark left between our last check and the release would otherwise wait for the next call.
    if (!take_again.load(std::memory_order_acquire)) break;
  }
  return total;
}

bool SampleIngest::Impl::Permitted(const fdds::SampleInfo& info, std::string_view channel_id,
                                   std::size_t samples) {
  const WriterSensors& registry = e.peer_counter.writer_sensors;
  if (const std::uint64_t g = registry.generation(); g != writer_cache_generation) {
    writer_cache.clear();
    writer_cache_generation = g;
  }
  const eprosima::fastrtps::rtps::GUID_t writer = endpoints::WriterOf(info);
  auto it = writer_cache.find(writer);
  if (it == writer_cache.end()) {
    WriterEntry entry;
    entry.known = registry.Get(writer, &entry.sensors);
    it = writer_cache.emplace(writer, std::move(entry)).first;
  }
  WriterEntry& w = it->second;
  const std::string_view sensor = SensorOfChannel(channel_id);
  for (const std::string& s : w.sensors) {
    if (s == sensor) return true;
  }
  sensor_not_permitted.fetch_add(samples, std::memory_order_relaxed);
  if (!w.logged) {
    w.logged = true;
    std::string granted;
    for (const std::string& s : w.sensors) granted += (granted.empty() ? "" : ",") + s;
    std::ostringstream guid;
    guid << writer;
    spdlog::warn(
        "dds: sample refused (reason: sensor_not_permitted): channel '{}' belongs to sensor '{}', "
        "its writer {} is {} (further refusals of this writer are only counted)",
        channel_id, sensor, guid.str(),
        w.known ? "permitted for sensor(s) [" + granted + "] only" : "not discovered");
  }
  return false;
}

std::size_t SampleIngest::Impl::TakeAll(const SampleCallback& sink) {
  // take_next_sample, not take(): on a keyed reader Fast DDS 2.9's take() walks every instance of
  // the history per call; take_next_sample finds the next unread change directly.
  std::size_t delivered = 0;
  fdds::SampleInfo info;
  while (sample_reader->take_next_sample(&take_sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    if (opt.check_sensor && !Permitted(info, wire::View(take_sample.channel_id()), 1)) continue;
    sink(wire::View(take_sample.channel_id()), wire::SampleFromWire(take_sample));
    ++delivered;
  }
  while (batch_reader->take_next_sample(&take_batch, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const std::string_view id = wire::View(take_batch.channel_id());
    if (opt.check_sensor && !Permitted(info, id, take_batch.samples().size())) continue;
    for (const wire::idl::AngleSampleItem& item : take_batch.samples()) {
      sink(id, wire::SampleFromWire(item));
      ++delivered;
    }
  }
  return delivered;
}

SampleIngest::SampleIngest(Participant& participant, const SampleIngestOptions& options)
    : impl_(std::make_unique<Impl>(participant, options)) {
  Impl& d = *impl_;
  const auto depth = static_cast<std::int32_t>(options.sample_history_depth);
  const std::int32_t instances = endpoints::Instances(options.max_channels, true);
  const char* profile =
      options.refill ? "goniobias_samples_reader_refill" : "goniobias_samples_reader";
  const auto qos = [&](std::int32_t d_depth) {
    fdds::DataReaderQos q = endpoints::ReaderQos(d.e, profile, d_depth, instances);
    // KEEP_ALL within the same limits: a reliable reader whose history is full refuses the
    // sample and the writer sends it again; under KEEP_LAST the oldest unread one would be lost.
    if (options.refill) q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    return q;
  };
  try {
    d.sample_reader = endpoints::MakeReader(d.e, d.e.Topic(options.topics.samples, d.e.sample_type),
                                            qos(depth), &d, options.topics.samples);
    // A batch carries up to 1024 samples: a shallower history per channel suffices, and its
    // slots grow on demand (endpoints.h).
    fdds::DataReaderQos batch_qos = qos(std::max<std::int32_t>(2, depth / 8));
    endpoints::GrowBatchSlotsOnDemand(endpoints::kBatchSlotsPreallocated, &batch_qos);
    d.batch_reader = endpoints::MakeReader(d.e, d.e.Topic(options.topics.batches, d.e.batch_type),
                                           batch_qos, &d, options.topics.batches);
  } catch (...) {
    endpoints::DeleteReader(d.e, d.sample_reader);
    throw;
  }
}

SampleIngest::~SampleIngest() {
  Stop();
  endpoints::DeleteReader(impl_->e, impl_->batch_reader);
  endpoints::DeleteReader(impl_->e, impl_->sample_reader);
}

void SampleIngest::Start(SampleCallback sink, std::function<void()> idle) {
  Impl& d = *impl_;
  d.direct_sink = std::move(sink);
  d.idle = std::move(idle);
  // SYNC POINT: pairs with the listener's load: the sink is fully constructed when seen.
  d.direct_enabled.store(true, std::memory_order_seq_cst);
  d.TakeSamples(d.direct_sink);  // whatever arrived before
  d.fallback = std::jthread([&d](const std::stop_token& stop) {
    try {
      while (!stop.stop_requested()) {
        d.data_sem.wait(50'000);
        d.data_pending.store(false, std::memory_order_release);
        d.TakeSamples(d.direct_sink);
        d.RunIdle();
      }
      d.TakeSamples(d.direct_sink);  // what arrived before the stop was requested
    } catch (const std::exception& ex) {
      spdlog::error("dds: ingest thread: {}", ex.what());
    }
  });
}

void SampleIngest::Stop() {
  Impl& d = *impl_;
  d.direct_enabled.store(false, std::memory_order_seq_cst);
  // A listener that saw `enabled` raised the counter first: wait until every one has left.
  while (d.in_listener.load(std::memory_order_seq_cst) != 0) std::this_thread::yield();
  if (d.fallback.joinable()) {
    d.fallback.request_stop();
    d.data_sem.signal();  // wake it now rather than at its next timeout
    d.fallback.join();
  }
}

bool SampleIngest::WaitForData(std::int64_t timeout_us) {
  Impl& d = *impl_;
  const bool signalled = d.data_sem.wait(timeout_us);
  // Clear before taking: a sample arriving during the take re-signals (no lost wake-up).
  d.data_pending.store(false, std::memory_order_release);
  return signalled;
}

std::size_t SampleIngest::TakeSamples(const SampleCallback& sink) {
  return impl_->TakeSamples(sink);
}

SampleIngest::Counters SampleIngest::counters() const {
  const Impl& d = *impl_;
  Counters c;
  for (std::size_t r = 0; r < 2; ++r) {
    c.samples_lost += d.samples_lost[r].load(std::memory_order_relaxed);
    c.samples_rejected += d.samples_rejected[r].load(std::memory_order_relaxed);
  }
  // The readers' own statuses too: Fast DDS 2.9.1 counts a sample of a new instance beyond
  // max_instances there as lost without calling on_sample_lost (measured: 180 of 180 dropped
  // samples in the status, 0 through the listener).
  std::uint64_t polled_lost = 0, polled_rejected = 0;
  for (fdds::DataReader* r : {d.sample_reader, d.batch_reader}) {
    fdds::SampleLostStatus lost;
    fdds::SampleRejectedStatus rejected;
    if (r->get_sample_lost_status(lost) == ReturnCode_t::RETCODE_OK) {
      polled_lost += static_cast<std::uint64_t>(lost.total_count);
    }
    if (r->get_sample_rejected_status(rejected) == ReturnCode_t::RETCODE_OK) {
      polled_rejected += rejected.total_count;
    }
  }
  c.samples_lost = std::max(c.samples_lost, polled_lost);
  c.samples_rejected = std::max(c.samples_rejected, polled_rejected);
  c.single_writers_matched = d.writers_matched[0].load(std::memory_order_relaxed);
  c.batch_writers_matched = d.writers_matched[1].load(std::memory_order_relaxed);
  c.sample_writers_matched = std::max(c.single_writers_matched, c.batch_writers_matched);
  c.listener_errors = d.listener_errors.load(std::memory_order_relaxed);
  c.samples_sensor_not_permitted = d.sensor_not_permitted.load(std::memory_order_relaxed);
  return c;
}

}  // namespace goniobias::service
