// `goniobias serve`: the live service. One participant; an ingest thread takes samples from DDS
// and submits them to the worker pool; workers estimate on the cadence and publish through the
// adapter; the main thread publishes status every status.period_ms and waits for SIGINT/SIGTERM
// (sigtimedwait, no handler). Shutdown: stop ingest (after a last take), drain the pool (final
// estimates), publish final status, wait for acknowledgments (bounded), delete entities, exit 0.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "app/commands.h"
#include "app/stop_signals.h"
#include "config/service_config.h"
#include "dds/dds_node.h"
#include "pool/worker_pool.h"
#include "shard/shard_filter.h"
// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace goniobias::service {

namespace {

std::int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::int64_t SteadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Writes every estimate, except that with ownership.warmup_ms > 0 a channel's estimates are held
// back while its window is still filling: fewer than window_samples samples AND spanning less
// than warmup_ms of sample time. Stateless (the window only grows until it is full), so it needs
// no per-channel table shared between workers. Why: a restarted primary (stronger) would
// otherwise take a channel over from the standby with an estimate of a dozen samples; held back,
// it takes over once its window holds what the standby's holds (the same samples: the same
// numbers, the estimator being deterministic).
class DdsEstimateSink : public EstimateSink {
 public:
  DdsEstimateSink(std::size_t window_samples, std::int64_t warmup_ms)
      : window_samples_(window_samples), warmup_ns_(warmup_ms * 1'000'000) {}
  void set_node(DdsNode* node) { node_ = node; }
  void OnEstimate(std::string_view channel_id, std::uint32_t /*worker*/,
                  const core::BiasEstimate& e, std::uint64_t estimate_seq,
                  bool /*final_estimate*/) noexcept override {
    if (warmup_ns_ > 0 && static_cast<std::size_t>(std::max(e.n_samples_window, 0)) < window_samples_ &&
        (e.t_first_ns == 0 || e.t_last_ns - e.t_first_ns < warmup_ns_)) {
      held_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    try {
      if (node_ != nullptr) node_->WriteEstimate(channel_id, e, estimate_seq, WallNs());
    } catch (...) {
      failures_.fetch_add(1, std::memory_order_relaxed);  // counted in /metrics
    }
  }
  std::uint64_t failures() const { return failures_.load(std::memory_order_relaxed); }
  std::uint64_t held() const { return held_.load(std::memory_order_relaxed); }

 private:
  const std::size_t window_samples_;
  const std::int64_t warmup_ns_;
  DdsNode* node_ = nullptr;
  std::atomic<std::uint64_t> failures_{0};
  std::atomic<std::uint64_t> held_{0};
};

struct Totals {
  std::uint64_t received = 0, accepted = 0, estimates = 0;
  std::uint64_t rejected[kRejectReasonCount] = {};
  std::uint64_t rejected_all = 0;
};

Totals SumCounters(const WorkerPool& pool) {
  Totals t;
  const std::uint32_t n = pool.registry().size();
  for (std::uint32_t i = 0; i < n; ++i) {
    const ChannelCounters& c = pool.channel_counters(i);
    t.received += c.received.load(std::memory_order_relaxed);
    t.accepted += c.accepted.load(std::memory_order_relaxed);
    t.estimates += c.estimates.load(std::memory_order_relaxed);
    for (std::size_t r = 0; r < kRejectReasonCount; ++r) {
      t.rejected[r] += c.rejected[r].load(std::memory_order_relaxed);
    }
  }
  for (std::uint64_t r : t.rejected) t.rejected_all += r;
  t.rejected_all += pool.ingest_counters().rejected_channel_limit.load(std::memory_order_relaxed) +
                    pool.ingest_counters().rejected_invalid_channel_id.load(std::memory_order_relaxed);
  return t;
}

std::string Metrics(const WorkerPool& pool, const DdsNode& node, const DdsEstimateSink& sink,
                    const ShardFilter& shard, std::uint32_t ownership_strength,
                    bool shutting_down) {
  const Totals t = SumCounters(pool);
  const DdsCounters d = node.counters();
  std::ostringstream os;
  auto head = [&](const char* name, const char* type, const char* help) {
    os << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
  };
  head("goniobias_up", "gauge", "1 while serving, 0 while shutting down");
  os << "goniobias_up " << (shutting_down ? 0 : 1) << '\n';
  head("goniobias_channels_active", "gauge", "channels seen since start");
  os << "goniobias_channels_active " << pool.registry().size() << '\n';
  head("goniobias_channels_max", "gauge", "configured max_channels");
  os << "goniobias_channels_max " << pool.registry().capacity() << '\n';
  head("goniobias_samples_received_total", "counter", "samples of known channels received");
  os << "goniobias_samples_received_total " << t.received << '\n';
  head("goniobias_samples_accepted_total", "counter", "samples stored in a channel window");
  os << "goniobias_samples_accepted_total " << t.accepted << '\n';
  head("goniobias_samples_rejected_total", "counter", "samples refused, by reason");
  for (std::size_t r = 0; r < kRejectReasonCount; ++r) {
    os << "goniobias_samples_rejected_total{reason=\"" << ToString(static_cast<RejectReason>(r))
       << "\"} " << t.rejected[r] << '\n';
  }
  os << "goniobias_samples_rejected_total{reason=\"channel_limit\"} "
     << pool.ingest_counters().rejected_channel_limit.load(std::memory_order_relaxed) << '\n';
  os << "goniobias_samples_rejected_total{reason=\"invalid_channel_id\"} "
     << pool.ingest_counters().rejected_invalid_channel_id.load(std::memory_order_relaxed) << '\n';
  head("goniobias_samples_other_shard_total", "counter",
       "samples of channels another shard owns (not refusals: dropped before any channel state)");
  os << "goniobias_samples_other_shard_total " << shard.other_shard_samples() << '\n';
  head("goniobias_shard_index", "gauge", "this instance's shard (shard.index)");
  os << "goniobias_shard_index " << shard.index() << '\n';
  head("goniobias_shard_count", "gauge", "number of shards (shard.count)");
  os << "goniobias_shard_count " << shard.count() << '\n';
  head("goniobias_ownership_strength", "gauge", "OWNERSHIP_STRENGTH of the estimate writers");
  os << "goniobias_ownership_strength " << ownership_strength << '\n';
  head("goniobias_estimates_held_warmup_total", "counter",
       "estimates not published because the channel's window was warming up");
  os << "goniobias_estimates_held_warmup_total " << sink.held() << '\n';
  head("goniobias_estimates_total", "counter", "estimates computed");
  os << "goniobias_estimates_total " << t.estimates << '\n';
  head("goniobias_estimates_published_total", "counter", "estimates written to DDS");
  os << "goniobias_estimates_published_total " << d.estimates_written << '\n';
  head("goniobias_queue_depth", "gauge", "messages waiting in a worker queue (approximate)");
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    os << "goniobias_queue_depth{worker=\"" << w << "\"} " << pool.queue_depth(w) << '\n';
  }
  head("goniobias_queue_capacity", "gauge", "capacity of each worker queue");
  os << "goniobias_queue_capacity " << pool.options().queue_capacity << '\n';
  head("goniobias_worker_processed_total", "counter", "messages processed by a worker");
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    os << "goniobias_worker_processed_total{worker=\"" << w << "\"} "
       << pool.worker_counters(w).processed.load(std::memory_order_relaxed) << '\n';
  }
  head("goniobias_worker_busy_seconds_total", "counter", "time a worker spent processing");
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    os << "goniobias_worker_busy_seconds_total{worker=\"" << w << "\"} "
       << static_cast<double>(pool.worker_counters(w).busy_ns.load(std::memory_order_relaxed)) *
              1e-9
       << '\n';
  }
  head("goniobias_worker_channels", "gauge", "channels owned by a worker");
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    os << "goniobias_worker_channels{worker=\"" << w << "\"} "
       << pool.worker_counters(w).channels.load(std::memory_order_relaxed) << '\n';
  }
  head("goniobias_worker_errors_total", "counter", "exceptions caught in a worker (bugs)");
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    os << "goniobias_worker_errors_total{worker=\"" << w << "\"} "
       << pool.worker_counters(w).errors.load(std::memory_order_relaxed) << '\n';
  }
  head("goniobias_dds_samples_lost_total", "counter", "samples DDS reported lost before us");
  os << "goniobias_dds_samples_lost_total " << d.samples_lost << '\n';
  head("goniobias_dds_samples_rejected_total", "counter",
       "samples the DDS reader refused (resource limits)");
  os << "goniobias_dds_samples_rejected_total " << d.samples_rejected << '\n';
  head("goniobias_dds_write_failures_total", "counter", "DDS write() calls that failed");
  os << "goniobias_dds_write_failures_total " << d.write_failures + sink.failures() << '\n';
  head("goniobias_dds_sample_writers_matched", "gauge", "sample publishers matched");
  os << "goniobias_dds_sample_writers_matched " << d.sample_writers_matched << '\n';
  return os.str();
}

