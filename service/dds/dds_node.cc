// Fast DDS adapter (see dds_node.h). Fast DDS's snake_case stays in this file.
#include "dds/dds_node.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <concurrentqueue/blockingconcurrentqueue.h>  // also brings LightweightSemaphore
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <mutex>
#include <thread>
#include <spdlog/spdlog.h>
#include <stdexcept>
#include <unordered_map>

#include "goniobias.h"
#include "goniobiasPubSubTypes.h"

namespace goniobias::service {

namespace dds = eprosima::fastdds::dds;
using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;

namespace {

// ---- Log routing ---------------------------------------------------------------------------

class SpdlogConsumer : public dds::LogConsumer {
 public:
  void Consume(const dds::Log::Entry& e) override {
    const char* cat = e.context.category != nullptr ? e.context.category : "";
    switch (e.kind) {
      case dds::Log::Kind::Error: spdlog::error("[fastdds {}] {}", cat, e.message); break;
      case dds::Log::Kind::Warning: spdlog::warn("[fastdds {}] {}", cat, e.message); break;
      default: spdlog::info("[fastdds {}] {}", cat, e.message); break;
    }
  }
};

// ---- Conversions ----------------------------------------------------------------------------

double Finite(double x) { return std::isfinite(x) ? x : 0.0; }

template <typename FixedString>
void SetId(FixedString& dst, std::string_view id) {
  dst.assign(id.data(), id.size());  // truncates beyond the bound; ids are validated upstream
}

template <typename FixedString>
std::string_view IdView(const FixedString& s) {
  return std::string_view(s.c_str(), s.size());
}

goniobias::EstimateStatus ToWire(core::EstimateStatus s) {
  switch (s) {
    case core::EstimateStatus::kOk: return goniobias::ESTIMATE_OK;
    case core::EstimateStatus::kWeakGeometry: return goniobias::ESTIMATE_WEAK_GEOMETRY;
    case core::EstimateStatus::kNonPlanar: return goniobias::ESTIMATE_NON_PLANAR;
    case core::EstimateStatus::kTooFewSamples: return goniobias::ESTIMATE_TOO_FEW_SAMPLES;
    case core::EstimateStatus::kDegenerateGeometry: return goniobias::ESTIMATE_DEGENERATE_GEOMETRY;
    case core::EstimateStatus::kNoRootInBound: return goniobias::ESTIMATE_NO_ROOT_IN_BOUND;
    case core::EstimateStatus::kFitDiverged: return goniobias::ESTIMATE_FIT_DIVERGED;
    case core::EstimateStatus::kSegmented: return goniobias::ESTIMATE_SEGMENTED;
    case core::EstimateStatus::kModelSensitive: return goniobias::ESTIMATE_MODEL_SENSITIVE;
  }
  return goniobias::ESTIMATE_FIT_DIVERGED;  // a status the IDL does not know yet
}

core::EstimateStatus FromWire(goniobias::EstimateStatus s) {
  switch (s) {
    case goniobias::ESTIMATE_OK: return core::EstimateStatus::kOk;
    case goniobias::ESTIMATE_WEAK_GEOMETRY: return core::EstimateStatus::kWeakGeometry;
    case goniobias::ESTIMATE_NON_PLANAR: return core::EstimateStatus::kNonPlanar;
    case goniobias::ESTIMATE_TOO_FEW_SAMPLES: return core::EstimateStatus::kTooFewSamples;
    case goniobias::ESTIMATE_DEGENERATE_GEOMETRY: return core::EstimateStatus::kDegenerateGeometry;
    case goniobias::ESTIMATE_NO_ROOT_IN_BOUND: return core::EstimateStatus::kNoRootInBound;
    case goniobias::ESTIMATE_SEGMENTED: return core::EstimateStatus::kSegmented;
    case goniobias::ESTIMATE_MODEL_SENSITIVE: return core::EstimateStatus::kModelSensitive;
    default: return core::EstimateStatus::kFitDiverged;
  }
}

std::string_view MethodName(goniobias::EstimateMethod m) {
  switch (m) {
    case goniobias::METHOD_TRIPLES: return core::ToString(core::EstimateMethod::kTriples);
    case goniobias::METHOD_ML_FIT: return core::ToString(core::EstimateMethod::kFit);
    default: return core::ToString(core::EstimateMethod::kNone);
  }
}

goniobias::EstimateMethod ToWire(core::EstimateMethod m) {
  switch (m) {
    case core::EstimateMethod::kTriples: return goniobias::METHOD_TRIPLES;
    case core::EstimateMethod::kFit: return goniobias::METHOD_ML_FIT;
    default: return goniobias::METHOD_NONE;
  }
}

std::uint32_t NonNegative(int x) { return x < 0 ? 0u : static_cast<std::uint32_t>(x); }

void FillWire(const EstimateRecord& r, core::EstimateStatus status, core::EstimateMethod method,
              goniobias::BiasEstimate* w) {
  SetId(w->channel_id(), r.channel_id);
  w->t_ns(r.t_ns);
  w->t_first_ns(r.t_first_ns);
  w->s_beta_rad(r.s_beta_rad);
  w->sigma_s_beta_rad(r.sigma_s_beta_rad);
  w->status(ToWire(status));
  w->method(ToWire(method));
  w->n_samples(r.n_samples);
  w->crlb_sigma_s_beta_rad(r.crlb_sigma_s_beta_rad);
  w->chi2(r.chi2);
  w->dof(r.dof);
  w->plane_inclination_rad(r.plane_inclination_rad);
  w->plane_node_rad(r.plane_node_rad);
  w->drift_lr_chi2(r.drift_lr_chi2);
  w->triple_s_beta_rad(r.triple_s_beta_rad);
  w->triple_sigma_s_beta_rad(r.triple_sigma_s_beta_rad);
  w->n_triples_used(r.n_triples_used);
  w->n_triples_rejected(r.n_triples_rejected);
  w->estimate_seq(r.estimate_seq);
  w->published_t_ns(r.published_t_ns);
  w->arc_rad(r.arc_rad);
  w->n_samples_window(r.n_samples_window);
  w->n_outliers(r.n_outliers);
  w->change_point_t_ns(r.change_point_t_ns);
  w->fit_s_beta_rad(r.fit_s_beta_rad);
  w->fit_sigma_s_beta_rad(r.fit_sigma_s_beta_rad);
  w->reason().assign(r.reason.data(), r.reason.size());
}

EstimateRecord FromWire(const goniobias::BiasEstimate& w) {
  EstimateRecord r;
  r.channel_id = std::string(IdView(w.channel_id()));
  r.status = std::string(core::ToString(FromWire(w.status())));
  r.method = std::string(MethodName(w.method()));
  r.reason = std::string(IdView(w.reason()));
  r.t_ns = w.t_ns();
  r.t_first_ns = w.t_first_ns();
  r.s_beta_rad = w.s_beta_rad();
  r.sigma_s_beta_rad = w.sigma_s_beta_rad();
  r.crlb_sigma_s_beta_rad = w.crlb_sigma_s_beta_rad();
  r.chi2 = w.chi2();
  r.n_samples = w.n_samples();
  r.dof = w.dof();
  r.plane_inclination_rad = w.plane_inclination_rad();
  r.plane_node_rad = w.plane_node_rad();
  r.drift_lr_chi2 = w.drift_lr_chi2();
  r.triple_s_beta_rad = w.triple_s_beta_rad();
  r.triple_sigma_s_beta_rad = w.triple_sigma_s_beta_rad();
  r.n_triples_used = w.n_triples_used();
  r.n_triples_rejected = w.n_triples_rejected();
  r.estimate_seq = w.estimate_seq();
  r.published_t_ns = w.published_t_ns();
  r.arc_rad = w.arc_rad();
  r.n_samples_window = w.n_samples_window();
  r.n_outliers = w.n_outliers();
  r.change_point_t_ns = w.change_point_t_ns();
  r.fit_s_beta_rad = w.fit_s_beta_rad();
  r.fit_sigma_s_beta_rad = w.fit_sigma_s_beta_rad();
  return r;
}

// Throws after Fast DDS's asynchronous log has been written out, so that its explanation
// appears before our one-line error, not after it.
[[noreturn]] void Fail(const std::string& what) {
  dds::Log::Flush();
  throw std::runtime_error(what);
}

std::int64_t SteadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

eprosima::fastrtps::Duration_t DurationMs(std::int64_t ms) {
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(ms / 1000),
                                        static_cast<std::uint32_t>((ms % 1000) * 1'000'000));
}

// GUID prefix (12 bytes, hex) of the participant that wrote a sample: the publication handle of
// a Fast DDS sample is the writer's GUID, whose prefix is shared by every writer of that
// participant (so an instance's estimates and its ServiceStatus carry the same prefix).
std::string PublisherOf(const dds::SampleInfo& info) {
  const eprosima::fastrtps::rtps::GUID_t guid =
      eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(24);
  for (const auto b : guid.guidPrefix.value) {
    out.push_back(kHex[(b >> 4) & 0xF]);
    out.push_back(kHex[b & 0xF]);
  }
  return out;
}

// ---- Listeners: they only count and signal (STYLE.md) ----------------------------------------

struct SharedCounters {
  std::atomic<std::uint64_t> samples_lost{0};
  std::atomic<std::uint64_t> samples_rejected{0};
  std::atomic<std::uint64_t> write_failures{0};
  std::atomic<std::uint64_t> listener_errors{0};  // exceptions caught in a direct-ingest listener
  std::atomic<std::uint64_t> estimates_written{0};
  std::atomic<std::uint32_t> sample_writers_matched{0};
  std::atomic<std::uint32_t> sample_readers_matched{0};
  std::atomic<std::uint32_t> estimate_readers_matched{0};
  std::atomic<std::uint32_t> estimate_writers_matched{0};
};

class SampleReaderListener : public dds::DataReaderListener {
 public:
  SampleReaderListener(SharedCounters* c, moodycamel::LightweightSemaphore* sem)
      : c_(c), sem_(sem) {}
  void on_data_available(dds::DataReader*) override {
    // Direct ingest (SetDirectSampleSink): take right here, on the receive thread. Acquire pairs
    // with the release in SetDirectSampleSink: the sink is fully constructed when seen. SYNC POINT.
    if (direct_ != nullptr && direct_->load(std::memory_order_acquire)) {
      in_listener_->fetch_add(1, std::memory_order_acq_rel);
      if (direct_->load(std::memory_order_acquire)) {
        try {
          (*take_)();
        } catch (...) {
          // Never across a listener: counted (visible in /metrics as a worker error would be).
          c_->listener_errors.fetch_add(1, std::memory_order_relaxed);
        }
      }
      in_listener_->fetch_sub(1, std::memory_order_acq_rel);
      return;
    }
    // Wake the ingest thread at most once per burst: the flag collapses repeated signals.
    if (!pending_->exchange(true, std::memory_order_acq_rel)) sem_->signal();
  }
  void set_direct(std::atomic<bool>* enabled, std::atomic<int>* in_listener,
                  std::function<void()>* take) {
    direct_ = enabled;
    in_listener_ = in_listener;
    take_ = take;
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    c_->sample_writers_matched.store(static_cast<std::uint32_t>(s.current_count),
                                     std::memory_order_relaxed);
  }
  void on_sample_lost(dds::DataReader*, const dds::SampleLostStatus& s) override {
    c_->samples_lost.store(static_cast<std::uint64_t>(s.total_count), std::memory_order_relaxed);
  }
  void on_sample_rejected(dds::DataReader*, const dds::SampleRejectedStatus& s) override {
    c_->samples_rejected.store(s.total_count, std::memory_order_relaxed);
  }
  void set_pending(std::atomic<bool>* p) { pending_ = p; }

