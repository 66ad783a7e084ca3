// Raw Fast DDS load generator and counting subscriber: the transport ceiling against which the
// service's throughput is measured. Same types, topics and QoS profiles as the service
// (deploy/qos/goniobias_qos.xml); nothing else in the loop.
//
//   transport_bench pub --domain N --channels K [--batch B] [--duration-s T] [--rate-hz R]
//                       [--profile P] [--wait-readers M]
//   transport_bench sub --domain N --channels K [--batch B] [--duration-s T] [--profile P]
//   transport_bench est --domain N --channels K [--duration-s T] [--profile P]
//
// pub writes K channels round robin, B samples per message (B = 1: AngleSample on AngleSamples;
// B > 1: AngleSampleBatch on AngleSampleBatches), as fast as write() returns (R = 0) or paced to R
// samples/s in total. It waits for M matched readers first (never a fixed sleep), then runs T
// seconds. sub counts samples taken from the first one to T seconds after it. Both print one JSON
// line: {"role":..., "samples":..., "messages":..., "seconds":..., "samples_per_s":...}.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/clock.h"
#include "config/security.h"
#include "goniobias.h"
#include "goniobias/core/synthetic.h"
#include "goniobiasPubSubTypes.h"

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

namespace {

std::atomic<bool> g_stop{false};

using goniobias::service::WallNs;

// p50 / p99 / max of latencies in microseconds (sorts a copy).
std::string LatencyJson(std::vector<double> us) {
  if (us.empty()) return "null";
  std::sort(us.begin(), us.end());
  auto q = [&](double p) {
    return us[static_cast<std::size_t>(p * static_cast<double>(us.size() - 1))];
  };
  char buf[160];
  std::snprintf(buf, sizeof buf, "{\"n\":%zu,\"p50_us\":%.1f,\"p99_us\":%.1f,\"max_us\":%.1f}",
                us.size(), q(0.5), q(0.99), us.back());
  return buf;
}
extern "C" void OnSignal(int) { g_stop.store(true, std::memory_order_relaxed); }

struct Options {
  int domain = 0;
  int channels = 100;
  int batch = 1;
  double duration_s = 10.0;
  double rate_hz = 0.0;
  int wait_readers = 1;
  double wait_timeout_s = 30.0;
  std::string profile = "goniobias_shm";
  std::string qos_file = GONIOBIAS_QOS_FILE;
  // DDS Security: a PKI as scripts/make-test-pki.sh writes it and the identity to use ("" =
  // plain). Secure pub publishes sensor A's channels (A/bench-NNNNN) in partition sensor.A; secure
  // sub reads partition sensor.* (the service's grant).
  std::string pki_dir, identity;
  bool secure() const { return !pki_dir.empty(); }
};

// Owns the participant and everything in it (RAII; the factory deletes contained entities).
class Node {
 public:
  explicit Node(const Options& o) {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    if (f->load_XML_profiles_file(o.qos_file) != ReturnCode_t::RETCODE_OK)
      throw std::runtime_error("cannot load QoS profiles from " + o.qos_file);
    if (o.secure()) {
      // From the profile, then the security properties (as dds/participant.cc does).
      fdds::DomainParticipantQos pqos;
      if (f->get_participant_qos_from_profile(o.profile, pqos) != ReturnCode_t::RETCODE_OK)
        throw std::runtime_error("no participant profile " + o.profile);
      for (auto& [name, value] : goniobias::service::SecurityProperties(
               goniobias::service::TestPkiIdentity(o.pki_dir, o.identity))) {
        pqos.properties().properties().emplace_back(name, value);
      }
      participant_ = f->create_participant(o.domain, pqos);
    } else {
      participant_ = f->create_participant_with_profile(o.domain, o.profile);
    }
    if (participant_ == nullptr) throw std::runtime_error("cannot create participant " + o.profile);
  }
  ~Node() {
    if (participant_ != nullptr) {
      participant_->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    }
  }
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;
  fdds::DomainParticipant* participant() { return participant_; }