// Publishes ChannelStatus for channels whose counters or staleness changed since the last call
// (all of them when `force`), and one ServiceStatus.
class StatusPublisher {
 public:
  StatusPublisher(const ServiceConfig& cfg, const WorkerPool& pool, DdsNode& node)
      : cfg_(cfg), pool_(pool), node_(node), last_(pool.registry().capacity()) {}

  void Publish(bool force, bool shutting_down) {
    PublishChannels(force);
    PublishService(shutting_down);
  }

  void PublishChannels(bool force) {
    const std::int64_t now = WallNs();
    const std::int64_t stale_ns = cfg_.stale_after_ms * 1'000'000;
    const std::uint32_t n = pool_.registry().size();
    for (std::uint32_t i = 0; i < n; ++i) {
      const ChannelCounters& c = pool_.channel_counters(i);
      ChannelStatusRecord r;
      r.channel_id = std::string(pool_.registry().id(i));
      r.published_t_ns = now;
      r.samples_received = c.received.load(std::memory_order_relaxed);
      r.samples_accepted = c.accepted.load(std::memory_order_relaxed);
      auto rej = [&](RejectReason why) {
        return c.rejected[static_cast<std::size_t>(why)].load(std::memory_order_relaxed);
      };
      r.rejected_non_finite = rej(RejectReason::kNonFinite) + rej(RejectReason::kOther);
      r.rejected_beta_out_of_range = rej(RejectReason::kBetaOutOfRange);
      r.rejected_invalid_sigma = rej(RejectReason::kInvalidSigma);
      r.rejected_time_backwards = rej(RejectReason::kTimeBackwards);
      r.rejected_duplicate_seq = rej(RejectReason::kDuplicateSeq);
      r.rejected_queue_overflow = rej(RejectReason::kQueueOverflow);
      r.estimates_published = c.estimates.load(std::memory_order_relaxed);
      r.last_sample_t_ns = c.last_sample_t_ns.load(std::memory_order_relaxed);
      r.last_receive_t_ns = c.last_receive_wall_ns.load(std::memory_order_relaxed);
      r.stale = r.last_receive_t_ns == 0 || now - r.last_receive_t_ns > stale_ns;
      const std::uint8_t st = c.last_estimate_status.load(std::memory_order_relaxed);
      if (st != 0xFF) r.last_estimate_status = std::string(core::ToString(static_cast<core::EstimateStatus>(st)));
      r.worker = pool_.WorkerOf(i);
      r.seq_gaps = c.seq_gaps.load(std::memory_order_relaxed);
      Snapshot& s = last_[i];
      const std::uint64_t rejected = c.rejected_total();
      if (!force && s.valid && s.received == r.samples_received && s.rejected == rejected &&
          s.estimates == r.estimates_published && s.stale == r.stale) {
        continue;
      }
      if (node_.WriteChannelStatus(r)) {
        s = Snapshot{true, r.samples_received, rejected, r.estimates_published, r.stale};
      }
    }
  }

