// `goniobias monitor`: subscribes to BiasEstimates (TRANSIENT_LOCAL: the latest estimate of every
// channel arrives at once), SensorBiasEstimates and PassBiasEstimates (every sensor's latest
// estimate, every channel's latest passes) and optionally the status topics; shows a refreshing
// table on a terminal or one JSON object per line (--json). Bounded by --count, --duration-s,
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
#include "app/logging.h"
#include "app/security_flags.h"
#include "app/stop_signals.h"
#include "common/exit_code.h"
#include "dds/fastdds_log.h"
#include "dds/monitor_reader.h"
#include "dds/participant.h"
#include "dds/records.h"
#include "goniobias/core/types.h"

namespace goniobias::service {

namespace {

struct MonitorFlags {
  int domain = 0;
  double duration_s = 0;
  std::uint64_t count = 0;
  bool json = false;
  bool status = false;
  bool sensors = false;    // JSON: also the sensor and pass lines
  bool corrected = false;  // JSON: also one corrected_sample line per corrected sample
  bool until_shutdown = false;
  std::uint32_t shutdowns = 1;  // --until-shutdown: distinct services that must announce it
  std::uint32_t until_channels = 0;
  std::uint32_t min_n_samples = 0;
  std::uint32_t max_channels = 65536;
  std::string profile = "goniobias_udp_loopback";
  std::string qos_file;
  std::string estimates_topic = "BiasEstimates", channel_status_topic = "ChannelStatus",
              service_status_topic = "ServiceStatus";
  std::string sensor_estimates_topic = "SensorBiasEstimates",
              pass_estimates_topic = "PassBiasEstimates";
  std::string corrected_samples_topic = "CorrectedAngleSamples";
  std::string log_level = "warn";
  bool exclusive_ownership = false;
  bool unordered = false;
  SecurityOptions security;
};

using core::kRadToArcsec;

// One JSON object per line: the record's fields (dds/records.h) plus its "type".
template <typename Record>
std::string JsonLine(const char* type, const Record& r) {
  nlohmann::json j = r;
  j["type"] = type;
  return j.dump();
}

// The station view: one line per sensor (its passes combined), after the channels.
void PrintSensors(const std::map<std::string, SensorEstimateRecord>& sensors,
                  std::uint64_t passes_received) {
  std::printf("\nsensors %zu  passes received %llu\n", sensors.size(),
              static_cast<unsigned long long>(passes_received));
  std::printf("%-24s %-14s %14s %12s %6s %6s %12s %14s %12s %6s\n", "sensor", "status",
              "S_beta arcsec", "sigma arcsec", "used", "seen", "chi2/thresh", "S_alpha arcsec",
              "sigma arcsec", "joint");
  for (const auto& [id, r] : sensors) {
    // S_alpha only from an ok joint fit (docs/two_sensor.md "Live"); "-" without one.
    const bool alpha = r.joint_fits_ok > 0;
    std::printf("%-24s %-14s %14.3f %12.3f %6u %6u %5.1f/%-6.1f %14s %12s %2u/%-3u\n", id.c_str(),
                std::string(core::ToString(r.status)).c_str(), r.s_beta_rad * kRadToArcsec,
                r.sigma_s_beta_rad * kRadToArcsec, r.passes_used, r.passes_seen, r.consistency_chi2,
                r.consistency_threshold,
                alpha ? std::to_string(r.s_alpha_rad * kRadToArcsec).c_str() : "-",
                alpha ? std::to_string(r.sigma_s_alpha_rad * kRadToArcsec).c_str() : "-",
                r.joint_fits_ok, r.joint_fits);
  }
}

void PrintTable(const std::map<std::string, EstimateRecord>& latest, std::uint64_t received,
                double elapsed_s, const std::map<std::string, SensorEstimateRecord>& sensors,
                std::uint64_t passes_received) {
  std::printf("\033[H\033[2J");  // home + clear
  std::printf("goniobias monitor  %.1f s  estimates received %llu  channels %zu\n\n", elapsed_s,
              static_cast<unsigned long long>(received), latest.size());
  std::printf("%-24s %-16s %14s %12s %8s %8s\n", "channel", "status", "S_beta arcsec",
              "sigma arcsec", "n", "seq");
  std::size_t shown = 0;
  std::map<std::string, int> by_status;
  for (const auto& [id, r] : latest) {
    const std::string status(core::ToString(r.status));
    ++by_status[status];
    if (shown++ >= 40) continue;
    std::printf("%-24s %-16s %14.3f %12.3f %8u %8llu\n", id.c_str(), status.c_str(),
                r.s_beta_rad * kRadToArcsec, r.sigma_s_beta_rad * kRadToArcsec, r.n_samples,
                static_cast<unsigned long long>(r.estimate_seq));
  }
  if (latest.size() > 40) std::printf("... %zu more channels\n", latest.size() - 40);
  std::printf("\nby status:");
  for (const auto& [s, n] : by_status) std::printf("  %s %d", s.c_str(), n);
  std::printf("\n");
  if (!sensors.empty()) PrintSensors(sensors, passes_received);
  std::fflush(stdout);
}

int RunMonitor(const MonitorFlags& f) {
  StopSignals signals;
  SetupLogging(f.log_level);
  const FastDdsLogToSpdlog fastdds_log("error");  // outlives the participant
  ParticipantOptions popt;
  popt.domain_id = f.domain;
  popt.qos_file = f.qos_file;
  popt.participant_profile = f.profile;
  popt.participant_name = "goniobias-monitor";
  CheckSecurityOptions(f.security, "monitor");
  popt.security = f.security;
  MonitorReaderOptions ropt;
  ropt.topics.estimates = f.estimates_topic;
  ropt.topics.channel_status = f.channel_status_topic;
  ropt.topics.service_status = f.service_status_topic;
  ropt.topics.sensor_estimates = f.sensor_estimates_topic;
  ropt.topics.pass_estimates = f.pass_estimates_topic;
  ropt.topics.corrected_samples = f.corrected_samples_topic;
  ropt.corrected = f.corrected;
  ropt.max_channels = f.max_channels;
  ropt.exclusive_ownership = f.exclusive_ownership;
  ropt.order_estimates = !f.unordered;
  const bool table = !f.json && isatty(STDOUT_FILENO);
  std::map<std::string, EstimateRecord> latest;
  std::set<std::string> complete;  // channels with an estimate of >= min_n_samples samples
  std::map<std::string, SensorEstimateRecord> sensors;  // latest per sensor
  std::uint64_t received = 0, passes_received = 0;
  double elapsed = 0.0;
  std::uint64_t out_of_order = 0;
  std::uint64_t corrected_received = 0;
  std::uint32_t corrected_matched = 0;
  std::set<std::string> shut_down;  // service names that announced shutting_down
  {
    Participant participant(popt);
    MonitorReader reader(participant, ropt);
    const auto start = std::chrono::steady_clock::now();
    auto last_draw = start - std::chrono::seconds(10);
    bool done = false;
    while (!done) {
      reader.TakeEstimates([&](const EstimateRecord& r) {
        if (f.count > 0 && received >= f.count) return;
        ++received;
        if (f.json) std::printf("%s\n", JsonLine("estimate", r).c_str());
        if (r.n_samples >= f.min_n_samples) complete.insert(r.channel_id);
        latest[r.channel_id] = r;
      });
      // Before the service status: the service acknowledges these before it announces its
      // shutdown, so a reader that sees shutting_down has taken them already.
      reader.TakeSensorEstimates([&](const SensorEstimateRecord& r) {
        if (f.json && f.sensors) std::printf("%s\n", JsonLine("sensor_estimate", r).c_str());
        sensors[r.sensor_id] = r;
      });
      reader.TakePassEstimates([&](const PassEstimateRecord& r) {
        ++passes_received;
        if (f.json && f.sensors) std::printf("%s\n", JsonLine("pass_estimate", r).c_str());
      });
      if (f.corrected) {
        // The stream is VOLATILE: a consumer (a test) waits for this line before samples flow.
        if (const std::uint32_t m = reader.counters().corrected_writers_matched;
            f.json && m != corrected_matched) {
          std::printf(
              "%s\n",
              nlohmann::json{{"type", "corrected_writers_matched"}, {"writers", m}}.dump().c_str());
          corrected_matched = m;
        }
        reader.TakeCorrectedSamples([&](const CorrectedSampleRecord& r) {
          ++corrected_received;
          if (f.json) std::printf("%s\n", JsonLine("corrected_sample", r).c_str());
        });
      }
      if (f.status) {
        reader.TakeChannelStatus([&](const ChannelStatusRecord& r) {
          if (f.json) std::printf("%s\n", JsonLine("channel_status", r).c_str());
        });
      }
      if (f.status || f.until_shutdown) {
        reader.TakeServiceStatus([&](const ServiceStatusRecord& r) {
          if (f.json && f.status) std::printf("%s\n", JsonLine("service_status", r).c_str());
          if (r.shutting_down) shut_down.insert(r.service_name);
          if (f.until_shutdown && shut_down.size() >= f.shutdowns) done = true;
        });
      }
      if (f.json) std::fflush(stdout);
      const auto now = std::chrono::steady_clock::now();
      elapsed = std::chrono::duration<double>(now - start).count();
      if (table && now - last_draw >= std::chrono::seconds(1)) {
        PrintTable(latest, received, elapsed, sensors, passes_received);
        last_draw = now;
      }
      if (f.count > 0 && received >= f.count) done = true;
      if (f.until_channels > 0 && complete.size() >= f.until_channels) done = true;
      if (f.duration_s > 0 && elapsed >= f.duration_s) done = true;
      if (signals.Wait(20) != 0) done = true;
    }
    out_of_order = reader.counters().estimates_out_of_order;
  }
  // On stderr, so that stdout stays one record per estimate/status: what the consumer-side order
  // dropped (DDS duplicates, an artefact of a fail-over or take-over between replicas).
  std::fprintf(stderr, "%s\n",
               nlohmann::json{{"type", "monitor_summary"},
                              {"estimates_delivered", received},
                              {"estimates_out_of_order_dropped", out_of_order},
                              {"corrected_samples_received", corrected_received}}
                   .dump()
                   .c_str());
  if (table) PrintTable(latest, received, elapsed, sensors, passes_received);
  if (!f.json && !table) {
    // Not a terminal and not JSON: one summary line per channel.
    for (const auto& [id, r] : latest) {
      std::printf("%s %s s_beta_arcsec=%.3f sigma_arcsec=%.3f n=%u\n", id.c_str(),
                  std::string(core::ToString(r.status)).c_str(), r.s_beta_rad * kRadToArcsec,
                  r.sigma_s_beta_rad * kRadToArcsec, r.n_samples);
    }
    for (const auto& [id, r] : sensors) {
      std::printf(
          "sensor %s %s s_beta_arcsec=%.3f sigma_arcsec=%.3f passes_used=%u "
          "passes_seen=%u method=%s s_alpha_arcsec=%.3f sigma_s_alpha_arcsec=%.3f "
          "joint_fits=%u joint_fits_ok=%u\n",
          id.c_str(), std::string(core::ToString(r.status)).c_str(), r.s_beta_rad * kRadToArcsec,
          r.sigma_s_beta_rad * kRadToArcsec, r.passes_used, r.passes_seen, r.method.c_str(),
          r.s_alpha_rad * kRadToArcsec, r.sigma_s_alpha_rad * kRadToArcsec, r.joint_fits,
          r.joint_fits_ok);
    }
  }
  std::fflush(stdout);
  return kExitOk;
}

}  // namespace

void RegisterMonitorCommand(CLI::App& app, int* exit_code) {
  auto f = std::make_shared<MonitorFlags>();
  CLI::App* cmd = app.add_subcommand(
      "monitor",
      "Subscribe to BiasEstimates, SensorBiasEstimates and PassBiasEstimates and show the latest "
      "estimate per channel and per sensor (a refreshing table on a terminal; --json: one JSON "
      "object per line per estimate received; with --sensors also \"type\" sensor_estimate and "
      "pass_estimate lines).");
  cmd->add_option("--domain", f->domain, "DDS domain id")->required();
  cmd->add_option("--duration-s", f->duration_s, "stop after this long (0 = no limit)");
  cmd->add_option("--count", f->count, "stop after this many estimates (0 = no limit)");
  cmd->add_flag("--json", f->json, "JSON lines on stdout");
  cmd->add_flag("--status", f->status, "also print ChannelStatus and ServiceStatus (JSON mode)");
  // Opt-in, as --status: consumers of the JSON lines read every line without "type" filtering
  // as an estimate.
  cmd->add_flag("--sensors", f->sensors,
                "also print SensorBiasEstimates and PassBiasEstimates (JSON mode; the table and "
                "the summary always show the sensors)");
  cmd->add_flag("--corrected", f->corrected,
                "also read CorrectedAngleSamples (BEST_EFFORT): JSON mode, one \"type\" "
                "corrected_sample line per sample, and a corrected_writers_matched line when the "
                "writer count changes; the count is in the summary on stderr");
  cmd->add_option("--corrected-samples-topic", f->corrected_samples_topic,
                  "corrected samples topic name");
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
  cmd->add_option("--sensor-estimates-topic", f->sensor_estimates_topic,
                  "sensor estimates topic name");
  cmd->add_option("--pass-estimates-topic", f->pass_estimates_topic, "pass estimates topic name");
  cmd->add_option("--shutdowns", f->shutdowns,
                  "with --until-shutdown: stop once this many distinct services announced their "
                  "shutdown (the shards of a sharded service)");
  cmd->add_option("--log-level", f->log_level, "log level (stderr)");
  cmd->add_flag("--exclusive-ownership", f->exclusive_ownership,
                "EXCLUSIVE instead of SHARED readers, for a service run with "
                "ownership.exclusive = true (a standby pair)");
  cmd->add_flag("--unordered", f->unordered,
                "deliver every estimate received, also one older than the channel's last "
                "(default: such estimates are dropped and counted; order: the same service "
                "instance by estimate_seq, a restarted instance always, a concurrent replica by "
                "t_ns)");
  AddSecurityFlags(cmd, &f->security);
  cmd->callback([f, exit_code] { *exit_code = RunMonitor(*f); });
}

}  // namespace goniobias::service