 private:
  SharedCounters* c_;
  moodycamel::LightweightSemaphore* sem_;
  std::atomic<bool>* pending_ = nullptr;
  std::atomic<bool>* direct_ = nullptr;
  std::atomic<int>* in_listener_ = nullptr;
  std::function<void()>* take_ = nullptr;
};

class MatchCountingWriterListener : public dds::DataWriterListener {
 public:
  MatchCountingWriterListener(std::atomic<std::uint32_t>* matched, std::mutex* m,
                              std::condition_variable* cv)
      : matched_(matched), m_(m), cv_(cv) {}
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& s) override {
    {
      std::lock_guard<std::mutex> lock(*m_);  // discovery thread, rare: not a hot path
      matched_->store(static_cast<std::uint32_t>(s.current_count), std::memory_order_relaxed);
    }
    cv_->notify_all();
  }

 private:
  std::atomic<std::uint32_t>* matched_;
  std::mutex* m_;
  std::condition_variable* cv_;
};

class MatchCountingReaderListener : public dds::DataReaderListener {
 public:
  MatchCountingReaderListener(std::atomic<std::uint32_t>* matched, std::mutex* m,
                              std::condition_variable* cv)
      : matched_(matched), m_(m), cv_(cv) {}
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    {
      std::lock_guard<std::mutex> lock(*m_);
      matched_->store(static_cast<std::uint32_t>(s.current_count), std::memory_order_relaxed);
    }
    cv_->notify_all();
  }

 private:
  std::atomic<std::uint32_t>* matched_;
  std::mutex* m_;
  std::condition_variable* cv_;
};

}  // namespace