  void PublishService(bool shutting_down) {
    const std::int64_t now = WallNs();
    const std::uint32_t n = pool_.registry().size();
    const Totals t = SumCounters(pool_);
    ServiceStatusRecord sr;
    sr.service_name = ResolveServiceName(cfg_);
    sr.published_t_ns = now;
    sr.channels_active = n;
    sr.max_channels = pool_.registry().capacity();
    sr.samples_received = t.received;
    sr.samples_accepted = t.accepted;
    sr.samples_rejected = t.rejected_all;
    sr.rejected_channel_limit =
        pool_.ingest_counters().rejected_channel_limit.load(std::memory_order_relaxed);
    sr.rejected_invalid_channel_id =
        pool_.ingest_counters().rejected_invalid_channel_id.load(std::memory_order_relaxed);
    sr.estimates_published = t.estimates;
    sr.shutting_down = shutting_down;
    node_.WriteServiceStatus(sr);
  }

 private:
  struct Snapshot {
    bool valid = false;
    std::uint64_t received = 0, rejected = 0, estimates = 0;
    bool stale = false;
  };
  const ServiceConfig& cfg_;
  const WorkerPool& pool_;
  DdsNode& node_;
  std::vector<Snapshot> last_;
};

struct ServeFlags {
  std::string config_file;
  std::optional<int> domain;
  std::optional<std::string> profile, qos_file, log_level;
  std::optional<std::uint32_t> workers, max_channels;
  std::optional<std::size_t> queue_capacity;
  std::optional<int> http_port;
  std::optional<std::int64_t> estimate_period_ms, status_period_ms;
  std::optional<std::uint32_t> recompute_every_samples;
  std::optional<std::uint32_t> shard_index, shard_count, ownership_strength;
  std::optional<std::string> service_name;
  std::optional<std::int64_t> liveliness_lease_ms, warmup_ms;
  double max_runtime_s = 0.0;
  bool print_config = false;
};

