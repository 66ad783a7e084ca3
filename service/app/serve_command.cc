// `goniobias serve`: the live service, composed of its parts. One participant; SampleIngest
// takes samples on the DDS receive threads and submits them to the worker pool; workers estimate
// on the cadence and publish through DdsEstimateSink; the main thread publishes status every
// status.period_ms and waits for SIGINT/SIGTERM (sigtimedwait, no handler).
//
// Lifetimes are the declaration order (each part refers only to parts declared before it, and
// is destroyed before them); the shutdown sequence is explicit below: stop ingest (after a last
// take), drain the pool (final estimates), publish final status, wait for acknowledgments
// (bounded), then the destructors delete the entities and the participant.
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/discovery_wait.h"
#include "app/estimate_sink.h"
#include "app/fault_injection.h"
#include "app/http_endpoint.h"
#include "app/logging.h"
#include "app/metrics.h"
#include "app/pool_totals.h"
#include "app/readiness.h"
#include "app/serve_options.h"
#include "app/status_publisher.h"
#include "app/stop_signals.h"
#include "app/store_sink.h"
#include "app/window_checkpoint.h"
#include "common/clock.h"
#include "common/exit_code.h"
#include "dds/estimate_publisher.h"
#include "dds/fastdds_log.h"
#include "dds/participant.h"
#include "dds/sample_ingest.h"
#include "dds/shm_cleanup.h"
#include "dds/shm_peers.h"
#include "pool/joint_track_stage.h"
#include "pool/worker_pool.h"
#include "shard/shard_filter.h"

namespace goniobias::service {

namespace {

bool AnyWorkerStopped(const WorkerPool& pool) {
  for (std::uint32_t w = 0; w < pool.worker_count(); ++w) {
    if (pool.worker_counters(w).errors.load(std::memory_order_relaxed) > 0) return true;
  }
  return false;
}

// Failures are counted where they happen (the pool logs nothing); this logs each once, at error
// level, from the main thread: a stopped worker, and every channel an exception failed.
class FailureLog {
 public:
  explicit FailureLog(const WorkerPool& pool)
      : pool_(pool),
        worker_logged_(pool.worker_count()),
        channel_logged_(pool.registry().capacity(), 0) {}

  void Check() {
    for (std::uint32_t w = 0; w < pool_.worker_count(); ++w) {
      const WorkerCounters& c = pool_.worker_counters(w);
      if (!worker_logged_[w] && c.errors.load(std::memory_order_relaxed) > 0) {
        worker_logged_[w] = true;
        spdlog::error(
            "serve: worker {} stopped by an exception: its channels are no longer estimated; "
            "/healthz and /readyz now fail (restart the service)",
            w);
      }
      channel_errors_now_ += c.channel_errors.load(std::memory_order_relaxed);
    }
    if (channel_errors_now_ != channel_errors_seen_) {
      const std::uint32_t n = pool_.registry().size();
      for (std::uint32_t i = 0; i < n; ++i) {
        const ChannelCounters& c = pool_.channel_counters(i);
        // By generation: a slot freed after its channel expired may fail again for a new one.
        ChannelIdCopy id;
        if (!pool_.registry().CopyId(i, &id) || channel_logged_[i] == id.generation) continue;
        if (c.failed.load(std::memory_order_acquire)) {
          channel_logged_[i] = id.generation;
          spdlog::error(
              "serve: channel {} failed: {}; its samples are refused channel_error, every other "
              "channel goes on",
              id.view(), c.failure);
        }
      }
      channel_errors_seen_ = channel_errors_now_;
    }
    channel_errors_now_ = 0;
    // Expiry is counted by the pool; logged here as one line per status period, not one per
    // channel (a flood of short-lived ids would otherwise flood the log).
    const std::uint64_t expired =
        pool_.ingest_counters().channels_expired.load(std::memory_order_relaxed);
    if (expired != expired_logged_) {
      spdlog::info(
          "serve: {} channel(s) expired (no sample for {} s): final estimate and status "
          "published, slots freed ({} expired since start, {} of {} slots held)",
          expired - expired_logged_, static_cast<double>(pool_.options().channel_expiry_ns) / 1e9,
          expired, pool_.registry().live(), pool_.registry().capacity());
      expired_logged_ = expired;
    }
  }