std::string DefaultQosFile() {
  if (const char* env = std::getenv("GONIOBIAS_QOS_FILE"); env != nullptr && *env != '\0') {
    return env;
  }
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path() / "../share/goniobias/qos/goniobias_qos.xml";
    if (fs::exists(installed, ec)) return installed.lexically_normal().string();
  }
#ifdef GONIOBIAS_SOURCE_QOS_FILE
  return GONIOBIAS_SOURCE_QOS_FILE;
#else
  return "deploy/qos/goniobias_qos.xml";
#endif
}

void RouteFastDdsLogToSpdlog(const std::string& level) {
  static std::once_flag once;
  std::call_once(once, [] {
    dds::Log::ClearConsumers();
    dds::Log::RegisterConsumer(std::make_unique<SpdlogConsumer>());
  });
  dds::Log::SetVerbosity(level == "info"      ? dds::Log::Kind::Info
                         : level == "warning" ? dds::Log::Kind::Warning
                                              : dds::Log::Kind::Error);
}

void ShutdownFastDdsLog() {
  dds::Log::Flush();
  dds::Log::KillThread();
}

EstimateRecord ToRecord(std::string_view channel_id, const core::BiasEstimate& e,
                        std::uint64_t estimate_seq, std::int64_t published_t_ns) {
  EstimateRecord r;
  core::EstimateStatus status = e.status;
  if (core::HasEstimate(status) &&
      !(std::isfinite(e.s_beta_rad) && std::isfinite(e.sigma_s_beta_rad))) {
    status = core::EstimateStatus::kFitDiverged;  // never publish NaN as a usable number
  }
  r.channel_id = std::string(channel_id);
  r.status = std::string(core::ToString(status));
  r.method = std::string(core::ToString(e.method));
  r.reason = std::string(e.reason.substr(0, 128));
  if (status != e.status && r.reason.empty()) r.reason = "estimate not finite";
  const bool numbers = core::HasEstimate(status);
  r.t_ns = e.t_last_ns;
  r.t_first_ns = e.t_first_ns;
  r.s_beta_rad = numbers ? e.s_beta_rad : 0.0;
  r.sigma_s_beta_rad = numbers ? e.sigma_s_beta_rad : 0.0;
  r.crlb_sigma_s_beta_rad = Finite(e.crlb_sigma_s_beta_rad);
  r.chi2 = Finite(e.chi2);
  r.n_samples = NonNegative(e.n_samples);
  r.dof = NonNegative(e.dof);
  r.plane_inclination_rad = Finite(e.plane_inclination_rad);
  r.plane_node_rad = Finite(e.plane_node_rad);
  r.drift_lr_chi2 = Finite(e.drift_lr_chi2);
  r.triple_s_beta_rad = Finite(e.triple_s_beta_rad);
  r.triple_sigma_s_beta_rad = Finite(e.triple_sigma_s_beta_rad);
  r.n_triples_used = NonNegative(e.n_triples_used);
  r.n_triples_rejected = NonNegative(e.n_triples_rejected);
  r.estimate_seq = estimate_seq;
  r.published_t_ns = published_t_ns;
  r.arc_rad = Finite(e.arc_rad);
  r.n_samples_window = NonNegative(e.n_samples_window);
  r.n_outliers = NonNegative(e.n_outliers);
  r.change_point_t_ns = e.change_point_t_ns;
  r.fit_s_beta_rad = Finite(e.fit_s_beta_rad);
  r.fit_sigma_s_beta_rad = Finite(e.fit_sigma_s_beta_rad);
  return r;
}

// ---- The node --------------------------------------------------------------------------------

struct DdsNode::Impl {
  DdsNodeOptions opt;
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;

  dds::TypeSupport sample_type{new goniobias::AngleSamplePubSubType()};
  dds::TypeSupport batch_type{new goniobias::AngleSampleBatchPubSubType()};
  dds::TypeSupport estimate_type{new goniobias::BiasEstimatePubSubType()};
  dds::TypeSupport channel_status_type{new goniobias::ChannelStatusPubSubType()};
  dds::TypeSupport service_status_type{new goniobias::ServiceStatusPubSubType()};
  bool types_registered = false;
  // Reused by TakeSamples (ingest thread only): taking into them does not allocate once warm.
  goniobias::AngleSample take_sample;
  goniobias::AngleSampleBatch take_batch;

  dds::Topic* samples_topic = nullptr;
  dds::Topic* batches_topic = nullptr;
  dds::Topic* estimates_topic = nullptr;
  dds::Topic* channel_status_topic = nullptr;
  dds::Topic* service_status_topic = nullptr;

  dds::DataReader* sample_reader = nullptr;
  dds::DataReader* batch_reader = nullptr;
  dds::DataReader* estimate_reader = nullptr;
  dds::DataReader* channel_status_reader = nullptr;
  dds::DataReader* service_status_reader = nullptr;
  dds::DataWriter* sample_writer = nullptr;
  dds::DataWriter* batch_writer = nullptr;
  dds::DataWriter* estimate_writer = nullptr;
  dds::DataWriter* channel_status_writer = nullptr;
  dds::DataWriter* service_status_writer = nullptr;

