// `goniobias simulate`: publishes a synthetic station (app/simulator.h) over DDS at a paced rate
// and prints the truth it used (JSON on stdout, and to --truth-out). Waits for the service's
// readers to match before the first sample (condition with a deadline, not a sleep).
#include <spdlog/spdlog.h>

#include <chrono>
#include <fstream>
#include <memory>
#include <thread>
#include <vector>

#include "app/commands.h"
#include "app/logging.h"
#include "app/security_flags.h"
#include "app/simulator.h"
#include "app/stop_signals.h"
#include "common/clock.h"
#include "common/exit_code.h"
#include "dds/fastdds_log.h"
#include "dds/participant.h"
#include "dds/sample_writer.h"
#include "goniobias/core/types.h"

namespace goniobias::service {

namespace {

struct SimulateFlags {
  int domain = 0;
  SimulatorOptions sim;
  std::string truth_out;
  std::vector<std::string> faults;  // nan, dup (or duplicates), backwards, dropout, nonplanar
  std::uint32_t batch = 1;
  std::uint32_t writer_history = 0;  // SampleWriterOptions::history_depth
  std::string profile = "goniobias_udp_loopback";
  std::string qos_file;
  std::string samples_topic = "AngleSamples", batches_topic = "AngleSampleBatches";
  double wait_match_s = 10.0;
  std::uint32_t wait_readers = 1;
  std::int64_t settle_ms = 250;
  std::int64_t linger_ms = 200;
  bool quiet_truth = false;
  std::string log_level = "info";
  SecurityOptions security;
  std::string sensor_id;  // secure: partition sensor.<ID>; "" = the sensor of --prefix
};

// The names --faults accepts (checked by CLI11 before RunSimulate).
const std::vector<std::string> kFaultNames = {
    "nan", "dup", "duplicates", "backwards", "dropout", "nonplanar", "future", "absurd", "reorder"};

FaultKinds ParseFaults(const std::vector<std::string>& names) {
  FaultKinds k;
  for (const std::string& n : names) {
    if (n == "nan") k.nan = true;
    if (n == "dup" || n == "duplicates") k.duplicate = true;
    if (n == "backwards") k.backwards = true;
    if (n == "dropout") k.dropout = true;
    if (n == "nonplanar") k.nonplanar = true;
    if (n == "future") k.future = true;
    if (n == "absurd") k.absurd = true;
    if (n == "reorder") k.reorder = true;
  }
  return k;
}

int RunSimulate(SimulateFlags f) {
  StopSignals signals;
  SetupLogging(f.log_level);
  const FastDdsLogToSpdlog fastdds_log("error");  // outlives the participant
  f.sim.faults = ParseFaults(f.faults);
  if (f.sim.t0_ns == 0) f.sim.t0_ns = WallNs();
  Simulator sim(f.sim);

  ParticipantOptions popt;
  popt.domain_id = f.domain;
  popt.qos_file = f.qos_file;
  popt.participant_profile = f.profile;
  popt.participant_name = "goniobias-simulate";
  CheckSecurityOptions(f.security, "simulate");
  popt.security = f.security;
  if (f.security.enabled()) {
    // The partition the permissions grant this sensor's identity; the service refuses samples
    // of channels that are not this sensor's (docs/security.md).
    const std::string sensor =
        f.sensor_id.empty() ? std::string(SensorOfChannel(f.sim.channel_prefix)) : f.sensor_id;
    popt.publisher_partitions = {SensorPartition(sensor)};
    spdlog::info("simulate: secure, publishing in partition {}", SensorPartition(sensor));
  }
  SampleWriterOptions wopt;
  wopt.topics.samples = f.samples_topic;
  wopt.topics.batches = f.batches_topic;
  wopt.max_channels = f.sim.channels;
  wopt.history_depth = f.writer_history;
  std::uint64_t sent = 0, messages = 0, failures = 0;
  bool interrupted = false;
  {
    Participant participant(popt);
    SampleWriter writer(participant, wopt);
    if (!writer.WaitReadersMatched(f.wait_readers,
                                   static_cast<std::int64_t>(f.wait_match_s * 1000))) {
      spdlog::warn("simulate: no subscriber matched within {} s; publishing anyway",
                   f.wait_match_s);
    } else if (f.settle_ms > 0) {
      // Our writer matched the reader; the reader may match our writer a little later, and a
      // best-effort sample sent before that is dropped by the reader. Discovery settles fast on
      // loopback; this is a bound, not a synchronisation.
      std::this_thread::sleep_for(std::chrono::milliseconds(f.settle_ms));
    }
    const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / f.sim.rate_hz));
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::vector<InputSample>> pending(f.sim.channels);
    std::vector<InputSample> out;
    const std::uint64_t ticks = sim.total_ticks();
    for (std::uint64_t tick = 0; tick < ticks && !interrupted; ++tick) {
      std::this_thread::sleep_until(start + period * static_cast<std::int64_t>(tick));
      const bool flush = (tick + 1) % f.batch == 0 || tick + 1 == ticks;
      for (std::uint32_t k = 0; k < f.sim.channels; ++k) {
        out.clear();
        sim.Emit(k, tick, &out);
        const std::string& id = sim.truth()[k].channel_id;
        if (f.batch == 1) {
          for (const InputSample& s : out) {
            ++messages;
            if (writer.WriteSample(id, s))
              ++sent;
            else
              ++failures;
          }
        } else {
          pending[k].insert(pending[k].end(), out.begin(), out.end());
          if (flush && !pending[k].empty()) {
            ++messages;
            if (writer.WriteBatch(id, pending[k]))
              sent += pending[k].size();
            else
              ++failures;
            pending[k].clear();
          }
        }
      }
      if (tick % 16 == 0 && signals.Poll() != 0) interrupted = true;
    }
    // Deleting the participant right after the last write can unmatch us at the reader before
    // it processed our last datagram; a short linger lets best-effort data land first.
    if (f.linger_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(f.linger_ms));
  }
  spdlog::info("simulate: {} channels, {} samples in {} messages, {} write failures{}",
               f.sim.channels, sent, messages, failures, interrupted ? " (interrupted)" : "");
  const std::string truth = sim.TruthJson();
  if (!f.truth_out.empty()) {
    std::ofstream o(f.truth_out);
    o << truth << '\n';
    if (!o) throw std::runtime_error("simulate: cannot write " + f.truth_out);
  }
  if (!f.quiet_truth) std::printf("%s\n", truth.c_str());
  return kExitOk;
}

}  // namespace