 private:
  const WorkerPool& pool_;
  std::vector<bool> worker_logged_;
  std::vector<std::uint32_t> channel_logged_;  // generation logged per slot (0: none)
  std::uint64_t channel_errors_seen_ = 0, channel_errors_now_ = 0;
  std::uint64_t expired_logged_ = 0;
};

// Runs until a signal or max_runtime_s, publishing status on its period and writing the window
// checkpoint on its own. Returns the signal (0: max runtime reached).
int WaitForStop(StopSignals& signals, StatusPublisher& status, FailureLog& failures,
                WindowCheckpoint& checkpoint, WorkerPool& pool, std::int64_t status_period_ms,
                double max_runtime_s) {
  const std::int64_t t_start = SteadyMs();
  std::int64_t next_status = t_start + status_period_ms;
  for (;;) {
    const std::int64_t now = SteadyMs();
    if (max_runtime_s > 0 && now - t_start >= static_cast<std::int64_t>(max_runtime_s * 1000)) {
      spdlog::info("serve: max runtime reached");
      return kExitOk;
    }
    if (now >= next_status) {
      failures.Check();
      status.Publish(false, false);
      next_status = now + status_period_ms;
    }
    checkpoint.MaybeWrite(pool, now, false);
    const int sig =
        signals.Wait(std::max<std::int64_t>(1, std::min<std::int64_t>(next_status - now, 200)));
    if (sig != 0) {
      spdlog::info("serve: signal {} received, draining", sig);
      return sig;
    }
  }
}

int RunServe(const ServeFlags& flags) {
  StopSignals signals;  // before any thread exists
  const ServiceConfig cfg = ResolveServeConfig(flags);
  if (flags.print_config) {
    std::printf("%s\n", ToJson(cfg).c_str());
    return kExitOk;
  }
  SetupLogging(cfg.log_level);
  const FastDdsLogToSpdlog fastdds_log(cfg.fastdds_log_level);  // outlives every DDS entity
  PoolOptions pool_options = ToPoolOptions(cfg);
  if (const char* failpoint = std::getenv(kFailpointVariable); failpoint != nullptr) {
    pool_options.fault_hook = ParseFailpoint(failpoint, pool_options.workers);
    if (pool_options.fault_hook)
      spdlog::warn("serve: {}={} set (fault injection for tests)", kFailpointVariable, failpoint);
  }
  // Once per sensor (again only after it held no slot): called on the ingest thread.
  pool_options.on_sensor_quota = [quota = cfg.max_channels_per_sensor](std::string_view sensor) {
    spdlog::warn(
        "serve: sensor '{}' holds pool.max_channels_per_sensor = {} channels: samples of its new "
        "channels are refused (reason sensor_quota; further refusals are only counted)",
        sensor, quota);
  };
  spdlog::info(
      "serve: {} domain {} profile {} workers {} max_channels {} queue {} shard {}/{} ownership "
      "{} strength {} lease {} ms warmup {} ms security {}",
      cfg.dds.service_name, cfg.dds.domain_id, cfg.dds.participant_profile, pool_options.workers,
      cfg.max_channels, cfg.queue_capacity, cfg.shard.index, cfg.shard.count,
      cfg.ownership.exclusive ? "exclusive" : "shared", cfg.ownership.strength,
      cfg.ownership.liveliness_lease_ms, cfg.ownership.warmup_ms,
      cfg.security.enabled() ? "on" : "off");
  spdlog::debug("serve: effective config {}", ToJson(cfg));
  // Its directory is created (or the start refused) before any DDS entity exists.
  WindowCheckpoint checkpoint(cfg.checkpoint);

  if (const char* ds = std::getenv("ROS_DISCOVERY_SERVER"); ds != nullptr) {
    std::vector<std::string> missing = UnresolvedDiscoveryHosts(ds);
    if (!missing.empty()) {
      // Probes are answered while we wait: alive, not ready, and why.
      std::optional<HttpEndpoint> early;
      const std::string reason = "discovery server name '" + missing.front() + "' does not resolve";
      if (cfg.http_port > 0) {
        early.emplace(
            cfg.http_address, cfg.http_port, [] { return true; },
            [&reason] {
              return HttpEndpoint::Readiness{false, reason};
            },
            [] { return std::string("# waiting for the discovery server's name to resolve\n"); });
      }
      spdlog::warn("serve: {} (ROS_DISCOVERY_SERVER={}); retrying every second", reason, ds);
      while (!(missing = UnresolvedDiscoveryHosts(ds)).empty()) {
        if (const int sig = signals.Wait(1000); sig != 0) {
          spdlog::info("serve: signal {} while waiting for the discovery server's name", sig);
          return kExitOk;
        }
      }
      spdlog::info("serve: discovery server name resolves now; starting DDS");
    }
  }

  // A predecessor killed with -9 left its shared-memory files; a participant that reuses its
  // ports waits for Fast DDS's zombie detection, or for its peers' port health checks, before
  // data flows: the files are removed and the participant takes other ports. Harmless without SHM.
  ParticipantOptions participant_options = ParticipantOptionsFor(cfg);
  if (const ShmCleanup shm = CleanStaleShm();
      shm.segments_removed + shm.ports_removed > 0 || !shm.errors.empty()) {
    participant_options.participant_id =
        ParticipantIdAvoiding(cfg.dds.domain_id, shm.removed_ports, shm.live_ports);
    // A dead process may have created the domain's discovery port; the live ones are told
    // directly (dds/shm_peers.h).
    participant_options.shm_peer_ports = LiveMetatrafficPorts(cfg.dds.domain_id, shm.live_ports);
    spdlog::info(
        "serve: removed stale shared-memory files of dead processes from /dev/shm: {} segments, "
        "{} ports {} ({} in use by live processes){}{}{}",
        shm.segments_removed, shm.ports_removed, fmt::join(shm.removed_ports, ","), shm.in_use,
        participant_options.participant_id >= 0
            ? fmt::format("; participant id {}, away from the dead ports",
                          participant_options.participant_id)
            : std::string(),
        shm.errors.empty() ? "" : "; could not check or remove: ",
        shm.errors.empty() ? "" : shm.errors.front());
  }
  Participant participant(participant_options);
  EstimatePublisher publisher(participant, EstimatePublisherOptionsFor(cfg));
  DdsEstimateSink sink(&publisher, cfg.channel.window_samples, cfg.ownership.warmup_ms);
  // The sensor store (store.dir): loaded and every sensor's latest estimate republished before
  // the pool and ingest start, so before any new sample; then every pass is stored before its
  // sensor estimate is published (app/store_sink.h).
  std::unique_ptr<SensorStore> store;
  std::optional<StoringSink> storing;
  if (!cfg.store.dir.empty() && cfg.passes.enabled) {
    SensorStore::OpenReport report;
    store = SensorStore::Open(cfg.store.dir, &report);
    RestoreFromStore(report, &pool_options.passes);
    spdlog::info("serve: store {}: republished {} sensor estimates", report.path,
                 RepublishStoredSensors(report, publisher));
    storing.emplace(&sink, store.get(), pool_options.workers);
  } else if (!cfg.store.dir.empty()) {
    spdlog::warn("serve: store.dir {} is set but passes.enabled is false: nothing to store",
                 cfg.store.dir);
  }
  // Joint tracks (station.sensors): the stage outlives the pool (the workers hand it passes) and
  // publishes through the sink on its own thread (pool/joint_track_stage.h).
  std::optional<JointTrackStage> joint;
  if (!pool_options.passes.joint_sensors.empty()) {
    JointTrackOptions jo;
    jo.station = cfg.station.sensors;
    jo.fit.model = cfg.station.joint_model;
    jo.fit.estimate_clock_offset = cfg.station.estimate_clock_offset;
    jo.fit.max_abs_bias_rad = cfg.channel.estimator.window.max_abs_bias_rad;
    joint.emplace(std::move(jo), [&sink](const JointFit& fit, const std::array<JointState, 2>& j,
                                         const std::array<SingleSensorState, 2>& single) {
      sink.PublishJoint(fit, j, single);
    });
    sink.SetJointStage(&*joint);
    joint->Start();
    spdlog::info("serve: joint tracks on for {} station sensors ({} model{})",
                 cfg.station.sensors.size(),
                 cfg.station.joint_model == core::TrajectoryModel::kQuadratic ? "quadratic"
                                                                              : "constant_velocity",
                 cfg.station.estimate_clock_offset ? ", clock offset estimated" : "");
  }
  WorkerPool pool(pool_options, storing ? static_cast<EstimateSink*>(&*storing) : &sink);
  checkpoint.Restore(pool);  // before Start: the refilled windows' estimates are due at once
  pool.Start();
  // Shards follow sensors with the same map the workers use (pool_options.sensor_map).
  ShardFilter shard(cfg.shard.index, cfg.shard.count, &pool_options.sensor_map);
  SampleIngest ingest(participant, SampleIngestOptionsFor(cfg));
  // Other shards' samples are dropped here, before the registry: no channel state, counted apart
  // from refusals (shard_filter.h). One caller at a time (SampleIngest's guarantee), as both
  // ShardFilter::Owns and WorkerPool::Submit require.
  // Idle: the ingest thread frees the slots of expired channels while no sample comes.
  ingest.Start(
      [&](std::string_view id, const InputSample& s) {
        if (shard.Owns(id)) pool.Submit(id, s, WallNs());
      },
      [&] { pool.Reclaim(); });

  std::atomic<bool> shutting_down{false};
  std::optional<HttpEndpoint> http;
  if (cfg.http_port > 0) {
    MetricsSources sources{pool,        ingest, publisher, sink, shard, cfg.ownership.strength,
                           &participant};
    if (storing) sources.store = &*storing;
    if (joint) sources.joint = &*joint;
    const std::int64_t t_start_ms = SteadyMs();
    http.emplace(
        cfg.http_address, cfg.http_port,
        [&] { return !shutting_down.load(std::memory_order_relaxed) && !AnyWorkerStopped(pool); },
        [&, t_start_ms] {
          ReadinessInputs in;
          in.shutting_down = shutting_down.load();
          in.up_ms = SteadyMs() - t_start_ms;
          in.dds_peer =
              participant.remote_participants() > 0 || ingest.counters().sample_writers_matched > 0;
          in.checkpoint = &checkpoint;
          if (storing) in.store = &*storing;
          return ServeReadiness(pool, in);
        },
        [&, sources] { return PrometheusText(sources, shutting_down.load()); });
  }

  StatusPublisher status(cfg.dds.service_name, cfg.stale_after_ms, pool, publisher, &ingest);
  FailureLog failures(pool);
  WaitForStop(signals, status, failures, checkpoint, pool, cfg.status_period_ms,
              flags.max_runtime_s);

  const std::int64_t t_stop = SteadyMs();
  shutting_down.store(true);
  ingest.Stop();             // nothing feeds the pool after this
  pool.StopAndDrain();       // final estimates are written by the workers here
  if (joint) joint->Stop();  // fits the passes the drain closed, then publishes them
  checkpoint.MaybeWrite(pool, SteadyMs(), true);
  failures.Check();  // what failed since the last status period
  // Every channel's final status, then (once estimates and statuses are acknowledged, bounded)
  // the ServiceStatus with shutting_down = true: a reader that sees it has seen everything.
  status.PublishChannels(true);
  publisher.Flush(700);
  status.PublishService(true);
  publisher.Flush(300);
  http.reset();
  const PoolTotals t = SumPoolCounters(pool, ingest.counters().samples_sensor_not_permitted);
  spdlog::info(
      "serve: stopped after drain in {} ms: channels {} (expired {}) {} estimates {} other_shard "
      "{} held_warmup {} sensor_not_permitted {} participants_unauthorized {}",
      SteadyMs() - t_stop, t.channels_live, t.channels_expired, AccountingSummary(t), t.estimates,
      shard.other_shard_samples(), sink.held(), t.rejected_sensor_not_permitted,
      participant.participants_unauthorized());
  if (AnyWorkerStopped(pool)) {
    // A restart policy (compose, Kubernetes) sees the failure in the exit status as well.
    spdlog::error("serve: exit status 1: a worker had stopped (logged above)");
    return kExitFailure;
  }
  return kExitOk;
}  // ingest (readers), pool, sink, publisher (writers), participant, then Fast DDS's log

}  // namespace

void RegisterServeCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<ServeFlags>();
  CLI::App* cmd = app.add_subcommand(
      "serve",
      "Run the live service: subscribe AngleSamples/AngleSampleBatches, estimate S_beta per "
      "channel, publish BiasEstimates, ChannelStatus and ServiceStatus. Stops on SIGINT/SIGTERM "
      "(drains, publishes final estimates, exits 0).");
  AddServeFlags(cmd, flags.get());
  cmd->callback([flags, exit_code] { *exit_code = RunServe(*flags); });
}

}  // namespace goniobias::service