  SharedCounters counters;
  moodycamel::LightweightSemaphore data_sem;
  std::atomic<bool> data_pending{false};
  // TakeSamples' combining guard: `take_busy` is held by the one taker; `take_again` is the mark
  // a caller leaves when it finds the guard held.
  std::atomic<bool> take_busy{false};
  std::atomic<bool> take_again{false};
  // Direct ingest from the listeners.
  std::atomic<bool> direct_enabled{false};
  std::atomic<int> direct_in_listener{0};
  std::function<void()> direct_take;
  SampleCallback direct_sink;
  std::mutex match_mutex;
  std::condition_variable match_cv;
  std::unique_ptr<SampleReaderListener> sample_listener;
  std::unique_ptr<MatchCountingWriterListener> sample_writer_listener;
  std::unique_ptr<MatchCountingWriterListener> batch_writer_listener;
  std::atomic<std::uint32_t> batch_readers_matched{0};
  std::unique_ptr<MatchCountingReaderListener> estimate_reader_listener;

  // Reader side (TakeEstimates, one thread): newest t_ns delivered per channel.
  std::unordered_map<std::string, std::int64_t> last_estimate_t_ns;
  std::atomic<std::uint64_t> estimates_out_of_order{0};

  // Ownership and liveliness of the estimate/status endpoints (DdsNodeOptions), applied after the
  // XML profile so that the flags and config keys decide, on both sides.
  void ApplyOwnership(dds::DataWriterQos* qos) const {
    qos->ownership().kind =
        opt.exclusive_ownership ? dds::EXCLUSIVE_OWNERSHIP_QOS : dds::SHARED_OWNERSHIP_QOS;
    qos->ownership_strength().value = opt.exclusive_ownership ? opt.ownership_strength : 0;
    qos->liveliness().kind = dds::AUTOMATIC_LIVELINESS_QOS;
    qos->liveliness().lease_duration = DurationMs(opt.liveliness_lease_ms);
    // Assert three times per lease: one lost announcement does not cost the ownership.
    qos->liveliness().announcement_period = DurationMs(std::max<std::int64_t>(1, opt.liveliness_lease_ms / 3));
  }
  void ApplyOwnership(dds::DataReaderQos* qos) const {
    qos->ownership().kind =
        opt.exclusive_ownership ? dds::EXCLUSIVE_OWNERSHIP_QOS : dds::SHARED_OWNERSHIP_QOS;
    // Requested liveliness stays the profile's (infinite: matches any offered lease). Measured
    // with Fast DDS 2.9.1: a reader does NOT move an instance to the next strongest writer when
    // the owner's writer liveliness lease runs out (finite requested lease or not); it does when
    // the owner is unmatched, i.e. when the owner's PARTICIPANT lease expires. Hence
    // participant_lease_ms on the writing side (DdsNode constructor).
  }

  // Serialise writes per writer: one generated PubSubType is not safe for concurrent getKey
  // (FASTDDS-NOTES.md). Estimate cadence only, never per sample.
  std::mutex estimate_write_mutex;
  std::mutex status_write_mutex;
  std::mutex sample_write_mutex;

  void RegisterTypes() {
    if (types_registered) return;
    for (dds::TypeSupport* t : {&sample_type, &batch_type, &estimate_type, &channel_status_type,
                                &service_status_type}) {
      if (t->register_type(participant) != ReturnCode_t::RETCODE_OK) {
        Fail(std::string("dds: cannot register type ") + t->get_type_name());
      }
    }
    types_registered = true;
  }

  dds::Topic* MakeTopic(dds::Topic** slot, const std::string& name, const dds::TypeSupport& t) {
    if (*slot != nullptr) return *slot;
    dds::TopicQos qos = dds::TOPIC_QOS_DEFAULT;
    *slot = participant->create_topic(name, t.get_type_name(), qos);
    if (*slot == nullptr) Fail("dds: cannot create topic " + name);
    return *slot;
  }

  // Starts from the named profile when it exists, else from the defaults; then applies the
  // limits that depend on the channel count.
  dds::DataReaderQos ReaderQos(const char* profile, std::int32_t depth, std::int32_t instances) {
    dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
    if (subscriber->get_datareader_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
      spdlog::warn("dds: no data_reader profile '{}' loaded, using built-in QoS", profile);
      qos = dds::DATAREADER_QOS_DEFAULT;
    }
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = depth;
    qos.resource_limits().max_instances = instances;
    qos.resource_limits().max_samples_per_instance = depth;
    qos.resource_limits().max_samples = instances * depth;
    qos.resource_limits().allocated_samples = std::min<std::int32_t>(instances * depth, 4096);
    return qos;
  }

  dds::DataWriterQos WriterQos(const char* profile, std::int32_t depth, std::int32_t instances) {
    dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
    if (publisher->get_datawriter_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
      spdlog::warn("dds: no data_writer profile '{}' loaded, using built-in QoS", profile);
      qos = dds::DATAWRITER_QOS_DEFAULT;
    }
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = depth;
    qos.resource_limits().max_instances = instances;
    qos.resource_limits().max_samples_per_instance = depth;
    qos.resource_limits().max_samples = instances * depth;
    qos.resource_limits().allocated_samples = std::min<std::int32_t>(instances * depth, 4096);
    return qos;
  }

  dds::DataReader* MakeReader(dds::Topic* topic, const dds::DataReaderQos& qos,
                              dds::DataReaderListener* l, const char* what) {
    dds::DataReader* r = subscriber->create_datareader(
        topic, qos, l, l != nullptr ? dds::StatusMask::all() : dds::StatusMask::none());
    if (r == nullptr) Fail(std::string("dds: cannot create reader ") + what);
    return r;
  }

  dds::DataWriter* MakeWriter(dds::Topic* topic, const dds::DataWriterQos& qos,
                              dds::DataWriterListener* l, const char* what) {
    dds::DataWriter* w = publisher->create_datawriter(
        topic, qos, l, l != nullptr ? dds::StatusMask::all() : dds::StatusMask::none());
    if (w == nullptr) Fail(std::string("dds: cannot create writer ") + what);
    return w;
  }