void RegisterSimulateCommand(CLI::App& app, int* exit_code) {
  auto f = std::make_shared<SimulateFlags>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Publish synthetic planar channels with known S_beta, S_alpha and noise over DDS, with "
      "optional faults; print the truth used as JSON.");
  cmd->add_option("--domain", f->domain, "DDS domain id")->required();
  cmd->add_option("--channels", f->sim.channels, "number of channels")->required();
  cmd->add_option("--rate-hz", f->sim.rate_hz, "samples per second per channel")->required();
  cmd->add_option("--duration-s", f->sim.duration_s, "length of the run")->required();
  cmd->add_option("--truth-out", f->truth_out, "write the truth JSON to this file");
  cmd->add_option("--seed", f->sim.seed, "random seed (deterministic truth and noise)");
  cmd->add_option("--prefix", f->sim.channel_prefix, "channel id prefix (ids are PREFIX00000..)");
  cmd->add_option("--batch", f->batch,
                  "samples per AngleSampleBatch message (1 = one AngleSample per message)")
      ->check(CLI::Range(1u, SampleWriter::kMaxBatchSamples));
  cmd->add_option(
      "--sigma-arcsec",
      [f](const std::vector<std::string>& v) {
        const double a = std::stod(v.at(0)) * core::kArcsecToRad;
        f->sim.sigma_beta_rad = f->sim.sigma_alpha_rad = a;
        return true;
      },
      "noise 1-sigma of both angles, arcsec (default 10)");
  cmd->add_option(
      "--arc-deg",
      [f](const std::vector<std::string>& v) {
        f->sim.arc_rad = std::stod(v.at(0)) * core::kDegToRad;
        return true;
      },
      "alpha swept over the run, degrees (default 90)");
  cmd->add_flag("!--send-sigmas", f->sim.send_sigmas,
                "send sigma 0 (the service's default sigmas apply)");
  cmd->add_option(
         "--faults", f->faults,
         "comma list of nan,dup,backwards,dropout,nonplanar,future (a sample stamped in 2100), "
         "absurd (sigma 1e300 or 1e-300, alpha 1e300), reorder (a sample sent after the next one)")
      ->delimiter(',')
      ->check(CLI::IsMember(kFaultNames));
  cmd->add_option("--fault-channels", f->sim.fault_channels,
                  "the first N channels get the faults (the others stay clean)");
  cmd->add_option("--fault-rate", f->sim.fault_rate, "fault probability per sample (0..1)");
  cmd->add_option("--profile", f->profile, "participant QoS profile");
  cmd->add_option("--qos-file", f->qos_file, "XML profiles file");
  cmd->add_option("--samples-topic", f->samples_topic, "topic of single samples");
  cmd->add_option("--batches-topic", f->batches_topic, "topic of sample batches");
  cmd->add_option("--writer-history", f->writer_history,
                  "keep the last N samples per channel, RELIABLE + TRANSIENT_LOCAL, so that a "
                  "restarted service with dds.refill_history_depth >= N takes them again (default "
                  "0: best effort, no history)")
      ->check(CLI::Range(0u, 100000u));
  cmd->add_option("--wait-match-s", f->wait_match_s, "wait this long for a subscriber");
  cmd->add_option("--wait-readers", f->wait_readers,
                  "subscribers (service instances) to wait for before sending (default 1)");
  cmd->add_option("--settle-ms", f->settle_ms,
                  "after the first match, wait this long for discovery to settle (default 250)");
  cmd->add_option("--linger-ms", f->linger_ms,
                  "after the last sample, keep the participant this long (default 200)");
  cmd->add_flag("--no-truth-stdout", f->quiet_truth, "do not print the truth on stdout");
  cmd->add_option("--log-level", f->log_level, "log level");
  AddSecurityFlags(cmd, &f->security);
  cmd->add_option("--sensor-id", f->sensor_id,
                  "with security: publish in partition sensor.<ID> (default: the sensor of "
                  "--prefix, the part before its first '/')")
      ->group("DDS Security (all six, or none: docs/security.md)");
  cmd->callback([f, exit_code] { *exit_code = RunSimulate(*f); });
}

}  // namespace goniobias::service