int RunServe(const ServeFlags& f) {
  StopSignals signals;  // before any thread exists
  ServiceConfig cfg;
  if (!f.config_file.empty()) cfg = LoadServiceConfigFile(f.config_file);
  if (f.domain) cfg.dds.domain_id = *f.domain;
  if (f.profile) cfg.dds.participant_profile = *f.profile;
  if (f.qos_file) cfg.dds.qos_file = *f.qos_file;
  if (f.log_level) cfg.log_level = *f.log_level;
  if (f.workers) cfg.workers = *f.workers;
  if (f.max_channels) cfg.max_channels = *f.max_channels;
  if (f.queue_capacity) cfg.queue_capacity = *f.queue_capacity;
  if (f.http_port) cfg.http_port = *f.http_port;
  if (f.estimate_period_ms) cfg.estimate_period_ms = *f.estimate_period_ms;
  if (f.status_period_ms) cfg.status_period_ms = *f.status_period_ms;
  if (f.recompute_every_samples) cfg.channel.recompute_every_samples = *f.recompute_every_samples;
  if (f.shard_index) cfg.shard.index = *f.shard_index;
  if (f.shard_count) cfg.shard.count = *f.shard_count;
  if (f.service_name) cfg.dds.service_name = *f.service_name;
  if (f.ownership_strength) cfg.ownership.strength = *f.ownership_strength;
  if (f.liveliness_lease_ms) cfg.ownership.liveliness_lease_ms = *f.liveliness_lease_ms;
  if (f.warmup_ms) cfg.ownership.warmup_ms = *f.warmup_ms;
  std::string errors;
  if (!ValidateServiceConfig(cfg, &errors)) {
    throw std::runtime_error("invalid configuration:\n" + errors);
  }
  cfg.dds.service_name = ResolveServiceName(cfg);
  if (f.print_config) {
    std::printf("%s\n", ToJson(cfg).c_str());
    return 0;
  }
  SetupLogging(cfg.log_level);
  RouteFastDdsLogToSpdlog(cfg.fastdds_log_level);
  const PoolOptions pool_options = ToPoolOptions(cfg);
  spdlog::info(
      "serve: {} domain {} profile {} workers {} max_channels {} queue {} shard {}/{} ownership "
      "{} strength {} lease {} ms warmup {} ms",
      cfg.dds.service_name, cfg.dds.domain_id, cfg.dds.participant_profile, pool_options.workers,
      cfg.max_channels, cfg.queue_capacity, cfg.shard.index, cfg.shard.count,
      cfg.ownership.exclusive ? "exclusive" : "shared", cfg.ownership.strength,
      cfg.ownership.liveliness_lease_ms, cfg.ownership.warmup_ms);
  spdlog::debug("serve: effective config {}", ToJson(cfg));

  DdsNodeOptions dopt;
  dopt.domain_id = cfg.dds.domain_id;
  dopt.qos_file = cfg.dds.qos_file;
  dopt.participant_profile = cfg.dds.participant_profile;
  dopt.participant_name = cfg.dds.service_name;
  dopt.max_channels = cfg.max_channels;
  dopt.sample_history_depth = cfg.dds.sample_history_depth;
  dopt.samples_topic = cfg.dds.topics.samples;
  dopt.batches_topic = cfg.dds.topics.batches;
  dopt.estimates_topic = cfg.dds.topics.estimates;
  dopt.channel_status_topic = cfg.dds.topics.channel_status;
  dopt.service_status_topic = cfg.dds.topics.service_status;
  dopt.exclusive_ownership = cfg.ownership.exclusive;
  dopt.ownership_strength = cfg.ownership.strength;
  dopt.liveliness_lease_ms = cfg.ownership.liveliness_lease_ms;
  // The same lease on the participant: what moves ownership to a standby in Fast DDS 2.9.
  if (cfg.ownership.exclusive) dopt.participant_lease_ms = cfg.ownership.liveliness_lease_ms;

  int exit_code = 0;
  {
    DdsEstimateSink sink(cfg.channel.window_samples, cfg.ownership.warmup_ms);
    ShardFilter shard(cfg.shard.index, cfg.shard.count);
    // Declaration order = reverse destruction order: the pool (which calls the sink) goes before
    // the node (which owns the writers).
    DdsNode node(dopt);
    node.EnableServe();
    sink.set_node(&node);
    WorkerPool pool(pool_options, &sink);
    pool.Start();

    std::atomic<bool> ingest_stop{false};
    // Other shards' samples are dropped here, before the registry: no channel state, counted
    // apart from refusals (shard_filter.h).
    auto submit = [&](std::string_view id, const InputSample& s) {
      if (shard.Owns(id)) pool.Submit(id, s, WallNs());
    };
    // Samples are taken on the DDS receive threads as they arrive (dds_node.h: the reader history
    // must stay short); the ingest thread below only catches what arrives around start and stop.
    node.SetDirectSampleSink(submit);
    std::thread ingest([&] {
      try {
        while (!ingest_stop.load(std::memory_order_acquire)) {
          node.WaitForData(50'000);
          node.TakeSamples(submit);
        }
        node.TakeSamples(submit);  // what arrived before the stop was requested
      } catch (const std::exception& e) {
        spdlog::error("serve: ingest thread: {}", e.what());
      }
    });

    std::atomic<bool> shutting_down{false};
    std::unique_ptr<httplib::Server> http;
    std::thread http_thread;
    if (cfg.http_port > 0) {
      http = std::make_unique<httplib::Server>();
      http->Get("/healthz", [&](const httplib::Request&, httplib::Response& res) {
        const bool ok = !shutting_down.load(std::memory_order_relaxed);
        res.status = ok ? 200 : 503;
        res.set_content(ok ? "ok\n" : "shutting down\n", "text/plain");
      });
      http->Get("/metrics", [&](const httplib::Request&, httplib::Response& res) {
        res.set_content(Metrics(pool, node, sink, shard, cfg.ownership.strength,
                                shutting_down.load()),
                        "text/plain; version=0.0.4");
      });
      if (!http->bind_to_port(cfg.http_address, cfg.http_port)) {
        node.ClearDirectSampleSink();
        ingest_stop.store(true);
        ingest.join();
        throw std::runtime_error("http: cannot bind " + cfg.http_address + ":" +
                                 std::to_string(cfg.http_port));
      }
      http_thread = std::thread([&] { http->listen_after_bind(); });
      spdlog::info("serve: http on {}:{} (/healthz, /metrics)", cfg.http_address, cfg.http_port);
    }

    StatusPublisher status(cfg, pool, node);
    const std::int64_t t_start = SteadyMs();
    std::int64_t next_status = t_start + cfg.status_period_ms;
    int sig = 0;
    for (;;) {
      const std::int64_t now = SteadyMs();
      if (f.max_runtime_s > 0 && now - t_start >= static_cast<std::int64_t>(f.max_runtime_s * 1000)) {
        spdlog::info("serve: max runtime reached");
        break;
      }
      if (now >= next_status) {
        status.Publish(false, false);
        next_status = now + cfg.status_period_ms;
      }
      sig = signals.Wait(std::max<std::int64_t>(1, std::min<std::int64_t>(next_status - now, 200)));
      if (sig != 0) {
        spdlog::info("serve: signal {} received, draining", sig);
        break;
      }
    }
    const std::int64_t t_stop = SteadyMs();
    shutting_down.store(true);
    node.ClearDirectSampleSink();  // no listener feeds the pool after this
    ingest_stop.store(true, std::memory_order_release);
    ingest.join();
    pool.StopAndDrain();  // final estimates are written by the workers here
    // Every channel's final status, then (once estimates and statuses are acknowledged, bounded)
    // the ServiceStatus with shutting_down = true: a reader that sees it has seen everything.
    status.PublishChannels(true);
    node.FlushWriters(700);
    status.PublishService(true);
    node.FlushWriters(300);
    if (http) {
      http->stop();
      http_thread.join();
    }
    const Totals t = SumCounters(pool);
    spdlog::info(
        "serve: stopped after drain in {} ms: channels {} received {} accepted {} rejected {} "
        "estimates {} other_shard {} held_warmup {}",
        SteadyMs() - t_stop, pool.registry().size(), t.received, t.accepted, t.rejected_all,
        t.estimates, shard.other_shard_samples(), sink.held());
    sink.set_node(nullptr);
  }  // pool joined, then node: delete_contained_entities(), delete_participant()
  ShutdownFastDdsLog();
  return exit_code;
}

}  // namespace