  // Instances a keyed endpoint must hold. Readers of samples get headroom beyond max_channels so
  // that new channels over the limit reach the pool, which counts them (instead of DDS refusing
  // them silently); the rest is counted as samples_rejected by the listener.
  std::int32_t Instances(bool headroom) const {
    const std::int64_t n = static_cast<std::int64_t>(opt.max_channels) * (headroom ? 2 : 1) +
                           (headroom ? 256 : 0);
    return static_cast<std::int32_t>(std::min<std::int64_t>(n, 1 << 24));
  }

  void Destroy() {
    if (participant == nullptr) return;
    // Stop listener callbacks before their objects go away.
    for (dds::DataReader* r : {sample_reader, batch_reader, estimate_reader}) {
      if (r != nullptr) r->set_listener(nullptr);
    }
    for (dds::DataWriter* w : {sample_writer, batch_writer}) {
      if (w != nullptr) w->set_listener(nullptr);
    }
    if (participant->delete_contained_entities() != ReturnCode_t::RETCODE_OK) {
      spdlog::error("dds: delete_contained_entities failed");
    }
    if (dds::DomainParticipantFactory::get_instance()->delete_participant(participant) !=
        ReturnCode_t::RETCODE_OK) {
      spdlog::error("dds: delete_participant failed");
    }
    participant = nullptr;
  }
};

DdsNode::DdsNode(const DdsNodeOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.opt = options;
  d.sample_listener = std::make_unique<SampleReaderListener>(&d.counters, &d.data_sem);
  d.sample_listener->set_pending(&d.data_pending);
  d.sample_listener->set_direct(&d.direct_enabled, &d.direct_in_listener, &d.direct_take);
  auto* factory = dds::DomainParticipantFactory::get_instance();
  const std::string qos_file = options.qos_file.empty() ? DefaultQosFile() : options.qos_file;
  if (factory->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK) {
    Fail("dds: cannot load QoS profiles from " + qos_file);
  }
  dds::DomainParticipantQos pqos;
  if (factory->get_participant_qos_from_profile(options.participant_profile, pqos) !=
      ReturnCode_t::RETCODE_OK) {
    Fail("dds: no participant profile '" + options.participant_profile +
                             "' in " + qos_file);
  }
  pqos.name(options.participant_name);
  if (options.participant_lease_ms > 0) {
    // What bounds an ownership fail-over in Fast DDS 2.9 (see ApplyOwnership): peers drop this
    // participant, and its writers lose their instances, once it is silent this long. Announce
    // four times per lease so that a late or lost announcement does not unmatch a live process.
    auto& dc = pqos.wire_protocol().builtin.discovery_config;
    dc.leaseDuration = DurationMs(options.participant_lease_ms);
    dc.leaseDuration_announcementperiod =
        DurationMs(std::max<std::int64_t>(1, options.participant_lease_ms / 4));
  }
  d.participant = factory->create_participant(static_cast<dds::DomainId_t>(options.domain_id), pqos);
  if (d.participant == nullptr) {
    Fail("dds: cannot create participant on domain " +
                             std::to_string(options.domain_id) + " with profile " +
                             options.participant_profile);
  }
  try {
    d.RegisterTypes();
    d.publisher = d.participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    if (d.publisher == nullptr) Fail("dds: cannot create publisher");
    d.subscriber = d.participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
    if (d.subscriber == nullptr) Fail("dds: cannot create subscriber");
  } catch (...) {
    d.Destroy();
    throw;
  }
  spdlog::debug("dds: participant on domain {} with profile {} ({})", options.domain_id,
                options.participant_profile, qos_file);
}

DdsNode::~DdsNode() { impl_->Destroy(); }

void DdsNode::EnableServe() {
  Impl& d = *impl_;
  try {
    const auto depth = static_cast<std::int32_t>(d.opt.sample_history_depth);
    d.MakeTopic(&d.samples_topic, d.opt.samples_topic, d.sample_type);
    d.MakeTopic(&d.batches_topic, d.opt.batches_topic, d.batch_type);
    d.MakeTopic(&d.estimates_topic, d.opt.estimates_topic, d.estimate_type);
    d.MakeTopic(&d.channel_status_topic, d.opt.channel_status_topic, d.channel_status_type);
    d.MakeTopic(&d.service_status_topic, d.opt.service_status_topic, d.service_status_type);
    d.sample_reader = d.MakeReader(d.samples_topic,
                                   d.ReaderQos("goniobias_samples_reader", depth, d.Instances(true)),
                                   d.sample_listener.get(), "AngleSamples");
    // Batches carry up to 1024 samples each: a shallower per-channel history suffices.
    // Its payloads are up to 49 KiB (1024 x 48 B): preallocating that for every slot cost
    // ~0.8 MB of RSS per channel (bench/run.sh memory). Slots start small and grow to the largest
    // batch actually seen (PREALLOCATED_WITH_REALLOC), and few are preallocated; the pool is
    // reused, so steady state does not allocate.
    dds::DataReaderQos batch_qos = d.ReaderQos("goniobias_samples_reader",
                                               std::max<std::int32_t>(2, depth / 8),
                                               d.Instances(true));
    batch_qos.endpoint().history_memory_policy =
        eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
    constexpr std::int32_t kBatchSlotsPreallocated = 64;
    batch_qos.resource_limits().allocated_samples =
        std::min(batch_qos.resource_limits().allocated_samples, kBatchSlotsPreallocated);
    d.batch_reader =
        d.MakeReader(d.batches_topic, batch_qos, d.sample_listener.get(), "AngleSampleBatches");
    dds::DataWriterQos estimate_qos =
        d.WriterQos("goniobias_estimates_writer", 1, d.Instances(false));
    d.ApplyOwnership(&estimate_qos);
    d.estimate_writer = d.MakeWriter(d.estimates_topic, estimate_qos, nullptr, "BiasEstimates");
    dds::DataWriterQos channel_status_qos =
        d.WriterQos("goniobias_status_writer", 1, d.Instances(false));
    d.ApplyOwnership(&channel_status_qos);
    d.channel_status_writer =
        d.MakeWriter(d.channel_status_topic, channel_status_qos, nullptr, "ChannelStatus");
    dds::DataWriterQos service_status_qos = d.WriterQos("goniobias_status_writer", 1, 4);
    d.ApplyOwnership(&service_status_qos);
    d.service_status_writer =
        d.MakeWriter(d.service_status_topic, service_status_qos, nullptr, "ServiceStatus");
  } catch (...) {
    d.Destroy();
    throw;
  }
}