  // The input topic of the service: AngleSampleBatches when batched, else AngleSamples, with its
  // type registered. Null on failure (the caller throws).
  fdds::Topic* SampleTopic(bool batched) {
    type_ = fdds::TypeSupport(
        batched ? static_cast<fdds::TopicDataType*>(new goniobias::AngleSampleBatchPubSubType())
                : new goniobias::AngleSamplePubSubType());
    type_.register_type(participant_);
    return participant_->create_topic(batched ? "AngleSampleBatches" : "AngleSamples",
                                      type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  }

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::TypeSupport type_;
};

// Resource limits sized for K channels (the default allows 10 instances: docs/fastdds.md).
template <typename Qos>
void SizeLimits(Qos& q, int channels, int depth) {
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  q.resource_limits().max_instances = channels;
  q.resource_limits().max_samples_per_instance = depth;
  q.resource_limits().max_samples = channels * depth;
}

void Print(const char* role, const Options& o, std::uint64_t samples, std::uint64_t messages,
           double seconds, std::uint64_t write_failures, const std::string& latency = "null") {
  std::printf(
      "{\"role\":\"%s\",\"profile\":\"%s\",\"channels\":%d,\"batch\":%d,\"samples\":%llu,"
      "\"messages\":%llu,\"seconds\":%.3f,\"samples_per_s\":%.1f,\"write_failures\":%llu,"
      "\"latency\":%s}\n",
      role, o.profile.c_str(), o.channels, o.batch, static_cast<unsigned long long>(samples),
      static_cast<unsigned long long>(messages), seconds,
      seconds > 0 ? static_cast<double>(samples) / seconds : 0.0,
      static_cast<unsigned long long>(write_failures), latency.c_str());
  std::fflush(stdout);
}

class MatchCounter : public fdds::DataWriterListener {
 public:
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    matched.store(s.current_count, std::memory_order_release);
  }
  std::atomic<int> matched{0};
};

int RunPub(const Options& o) {
  Node node(o);
  const bool batched = o.batch > 1;
  fdds::Topic* topic = node.SampleTopic(batched);
  fdds::PublisherQos pub_qos = fdds::PUBLISHER_QOS_DEFAULT;
  if (o.secure()) pub_qos.partition().push_back("sensor.A");
  fdds::Publisher* pub = node.participant()->create_publisher(pub_qos);
  if (topic == nullptr || pub == nullptr) throw std::runtime_error("cannot create topic/publisher");
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  pub->get_datawriter_qos_from_profile("goniobias_samples_writer", wq);
  SizeLimits(wq, o.channels, 1);
  MatchCounter listener;
  fdds::DataWriter* writer = pub->create_datawriter(topic, wq, &listener);
  if (writer == nullptr) throw std::runtime_error("cannot create data writer");

  const auto wait_end = Clock::now() + std::chrono::duration<double>(o.wait_timeout_s);
  while (listener.matched.load(std::memory_order_acquire) < o.wait_readers && !g_stop &&
         Clock::now() < wait_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (listener.matched.load() < o.wait_readers) {
    std::fprintf(stderr, "transport_bench pub: only %d of %d readers matched\n",
                 listener.matched.load(), o.wait_readers);
    return 3;
  }

  // Per-channel planar tracks (S_beta 0.1 deg), one sample per second of track time.
  struct Channel {
    std::string id;
    double inclination_rad, node_rad;
    std::uint64_t seq = 0;
  };
  std::vector<Channel> chans;
  for (int c = 0; c < o.channels; ++c) {
    char id[32];
    std::snprintf(id, sizeof id, o.secure() ? "A/bench-%05d" : "bench-%05d", c);
    chans.push_back({id, (20.0 + (c % 50)) * goniobias::core::kDegToRad,
                     (7.0 * c) * goniobias::core::kDegToRad});
  }
  auto fill = [&](Channel& ch, auto& item) {
    // 4 mrad of phase per sample: a 256-sample window spans ~59 deg of arc (a well-observed pass;
    // shorter arcs make every estimate a weak-geometry one and cost the drift search).
    const double phase = 4e-3 * static_cast<double>(ch.seq);
    const auto d = goniobias::core::PlaneDirection(ch.inclination_rad, ch.node_rad, phase);
    item.seq(++ch.seq);
    // Sample epoch = the wall clock at write time, so that readers on this host can measure
    // write-to-receive (and the service write-to-estimate) latency from t_ns alone.
    item.t_ns(WallNs());
    item.beta_rad(d.beta_rad + 0.1 * goniobias::core::kDegToRad);
    item.alpha_rad(d.alpha_rad);
    item.sigma_beta_rad(0.0);
    item.sigma_alpha_rad(0.0);
  };

  std::uint64_t samples = 0, messages = 0, failures = 0;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(o.duration_s);
  goniobias::AngleSample one;
  goniobias::AngleSampleBatch batch;
  batch.samples().resize(static_cast<std::size_t>(o.batch));
  std::size_t next = 0;
  while (!g_stop) {
    const auto now = Clock::now();
    if (now >= end) break;
    if (o.rate_hz > 0) {  // pace: never ahead of rate * elapsed
      const double due = o.rate_hz * std::chrono::duration<double>(now - start).count();
      if (static_cast<double>(samples) >= due) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        continue;
      }
    }
    Channel& ch = chans[next];
    next = (next + 1) % chans.size();
    bool ok = false;
    if (batched) {
      batch.channel_id(ch.id);
      for (auto& item : batch.samples()) fill(ch, item);
      ok = writer->write(&batch);
    } else {
      one.channel_id(ch.id);
      fill(ch, one);
      ok = writer->write(&one);
    }
    if (ok) {
      samples += static_cast<std::uint64_t>(o.batch);
      ++messages;
    } else {
      ++failures;
    }
  }
  const double secs = std::chrono::duration<double>(Clock::now() - start).count();
  Print("pub", o, samples, messages, secs, failures);
  return 0;
}

class CountingReader : public fdds::DataReaderListener {
 public:
  explicit CountingReader(bool batched) : batched_(batched) {}
  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    if (batched_) {
      while (reader->take_next_sample(&batch_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || batch_.samples().empty()) continue;
        Count(batch_.samples().size(), batch_.samples().back().t_ns());
      }
    } else {
      while (reader->take_next_sample(&one_, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) Count(1, one_.t_ns());
      }
    }
  }
  // Listener thread only (Fast DDS calls on_data_available from one thread per reader).
  void Count(std::size_t n, long long t_ns) {
    constexpr std::size_t kMaxLatencySamples = 200000;
    if ((messages.load(std::memory_order_relaxed) & 15) == 0 &&
        latency_us.size() < kMaxLatencySamples) {
      latency_us.push_back(static_cast<double>(WallNs() - t_ns) * 1e-3);
    }
    if (first_ns.load(std::memory_order_relaxed) == 0) {
      first_ns.store(Clock::now().time_since_epoch().count(), std::memory_order_relaxed);
    }
    samples.fetch_add(n, std::memory_order_relaxed);
    messages.fetch_add(1, std::memory_order_relaxed);
  }
  std::atomic<std::uint64_t> samples{0}, messages{0};
  std::atomic<std::int64_t> first_ns{0};
  std::vector<double> latency_us;  // read after the listener is detached

