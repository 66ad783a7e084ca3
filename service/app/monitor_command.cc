// `goniobias monitor`: subscribes to BiasEstimates (TRANSIENT_LOCAL: the latest estimate of every
// channel arrives at once) and optionally the status topics; shows a refreshing table on a
// terminal or one JSON object per line (--json). Bounded by --count, --duration-s,
// --until-channels or a signal.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "app/commands.h"
#include "app/stop_signals.h"
#include "dds/dds_node.h"

namespace goniobias::service {

namespace {

struct MonitorFlags {
  int domain = 0;
  double duration_s = 0;
  std::uint64_t count = 0;
  bool json = false;
  bool status = false;
  bool until_shutdown = false;
  std::uint32_t shutdowns = 1;  // --until-shutdown: distinct services that must announce it
  std::uint32_t until_channels = 0;
  std::uint32_t min_n_samples = 0;
  std::uint32_t max_channels = 65536;
  std::string profile = "goniobias_udp_loopback";
  std::string qos_file;
  std::string estimates_topic = "BiasEstimates", channel_status_topic = "ChannelStatus",
              service_status_topic = "ServiceStatus";
  std::string log_level = "warn";
  bool shared_ownership = false;
  bool unordered = false;
};

constexpr double kRadToArcsec = 180.0 / 3.14159265358979323846 * 3600.0;

nlohmann::json ToJson(const EstimateRecord& r) {
  return {{"type", "estimate"},
          {"channel_id", r.channel_id},
          {"status", r.status},
          {"s_beta_rad", r.s_beta_rad},
          {"sigma_s_beta_rad", r.sigma_s_beta_rad},
          {"n_samples", r.n_samples},
          {"t_ns", r.t_ns},
          {"t_first_ns", r.t_first_ns},
          {"method", r.method},
          {"crlb_sigma_s_beta_rad", r.crlb_sigma_s_beta_rad},
          {"chi2", r.chi2},
          {"dof", r.dof},
          {"plane_inclination_rad", r.plane_inclination_rad},
          {"plane_node_rad", r.plane_node_rad},
          {"drift_lr_chi2", r.drift_lr_chi2},
          {"triple_s_beta_rad", r.triple_s_beta_rad},
          {"triple_sigma_s_beta_rad", r.triple_sigma_s_beta_rad},
          {"n_triples_used", r.n_triples_used},
          {"n_triples_rejected", r.n_triples_rejected},
          {"estimate_seq", r.estimate_seq},
          {"published_t_ns", r.published_t_ns},
          {"arc_rad", r.arc_rad},
          {"n_samples_window", r.n_samples_window},
          {"n_outliers", r.n_outliers},
          {"change_point_t_ns", r.change_point_t_ns},
          {"fit_s_beta_rad", r.fit_s_beta_rad},
          {"fit_sigma_s_beta_rad", r.fit_sigma_s_beta_rad},
          {"reason", r.reason},
          {"publisher", r.publisher}};
}

nlohmann::json ToJson(const ChannelStatusRecord& r) {
  return {{"type", "channel_status"},
          {"channel_id", r.channel_id},
          {"published_t_ns", r.published_t_ns},
          {"samples_received", r.samples_received},
          {"samples_accepted", r.samples_accepted},
          {"rejected",
           {{"non_finite", r.rejected_non_finite},
            {"beta_out_of_range", r.rejected_beta_out_of_range},
            {"invalid_sigma", r.rejected_invalid_sigma},
            {"time_backwards", r.rejected_time_backwards},
            {"duplicate_seq", r.rejected_duplicate_seq},
            {"queue_overflow", r.rejected_queue_overflow}}},
          {"estimates_published", r.estimates_published},
          {"last_sample_t_ns", r.last_sample_t_ns},
          {"last_receive_t_ns", r.last_receive_t_ns},
          {"stale", r.stale},
          {"last_estimate_status", r.last_estimate_status},
          {"worker", r.worker},
          {"seq_gaps", r.seq_gaps},
          {"publisher", r.publisher}};
}

nlohmann::json ToJson(const ServiceStatusRecord& r) {
  return {{"type", "service_status"},
          {"service_name", r.service_name},
          {"published_t_ns", r.published_t_ns},
          {"channels_active", r.channels_active},
          {"max_channels", r.max_channels},
          {"samples_received", r.samples_received},
          {"samples_accepted", r.samples_accepted},
          {"samples_rejected", r.samples_rejected},
          {"rejected_channel_limit", r.rejected_channel_limit},
          {"rejected_invalid_channel_id", r.rejected_invalid_channel_id},
          {"estimates_published", r.estimates_published},
          {"shutting_down", r.shutting_down},
          {"publisher", r.publisher}};
}

void PrintTable(const std::map<std::string, EstimateRecord>& latest, std::uint64_t received,
                double elapsed_s) {
  std::printf("\033[H\033[2J");  // home + clear
  std::printf("goniobias monitor  %.1f s  estimates received %llu  channels %zu\n\n", elapsed_s,
              static_cast<unsigned long long>(received), latest.size());
  std::printf("%-24s %-16s %14s %12s %8s %8s\n", "channel", "status", "S_beta arcsec",
              "sigma arcsec", "n", "seq");
  std::size_t shown = 0;
  std::map<std::string, int> by_status;
  for (const auto& [id, r] : latest) {
    ++by_status[r.status];
    if (shown++ >= 40) continue;
    std::printf("%-24s %-16s %14.3f %12.3f %8u %8llu\n", id.c_str(), r.status.c_str(),
                r.s_beta_rad * kRadToArcsec, r.sigma_s_beta_rad * kRadToArcsec, r.n_samples,
                static_cast<unsigned long long>(r.estimate_seq));
  }
  if (latest.size() > 40) std::printf("... %zu more channels\n", latest.size() - 40);
  std::printf("\nby status:");
  for (const auto& [s, n] : by_status) std::printf("  %s %d", s.c_str(), n);
  std::printf("\n");
  std::fflush(stdout);
}

int RunMonitor(const MonitorFlags& f) {
  StopSignals signals;
  SetupLogging(f.log_level);
  RouteFastDdsLogToSpdlog("error");
  DdsNodeOptions dopt;
  dopt.domain_id = f.domain;
  dopt.qos_file = f.qos_file;
  dopt.participant_profile = f.profile;
  dopt.participant_name = "goniobias-monitor";
  dopt.max_channels = f.max_channels;
  dopt.estimates_topic = f.estimates_topic;
  dopt.channel_status_topic = f.channel_status_topic;
  dopt.service_status_topic = f.service_status_topic;
  dopt.exclusive_ownership = !f.shared_ownership;
  dopt.order_estimates_by_t_ns = !f.unordered;
  const bool table = !f.json && isatty(STDOUT_FILENO);
  std::map<std::string, EstimateRecord> latest;
  std::set<std::string> complete;  // channels with an estimate of >= min_n_samples samples
  std::uint64_t received = 0;
  double elapsed = 0.0;
  std::uint64_t out_of_order = 0;
  std::set<std::string> shut_down;  // service names that announced shutting_down
  {
    DdsNode node(dopt);
    node.EnableMonitor();
    const auto start = std::chrono::steady_clock::now();
    auto last_draw = start - std::chrono::seconds(10);
    bool done = false;
    while (!done) {
      node.TakeEstimates([&](const EstimateRecord& r) {
        if (f.count > 0 && received >= f.count) return;
        ++received;
        if (f.json) std::printf("%s\n", ToJson(r).dump().c_str());
        if (r.n_samples >= f.min_n_samples) complete.insert(r.channel_id);
        latest[r.channel_id] = r;
      });
      if (f.status) {
        node.TakeChannelStatus([&](const ChannelStatusRecord& r) {
          if (f.json) std::printf("%s\n", ToJson(r).dump().c_str());
        });
      }
      if (f.status || f.until_shutdown) {
        node.TakeServiceStatus([&](const ServiceStatusRecord& r) {
          if (f.json && f.status) std::printf("%s\n", ToJson(r).dump().c_str());
          if (r.shutting_down) shut_down.insert(r.service_name);
          if (f.until_shutdown && shut_down.size() >= f.shutdowns) done = true;
        });
      }
      if (f.json) std::fflush(stdout);
      const auto now = std::chrono::steady_clock::now();
      elapsed = std::chrono::duration<double>(now - start).count();
      if (table && now - last_draw >= std::chrono::seconds(1)) {
        PrintTable(latest, received, elapsed);
        last_draw = now;
      }
      if (f.count > 0 && received >= f.count) done = true;
      if (f.until_channels > 0 && complete.size() >= f.until_channels) done = true;
      if (f.duration_s > 0 && elapsed >= f.duration_s) done = true;
      if (signals.Wait(20) != 0) done = true;
    }
    out_of_order = node.counters().estimates_out_of_order;
  }
  // On stderr, so that stdout stays one record per estimate/status: what the consumer-side t_ns
  // order dropped (an artefact of a fail-over or take-over between replicas).
  std::fprintf(stderr, "%s\n",
               nlohmann::json{{"type", "monitor_summary"},
                              {"estimates_delivered", received},
                              {"estimates_out_of_order_dropped", out_of_order}}
                   .dump()
                   .c_str());
  if (table) PrintTable(latest, received, elapsed);
  if (!f.json && !table) {
    // Not a terminal and not JSON: one summary line per channel.
    for (const auto& [id, r] : latest) {
      std::printf("%s %s s_beta_arcsec=%.3f sigma_arcsec=%.3f n=%u\n", id.c_str(),
                  r.status.c_str(), r.s_beta_rad * kRadToArcsec, r.sigma_s_beta_rad * kRadToArcsec,
                  r.n_samples);
    }
  }
  std::fflush(stdout);
  ShutdownFastDdsLog();
  return 0;
}

}  // namespace

void RegisterMonitorCommand(CLI::App& app, int* exit_code) {
  auto f = std::make_shared<MonitorFlags>();
  CLI::App* cmd = app.add_subcommand(
      "monitor",
      "Subscribe to BiasEstimates and show the latest estimate per channel (a refreshing table "
      "on a terminal; --json: one JSON object per line per estimate received).");
  cmd->add_option("--domain", f->domain, "DDS domain id")->required();
  cmd->add_option("--duration-s", f->duration_s, "stop after this long (0 = no limit)");
  cmd->add_option("--count", f->count, "stop after this many estimates (0 = no limit)");
  cmd->add_flag("--json", f->json, "JSON lines on stdout");
  cmd->add_flag("--status", f->status, "also print ChannelStatus and ServiceStatus (JSON mode)");
  cmd->add_flag("--until-shutdown", f->until_shutdown,
                "stop when the service announces its shutdown (after its final estimates)");
  cmd->add_option("--until-channels", f->until_channels,
                  "stop once this many distinct channels had an estimate (see --min-n-samples)");
  cmd->add_option("--min-n-samples", f->min_n_samples,
                  "only estimates from at least this many samples count for --until-channels");
  cmd->add_option("--max-channels", f->max_channels, "instances the reader can hold");
  cmd->add_option("--profile", f->profile, "participant QoS profile");
  cmd->add_option("--qos-file", f->qos_file, "XML profiles file");
  cmd->add_option("--estimates-topic", f->estimates_topic, "estimates topic name");
  cmd->add_option("--channel-status-topic", f->channel_status_topic, "channel status topic name");
  cmd->add_option("--service-status-topic", f->service_status_topic, "service status topic name");
  cmd->add_option("--shutdowns", f->shutdowns,
                  "with --until-shutdown: stop once this many distinct services announced their "
                  "shutdown (the shards of a sharded service)");
  cmd->add_option("--log-level", f->log_level, "log level (stderr)");
  cmd->add_flag("--shared-ownership", f->shared_ownership,
                "SHARED instead of EXCLUSIVE readers (for a service run with "
                "ownership.exclusive = false)");
  cmd->add_flag("--unordered", f->unordered,
                "deliver every estimate received, also one whose t_ns is not newer than the "
                "channel's last (default: such estimates are dropped and counted)");
  cmd->callback([f, exit_code] { *exit_code = RunMonitor(*f); });
}

}  // namespace goniobias::service