void DdsNode::EnableSampleWriters() {
  Impl& d = *impl_;
  try {
    d.MakeTopic(&d.samples_topic, d.opt.samples_topic, d.sample_type);
    d.MakeTopic(&d.batches_topic, d.opt.batches_topic, d.batch_type);
    d.sample_writer_listener = std::make_unique<MatchCountingWriterListener>(
        &d.counters.sample_readers_matched, &d.match_mutex, &d.match_cv);
    d.sample_writer = d.MakeWriter(d.samples_topic,
                                   d.WriterQos("goniobias_samples_writer", 1, d.Instances(false)),
                                   d.sample_writer_listener.get(), "AngleSamples");
    d.batch_writer_listener = std::make_unique<MatchCountingWriterListener>(
        &d.batch_readers_matched, &d.match_mutex, &d.match_cv);
    d.batch_writer = d.MakeWriter(d.batches_topic,
                                  d.WriterQos("goniobias_samples_writer", 1, d.Instances(false)),
                                  d.batch_writer_listener.get(), "AngleSampleBatches");
  } catch (...) {
    d.Destroy();
    throw;
  }
}

void DdsNode::EnableMonitor() {
  Impl& d = *impl_;
  try {
    d.MakeTopic(&d.estimates_topic, d.opt.estimates_topic, d.estimate_type);
    d.MakeTopic(&d.channel_status_topic, d.opt.channel_status_topic, d.channel_status_type);
    d.MakeTopic(&d.service_status_topic, d.opt.service_status_topic, d.service_status_type);
    d.estimate_reader_listener = std::make_unique<MatchCountingReaderListener>(
        &d.counters.estimate_writers_matched, &d.match_mutex, &d.match_cv);
    dds::DataReaderQos estimate_qos =
        d.ReaderQos("goniobias_estimates_reader", 4, d.Instances(false));
    d.ApplyOwnership(&estimate_qos);
    d.estimate_reader = d.MakeReader(d.estimates_topic, estimate_qos,
                                     d.estimate_reader_listener.get(), "BiasEstimates");
    dds::DataReaderQos channel_status_qos =
        d.ReaderQos("goniobias_estimates_reader", 1, d.Instances(false));
    d.ApplyOwnership(&channel_status_qos);
    d.channel_status_reader =
        d.MakeReader(d.channel_status_topic, channel_status_qos, nullptr, "ChannelStatus");
    dds::DataReaderQos service_status_qos = d.ReaderQos("goniobias_estimates_reader", 1, 64);
    d.ApplyOwnership(&service_status_qos);
    d.service_status_reader =
        d.MakeReader(d.service_status_topic, service_status_qos, nullptr, "ServiceStatus");
  } catch (...) {
    d.Destroy();
    throw;
  }
}

bool DdsNode::WaitForData(std::int64_t timeout_us) {
  Impl& d = *impl_;
  const bool signalled = d.data_sem.wait(timeout_us);
  // Clear before taking: a sample arriving during the take re-signals (no lost wake-up).
  d.data_pending.store(false, std::memory_order_release);
  return signalled;
}

std::size_t DdsNode::TakeSamples(const SampleCallback& sink) {
  Impl& d = *impl_;
  // Combining guard. Release of take_again pairs with the taker's acquire exchange below; the
  // acquire on take_busy pairs with the previous taker's release, so consecutive takers see each
  // other's writes (queue producer tokens, registry). SYNC POINT.
  d.take_again.store(true, std::memory_order_release);
  std::size_t total = 0;
  while (!d.take_busy.exchange(true, std::memory_order_acquire)) {
    while (d.take_again.exchange(false, std::memory_order_acq_rel)) total += TakeAll(sink);
    d.take_busy.store(false, std::memory_order_release);
    // A mark left between our last check and the release would otherwise wait for the next call.
    if (!d.take_again.load(std::memory_order_acquire)) break;
  }
  return total;
}

void DdsNode::SetDirectSampleSink(SampleCallback sink) {
  Impl& d = *impl_;
  d.direct_sink = std::move(sink);
  d.direct_take = [this] { TakeSamples(impl_->direct_sink); };
  d.direct_enabled.store(true, std::memory_order_release);
  TakeSamples(d.direct_sink);  // whatever arrived before
}

void DdsNode::ClearDirectSampleSink() {
  Impl& d = *impl_;
  d.direct_enabled.store(false, std::memory_order_release);
  // A listener that saw `enabled` has raised the counter first: wait until every one has left.
  while (d.direct_in_listener.load(std::memory_order_acquire) != 0) std::this_thread::yield();
}