 private:
  bool batched_;
  goniobias::AngleSample one_;
  goniobias::AngleSampleBatch batch_;
};

int RunSub(const Options& o) {
  Node node(o);
  const bool batched = o.batch > 1;
  fdds::Topic* topic = node.SampleTopic(batched);
  fdds::SubscriberQos sub_qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  if (o.secure()) sub_qos.partition().push_back("sensor.*");
  fdds::Subscriber* sub = node.participant()->create_subscriber(sub_qos);
  if (topic == nullptr || sub == nullptr)
    throw std::runtime_error("cannot create topic/subscriber");
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  sub->get_datareader_qos_from_profile("goniobias_samples_reader", rq);
  SizeLimits(rq, o.channels, 64);  // the service's default sample_history_depth
  CountingReader listener(batched);
  fdds::DataReader* reader = sub->create_datareader(topic, rq, &listener);
  if (reader == nullptr) throw std::runtime_error("cannot create data reader");
  // Count for duration_s from the first sample (or give up after the wait timeout).
  const auto give_up = Clock::now() + std::chrono::duration<double>(o.wait_timeout_s);
  while (!g_stop && listener.first_ns.load() == 0 && Clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto start = Clock::now();
  while (!g_stop && Clock::now() - start < std::chrono::duration<double>(o.duration_s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  reader->set_listener(nullptr);
  const double secs = listener.first_ns.load() == 0
                          ? 0.0
                          : std::chrono::duration<double>(Clock::now().time_since_epoch() -
                                                          Clock::duration(listener.first_ns.load()))
                                .count();
  Print("sub", o, listener.samples.load(), listener.messages.load(), secs, 0,
        LatencyJson(listener.latency_us));
  return 0;
}

// Subscribes to the service's BiasEstimates and measures, per estimate, the service-side latency
// published_t_ns - t_ns (t_ns = the newest sample used, stamped with the wall clock by `pub`).
class EstimateLatencyReader : public fdds::DataReaderListener {
 public:
  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&e_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      count.fetch_add(1, std::memory_order_relaxed);
      constexpr std::size_t kMaxLatencySamples = 200000;
      if (e_.t_ns() > 0 && latency_us.size() < kMaxLatencySamples) {
        latency_us.push_back(static_cast<double>(e_.published_t_ns() - e_.t_ns()) * 1e-3);
      }
    }
  }
  std::atomic<std::uint64_t> count{0};
  std::vector<double> latency_us;

 private:
  goniobias::BiasEstimate e_;
};

int RunEst(const Options& o) {
  Node node(o);
  fdds::TypeSupport type(new goniobias::BiasEstimatePubSubType());
  type.register_type(node.participant());
  fdds::Topic* topic = node.participant()->create_topic("BiasEstimates", type.get_type_name(),
                                                        fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* sub = node.participant()->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (topic == nullptr || sub == nullptr)
    throw std::runtime_error("cannot create topic/subscriber");
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  sub->get_datareader_qos_from_profile("goniobias_estimates_reader", rq);
  SizeLimits(rq, o.channels, 1);
  EstimateLatencyReader listener;
  fdds::DataReader* reader = sub->create_datareader(topic, rq, &listener);
  if (reader == nullptr) throw std::runtime_error("cannot create data reader");
  const auto start = Clock::now();
  while (!g_stop && Clock::now() - start < std::chrono::duration<double>(o.duration_s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  reader->set_listener(nullptr);
  Print("est", o, listener.count.load(), listener.count.load(),
        std::chrono::duration<double>(Clock::now() - start).count(), 0,
        LatencyJson(listener.latency_us));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Raw Fast DDS load generator (pub) and counting subscriber (sub): the transport "
      "ceiling for goniobias throughput benchmarks."};
  app.require_subcommand(1);
  Options o;
  for (const char* name : {"pub", "sub", "est"}) {
    const std::string n = name;
    CLI::App* cmd = app.add_subcommand(
        name, n == "pub"   ? "publish K channels as fast as possible (or paced)"
              : n == "sub" ? "count samples received; latency write -> receive"
                           : "receive the service's estimates; latency newest sample -> publish");
    cmd->add_option("--domain", o.domain, "DDS domain id")->capture_default_str();
    cmd->add_option("--channels", o.channels, "channel count (keys)")->capture_default_str();
    cmd->add_option("--batch", o.batch, "samples per message (1 = AngleSample)")
        ->capture_default_str()
        ->check(CLI::Range(1, 1024));
    cmd->add_option("--duration-s", o.duration_s, "seconds to run / count")->capture_default_str();
    cmd->add_option("--profile", o.profile, "participant profile")->capture_default_str();
    cmd->add_option("--qos-file", o.qos_file, "XML profiles file")->capture_default_str();
    cmd->add_option("--wait-timeout-s", o.wait_timeout_s, "give up waiting for peers after")
        ->capture_default_str();
    cmd->add_option("--pki", o.pki_dir, "DDS Security: PKI folder (scripts/make-test-pki.sh)");
    cmd->add_option("--identity", o.identity,
                    "DDS Security: identity in --pki (pub: sensor_A, sub: service, est: consumer)");
    if (std::string(name) == "pub") {
      cmd->add_option("--rate-hz", o.rate_hz, "total samples/s (0 = as fast as possible)")
          ->capture_default_str();
      cmd->add_option("--wait-readers", o.wait_readers, "matched readers to wait for")
          ->capture_default_str();
    }
  }
  CLI11_PARSE(app, argc, argv);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  try {
    if (app.got_subcommand("pub")) return RunPub(o);
    if (app.got_subcommand("sub")) return RunSub(o);
    return RunEst(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "transport_bench: error: %s\n", e.what());
    return 1;
  }
}