void SetupLogging(const std::string& level) {
  static bool done = false;
  if (!done) {
    auto logger = spdlog::stderr_color_mt("goniobias");
    spdlog::set_default_logger(logger);
    spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
    done = true;
  }
  spdlog::set_level(spdlog::level::from_str(level));
}

void RegisterServeCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<ServeFlags>();
  CLI::App* cmd = app.add_subcommand(
      "serve",
      "Run the live service: subscribe AngleSamples/AngleSampleBatches, estimate S_beta per "
      "channel, publish BiasEstimates, ChannelStatus and ServiceStatus. Stops on SIGINT/SIGTERM "
      "(drains, publishes final estimates, exits 0).");
  cmd->add_option("--config", flags->config_file, "JSON config file (deploy/config/goniobias.json)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--domain", flags->domain, "DDS domain id (0..232), overrides dds.domain_id");
  cmd->add_option("--profile", flags->profile,
                  "participant QoS profile: goniobias_udp_loopback, goniobias_udp, goniobias_shm, "
                  "goniobias_default");
  cmd->add_option("--qos-file", flags->qos_file, "XML profiles file (default deploy/qos/...)");
  cmd->add_option("--workers", flags->workers, "worker threads (0 = cores)");
  cmd->add_option("--max-channels", flags->max_channels, "channels beyond this are refused");
  cmd->add_option("--queue-capacity", flags->queue_capacity, "messages per worker queue");
  cmd->add_option("--http-port", flags->http_port, "HTTP /healthz and /metrics port (0 = off)");
  cmd->add_option("--estimate-period-ms", flags->estimate_period_ms,
                  "wall-clock re-estimation period for channels with new samples");
  cmd->add_option("--recompute-every", flags->recompute_every_samples,
                  "re-estimate every K accepted samples");
  cmd->add_option("--status-period-ms", flags->status_period_ms, "status topic period");
  cmd->add_option("--log-level", flags->log_level, "trace debug info warn error critical off");
  cmd->add_option("--shard-index", flags->shard_index,
                  "this instance's shard K in [0, N): it estimates the channels whose stable hash "
                  "maps to K (shard.index)");
  cmd->add_option("--shard-count", flags->shard_count, "number of shards N >= 1 (shard.count)");
  cmd->add_option("--service-name", flags->service_name,
                  "ServiceStatus key and participant name (dds.service_name; default goniobias, "
                  "or goniobias-K-of-N when sharded)");
  cmd->add_option("--ownership-strength", flags->ownership_strength,
                  "OWNERSHIP_STRENGTH of the estimate/status writers; the strongest live replica "
                  "of a shard is the one readers see (ownership.strength)");
  cmd->add_option("--liveliness-lease-ms", flags->liveliness_lease_ms,
                  "AUTOMATIC liveliness lease of those writers: fail-over time to a standby "
                  "(ownership.liveliness_lease_ms)");
  cmd->add_option("--warmup-ms", flags->warmup_ms,
                  "hold a channel's estimates until its window is full or spans this much sample "
                  "time (ownership.warmup_ms; 0 = off)");
  cmd->add_option("--max-runtime-s", flags->max_runtime_s,
                  "stop by itself after this long (0 = run until a signal)");
  cmd->add_flag("--print-config", flags->print_config,
                "print the effective configuration as JSON and exit");
  cmd->callback([flags, exit_code] { *exit_code = RunServe(*flags); });
}

}  // namespace goniobias::service