std::size_t DdsNode::TakeAll(const SampleCallback& sink) {
  // take_next_sample, not take(): on a keyed reader Fast DDS 2.9's take() walks every instance of
  // the history per call, so with 1,000 channels and a few samples per wake-up it cost ~20 us per
  // sample (bench/run.sh throughput: 34 k/s against a bare reader's 110 k/s);
  // take_next_sample finds the next unread change directly. The two sample objects are reused:
  // fixed_string ids and a vector whose capacity stays, so steady state does not allocate.
  Impl& d = *impl_;
  std::size_t delivered = 0;
  dds::SampleInfo info;
  if (d.sample_reader != nullptr) {
    goniobias::AngleSample& s = d.take_sample;
    while (d.sample_reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      InputSample in;
      in.seq = s.seq();
      in.sample.t_ns = s.t_ns();
      in.sample.beta_rad = s.beta_rad();
      in.sample.alpha_rad = s.alpha_rad();
      in.sample.sigma_beta_rad = s.sigma_beta_rad();
      in.sample.sigma_alpha_rad = s.sigma_alpha_rad();
      sink(IdView(s.channel_id()), in);
      ++delivered;
    }
  }
  if (d.batch_reader != nullptr) {
    goniobias::AngleSampleBatch& b = d.take_batch;
    while (d.batch_reader->take_next_sample(&b, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const std::string_view id = IdView(b.channel_id());
      for (const goniobias::AngleSampleItem& s : b.samples()) {
        InputSample in;
        in.seq = s.seq();
        in.sample.t_ns = s.t_ns();
        in.sample.beta_rad = s.beta_rad();
        in.sample.alpha_rad = s.alpha_rad();
        in.sample.sigma_beta_rad = s.sigma_beta_rad();
        in.sample.sigma_alpha_rad = s.sigma_alpha_rad();
        sink(id, in);
        ++delivered;
      }
    }
  }
  return delivered;
}

bool DdsNode::WriteEstimate(std::string_view channel_id, const core::BiasEstimate& e,
                            std::uint64_t estimate_seq, std::int64_t published_t_ns) {
  Impl& d = *impl_;
  if (d.estimate_writer == nullptr) return false;
  const EstimateRecord r = ToRecord(channel_id, e, estimate_seq, published_t_ns);
  core::EstimateStatus status = e.status;
  if (r.status != core::ToString(e.status)) status = core::EstimateStatus::kFitDiverged;
  goniobias::BiasEstimate w;
  FillWire(r, status, e.method, &w);
  std::lock_guard<std::mutex> lock(d.estimate_write_mutex);
  if (d.estimate_writer->write(&w)) {
    d.counters.estimates_written.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  d.counters.write_failures.fetch_add(1, std::memory_order_relaxed);
  return false;
}

bool DdsNode::WriteChannelStatus(const ChannelStatusRecord& r) {
  Impl& d = *impl_;
  if (d.channel_status_writer == nullptr) return false;
  goniobias::ChannelStatus w;
  SetId(w.channel_id(), r.channel_id);
  w.published_t_ns(r.published_t_ns);
  w.samples_received(r.samples_received);
  w.samples_accepted(r.samples_accepted);
  w.rejected_non_finite(r.rejected_non_finite);
  w.rejected_beta_out_of_range(r.rejected_beta_out_of_range);
  w.rejected_invalid_sigma(r.rejected_invalid_sigma);
  w.rejected_time_backwards(r.rejected_time_backwards);
  w.rejected_duplicate_seq(r.rejected_duplicate_seq);
  w.rejected_queue_overflow(r.rejected_queue_overflow);
  w.estimates_published(r.estimates_published);
  w.last_sample_t_ns(r.last_sample_t_ns);
  w.last_receive_t_ns(r.last_receive_t_ns);
  w.stale(r.stale);
  core::EstimateStatus st = core::EstimateStatus::kTooFewSamples;
  for (int i = 0; i <= static_cast<int>(core::EstimateStatus::kModelSensitive); ++i) {
    if (core::ToString(static_cast<core::EstimateStatus>(i)) == r.last_estimate_status) {
      st = static_cast<core::EstimateStatus>(i);
    }
  }
  w.last_estimate_status(ToWire(st));
  w.worker(r.worker);
  w.seq_gaps(r.seq_gaps);
  std::lock_guard<std::mutex> lock(d.status_write_mutex);
  if (d.channel_status_writer->write(&w)) return true;
  d.counters.write_failures.fetch_add(1, std::memory_order_relaxed);
  return false;
}

bool DdsNode::WriteServiceStatus(const ServiceStatusRecord& r) {
  Impl& d = *impl_;
  if (d.service_status_writer == nullptr) return false;
  goniobias::ServiceStatus w;
  SetId(w.service_name(), r.service_name);
  w.published_t_ns(r.published_t_ns);
  w.channels_active(r.channels_active);
  w.max_channels(r.max_channels);
  w.samples_received(r.samples_received);
  w.samples_accepted(r.samples_accepted);
  w.samples_rejected(r.samples_rejected);
  w.rejected_channel_limit(r.rejected_channel_limit);
  w.rejected_invalid_channel_id(r.rejected_invalid_channel_id);
  w.estimates_published(r.estimates_published);
  w.shutting_down(r.shutting_down);
  std::lock_guard<std::mutex> lock(d.status_write_mutex);
  if (d.service_status_writer->write(&w)) return true;
  d.counters.write_failures.fetch_add(1, std::memory_order_relaxed);
  return false;
}

bool DdsNode::WriteSample(std::string_view channel_id, const InputSample& s) {
  Impl& d = *impl_;
  if (d.sample_writer == nullptr) return false;
  goniobias::AngleSample w;
  SetId(w.channel_id(), channel_id);
  w.seq(s.seq);
  w.t_ns(s.sample.t_ns);
  w.beta_rad(s.sample.beta_rad);
  w.alpha_rad(s.sample.alpha_rad);
  w.sigma_beta_rad(s.sample.sigma_beta_rad);
  w.sigma_alpha_rad(s.sample.sigma_alpha_rad);
  std::lock_guard<std::mutex> lock(d.sample_write_mutex);
  if (d.sample_writer->write(&w)) return true;
  d.counters.write_failures.fetch_add(1, std::memory_order_relaxed);
  return false;
}

bool DdsNode::WriteBatch(std::string_view channel_id, std::span<const InputSample> samples) {
  Impl& d = *impl_;
  if (d.batch_writer == nullptr) return false;
  goniobias::AngleSampleBatch w;
  SetId(w.channel_id(), channel_id);
  const std::size_t n = std::min<std::size_t>(samples.size(), goniobias::kBatchMaxSamples);
  w.samples().resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    goniobias::AngleSampleItem& it = w.samples()[i];
    it.seq(samples[i].seq);
    it.t_ns(samples[i].sample.t_ns);
    it.beta_rad(samples[i].sample.beta_rad);
    it.alpha_rad(samples[i].sample.alpha_rad);
    it.sigma_beta_rad(samples[i].sample.sigma_beta_rad);
    it.sigma_alpha_rad(samples[i].sample.sigma_alpha_rad);
  }
  std::lock_guard<std::mutex> lock(d.sample_write_mutex);
  if (d.batch_writer->write(&w)) return true;
  d.counters.write_failures.fetch_add(1, std::memory_order_relaxed);
  return false;
}

// Takes every valid sample of `reader` in loans of up to `max` and hands each (with its info) to
// `deliver`, which returns whether it delivered it. Returns the number delivered.
template <typename T, typename Deliver>
std::size_t TakeLoaned(dds::DataReader* reader, std::int32_t max, Deliver&& deliver) {
  if (reader == nullptr) return 0;
  std::size_t n = 0;
  for (;;) {
    dds::LoanableSequence<T> data;
    dds::SampleInfoSeq infos;
    if (reader->take(data, infos, max) != ReturnCode_t::RETCODE_OK) break;
    for (dds::LoanableCollection::size_type i = 0; i < data.length(); ++i) {
      if (infos[i].valid_data && deliver(data[i], infos[i])) ++n;
    }
    reader->return_loan(data, infos);
  }
  return n;
}

std::size_t DdsNode::TakeEstimates(const std::function<void(const EstimateRecord&)>& sink) {
  Impl& d = *impl_;
  return TakeLoaned<goniobias::BiasEstimate>(
      d.estimate_reader, 1024, [&](const goniobias::BiasEstimate& w, const dds::SampleInfo& info) {
        EstimateRecord r = FromWire(w);
        if (d.opt.order_estimates_by_t_ns) {
          // The consumer keeps each channel in t_ns order across owners (docs/deploy.md).
          auto [it, inserted] = d.last_estimate_t_ns.try_emplace(r.channel_id, r.t_ns);
          if (!inserted) {
            if (r.t_ns <= it->second) {
              d.estimates_out_of_order.fetch_add(1, std::memory_order_relaxed);
              return false;
            }
            it->second = r.t_ns;
          }
        }
        r.publisher = PublisherOf(info);
        sink(r);
        return true;
      });
}

std::size_t DdsNode::TakeChannelStatus(
    const std::function<void(const ChannelStatusRecord&)>& sink) {
  Impl& d = *impl_;
  return TakeLoaned<goniobias::ChannelStatus>(
      d.channel_status_reader, 1024,
      [&](const goniobias::ChannelStatus& w, const dds::SampleInfo& info) {
        ChannelStatusRecord r;
        r.channel_id = std::string(IdView(w.channel_id()));
        r.published_t_ns = w.published_t_ns();
        r.samples_received = w.samples_received();
        r.samples_accepted = w.samples_accepted();
        r.rejected_non_finite = w.rejected_non_finite();
        r.rejected_beta_out_of_range = w.rejected_beta_out_of_range();
        r.rejected_invalid_sigma = w.rejected_invalid_sigma();
        r.rejected_time_backwards = w.rejected_time_backwards();
        r.rejected_duplicate_seq = w.rejected_duplicate_seq();
        r.rejected_queue_overflow = w.rejected_queue_overflow();
        r.estimates_published = w.estimates_published();
        r.last_sample_t_ns = w.last_sample_t_ns();
        r.last_receive_t_ns = w.last_receive_t_ns();
        r.stale = w.stale();
        r.last_estimate_status =
            r.estimates_published == 0
                ? std::string()
                : std::string(core::ToString(FromWire(w.last_estimate_status())));
        r.worker = w.worker();
        r.seq_gaps = w.seq_gaps();
        r.publisher = PublisherOf(info);
        sink(r);
        return true;
      });
}

std::size_t DdsNode::TakeServiceStatus(
    const std::function<void(const ServiceStatusRecord&)>& sink) {
  Impl& d = *impl_;
  return TakeLoaned<goniobias::ServiceStatus>(
      d.service_status_reader, 64,
      [&](const goniobias::ServiceStatus& w, const dds::SampleInfo& info) {
        ServiceStatusRecord r;
        r.service_name = std::string(IdView(w.service_name()));
        r.published_t_ns = w.published_t_ns();
        r.channels_active = w.channels_active();
        r.max_channels = w.max_channels();
        r.samples_received = w.samples_received();
        r.samples_accepted = w.samples_accepted();
        r.samples_rejected = w.samples_rejected();
        r.rejected_channel_limit = w.rejected_channel_limit();
        r.rejected_invalid_channel_id = w.rejected_invalid_channel_id();
        r.estimates_published = w.estimates_published();
        r.shutting_down = w.shutting_down();
        r.publisher = PublisherOf(info);
        sink(r);
        return true;
      });
}

bool DdsNode::WaitSampleReadersMatched(std::uint32_t n, std::int64_t timeout_ms) {
  Impl& d = *impl_;
  std::unique_lock<std::mutex> lock(d.match_mutex);
  return d.match_cv.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
    return d.counters.sample_readers_matched.load(std::memory_order_relaxed) >= n &&
           d.batch_readers_matched.load(std::memory_order_relaxed) >= n;
  });
}

bool DdsNode::WaitEstimateWritersMatched(std::uint32_t n, std::int64_t timeout_ms) {
  Impl& d = *impl_;
  std::unique_lock<std::mutex> lock(d.match_mutex);
  return d.match_cv.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
    return d.counters.estimate_writers_matched.load(std::memory_order_relaxed) >= n;
  });
}

void DdsNode::FlushWriters(std::int64_t timeout_ms) {
  Impl& d = *impl_;
  const std::int64_t deadline = SteadyMs() + timeout_ms;
  for (dds::DataWriter* w : {d.estimate_writer, d.channel_status_writer, d.service_status_writer}) {
    if (w == nullptr) continue;
    const std::int64_t left = std::max<std::int64_t>(0, deadline - SteadyMs());
    const eprosima::fastrtps::Duration_t max_wait(static_cast<std::int32_t>(left / 1000),
                                                  static_cast<std::uint32_t>((left % 1000) * 1000000));
    (void)w->wait_for_acknowledgments(max_wait);
  }
}

DdsCounters DdsNode::counters() const {
  const SharedCounters& c = impl_->counters;
  DdsCounters out;
  out.samples_lost = c.samples_lost.load(std::memory_order_relaxed);
  out.samples_rejected = c.samples_rejected.load(std::memory_order_relaxed);
  out.write_failures = c.write_failures.load(std::memory_order_relaxed);
  out.estimates_written = c.estimates_written.load(std::memory_order_relaxed);
  out.sample_writers_matched = c.sample_writers_matched.load(std::memory_order_relaxed);
  out.sample_readers_matched = c.sample_readers_matched.load(std::memory_order_relaxed);
  out.estimate_readers_matched = c.estimate_readers_matched.load(std::memory_order_relaxed);
  out.estimate_writers_matched = c.estimate_writers_matched.load(std::memory_order_relaxed);
  out.estimates_out_of_order = impl_->estimates_out_of_order.load(std::memory_order_relaxed);
  return out;
}

}  // namespace goniobias::service
