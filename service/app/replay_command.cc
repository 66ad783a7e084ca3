// `goniobias replay`: publishes a recorded CSV or CCSDS TDM file (read by the same readers as
// `estimate`, io/recorded_data.h) into DDS, so that a recorded night runs through the live
// service. All channels are merged in time order (ties keep the file's order); each channel's seq
// counts 1, 2, ... in that order and t_ns is the file's epoch (a TDM's, TAI since 1958 in the
// reader, as POSIX ns of UTC, the wire's scale; a CSV's t_s as it is), so `serve` sees the channel
// exactly as `estimate` does. Paced at --speed times real time, or --as-fast-as-possible. Waits for
// the service's readers to match before the first sample (as `simulate`). Progress on stderr, a
// JSON summary (samples sent per channel) on stdout.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "app/commands.h"
#include "app/logging.h"
#include "app/security_flags.h"
#include "app/stop_signals.h"
#include "common/exit_code.h"
#include "config/security.h"
#include "dds/fastdds_log.h"
#include "dds/participant.h"
#include "dds/sample_writer.h"
#include "goniobias/core/types.h"
#include "io/csv_reader.h"
#include "io/tdm_reader.h"

namespace goniobias::service {

namespace {

struct ReplayFlags {
  std::string input;
  std::string format = "auto";
  int domain = 0;
  double speed = 1.0;
  bool as_fast_as_possible = false;
  std::uint32_t batch = 1;
  std::string profile = "goniobias_udp_loopback";
  std::string qos_file;
  std::string samples_topic = "AngleSamples", batches_topic = "AngleSampleBatches";
  double wait_match_s = 10.0;
  std::uint32_t wait_readers = 1;
  std::int64_t settle_ms = 250;
  std::int64_t linger_ms = 200;
  double progress_s = 2.0;
  std::string log_level = "info";
  SecurityOptions security;
  std::string sensor_id;  // secure: partition sensor.<ID>; "" = the file's one sensor
};

// The file's rows as the estimator would see them: the reader's output. False (and a
// FILE:LINE:COL message on stderr) when the file cannot be read.
bool ReadRecorded(const ReplayFlags& f, io::RecordedData* data) {
  std::ifstream file;
  std::istream* in = &std::cin;
  if (f.input != "-") {
    file.open(f.input);
    if (!file) {
      std::fprintf(stderr, "%s: cannot open file\n", f.input.c_str());
      return false;
    }
    in = &file;
  }
  std::ostringstream text_stream;
  text_stream << in->rdbuf();
  const std::string text = std::move(text_stream).str();
  const bool tdm = f.format == "tdm" || (f.format == "auto" && io::LooksLikeTdm(text));
  io::ReadError err;
  std::istringstream text_in(text);
  if (!(tdm ? io::ReadTdm(text, data, &err) : io::ReadCsv(text_in, data, &err))) {
    std::fprintf(stderr, "%s:%zu:%zu: %s\n", f.input.c_str(), err.line, err.column,
                 err.message.c_str());
    return false;
  }
  for (const std::string& note : data->notes) {
    std::fprintf(stderr, "%s: note: %s\n", f.input.c_str(), note.c_str());
  }
  for (const io::RefusedRow& r : data->refused) {
    std::fprintf(stderr, "%s:%zu: note: not replayed (channel %s): %s\n", f.input.c_str(), r.line,
                 r.channel_id.c_str(), r.reason.c_str());
  }
  return true;
}

// TDM epochs are TAI ns since 1958 (io/tdm_reader.h); the wire's t_ns counts POSIX (UTC) ns
// since 1970 (idl/goniobias.idl). Converted through the reader's own UTC formatting, so the leap
// seconds come from its table. nullopt for an instant UTC cannot express (before 1972).
std::optional<std::int64_t> TaiNsToPosixNs(std::int64_t tai_ns) {
  std::string_view reason;
  const std::optional<std::string> utc = io::TaiNsToEpoch(tai_ns, "UTC", &reason);
  if (!utc) return std::nullopt;
  std::tm tm{};
  char fraction[10] = {0};
  if (std::sscanf(utc->c_str(), "%4d-%2d-%2dT%2d:%2d:%2d.%9[0-9]", &tm.tm_year, &tm.tm_mon,
                  &tm.tm_mday, &tm.tm_hour, &tm.tm_min, &tm.tm_sec, fraction) < 6) {
    return std::nullopt;
  }
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  std::int64_t ns = 0, scale = 100'000'000;
  for (const char* c = fraction; *c != '\0' && scale > 0; ++c, scale /= 10) {
    ns += (*c - '0') * scale;
  }
  // timegm: second 60 of a leap second becomes the next minute's 0, as POSIX time repeats it.
  return static_cast<std::int64_t>(timegm(&tm)) * 1'000'000'000 + ns;
}

struct ChannelTally {
  std::uint64_t sent = 0, messages = 0, failures = 0;
  std::uint64_t seq = 0;  // last seq assigned
  std::int64_t first_t_ns = 0, last_t_ns = 0;
  std::vector<InputSample> pending;  // --batch > 1: samples not yet sent
};

int RunReplay(const ReplayFlags& f) {
  StopSignals signals;
  SetupLogging(f.log_level);
  io::RecordedData data;
  if (!ReadRecorded(f, &data)) return kExitUsage;
  std::vector<io::RecordedRow>& rows = data.rows;
  if (data.format == "tdm") {
    for (io::RecordedRow& r : rows) {
      const std::optional<std::int64_t> posix_ns = TaiNsToPosixNs(r.sample.t_ns);
      if (!posix_ns) {
        std::fprintf(stderr, "%s:%zu: epoch of channel %s cannot be expressed in UTC\n",
                     f.input.c_str(), r.line, r.channel_id.c_str());
        return kExitUsage;
      }
      r.sample.t_ns = *posix_ns;
    }
  }
  // A time beyond 2^62 ns from the epoch (core::CheckTime) cannot be paced against the others
  // (the difference overflows) and the service would refuse it time_out_of_range: not sent,
  // counted in the summary, the first one named.
  const std::size_t samples_in_file = rows.size();
  std::size_t out_of_range = 0;
  std::erase_if(rows, [&](const io::RecordedRow& r) {
    if (core::CheckTime(r.sample.t_ns)) return false;
    if (out_of_range++ == 0) {
      spdlog::warn("replay: {}:{}: channel {}: time beyond 2^62 ns from the epoch, not sent",
                   f.input, r.line, r.channel_id);
    }
    return true;
  });
  // Time order across channels; stable, so equal epochs keep the file's order.
  std::vector<std::size_t> order(rows.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return rows[a].sample.t_ns < rows[b].sample.t_ns;
  });
  std::map<std::string, ChannelTally> channels;
  for (const io::RecordedRow& r : rows) channels[r.channel_id];

  const FastDdsLogToSpdlog fastdds_log("error");  // outlives the participant
  // Built the way simulate builds its participant, so that options every producer shares (the
  // profile, the QoS file, and participant-wide settings added later) are set in one way.
  ParticipantOptions popt;
  popt.domain_id = f.domain;
  popt.qos_file = f.qos_file;
  popt.participant_profile = f.profile;
  popt.participant_name = "goniobias-replay";
  CheckSecurityOptions(f.security, "replay");
  popt.security = f.security;
  if (f.security.enabled()) {
    // One identity publishes as one sensor (its permissions grant one partition): the file's
    // channels must all be that sensor's, or the service would refuse them sensor_not_permitted.
    std::string sensor = f.sensor_id;
    for (const auto& [id, tally] : channels) {
      const std::string_view s = SensorOfChannel(id);
      if (sensor.empty()) sensor = std::string(s);
      if (s != sensor) {
        std::fprintf(stderr,
                     "%s: channel %s belongs to sensor %.*s, not %s: a secure replay publishes "
                     "as one sensor identity (split the file per sensor, or --sensor-id)\n",
                     f.input.c_str(), id.c_str(), static_cast<int>(s.size()), s.data(),
                     sensor.c_str());
        return kExitUsage;
      }
    }
    popt.publisher_partitions = {SensorPartition(sensor)};
    spdlog::info("replay: secure, publishing in partition {}", SensorPartition(sensor));
  }
  SampleWriterOptions wopt;
  wopt.topics.samples = f.samples_topic;
  wopt.topics.batches = f.batches_topic;
  wopt.max_channels = static_cast<std::uint32_t>(std::max<std::size_t>(1, channels.size()));
  std::uint64_t sent = 0, messages = 0, failures = 0;
  bool interrupted = false;
  double elapsed_s = 0.0;
  {
    Participant participant(popt);
    SampleWriter writer(participant, wopt);
    if (!writer.WaitReadersMatched(f.wait_readers,
                                   static_cast<std::int64_t>(f.wait_match_s * 1000))) {
      spdlog::warn("replay: no subscriber matched within {} s; publishing anyway", f.wait_match_s);
    } else if (f.settle_ms > 0) {
      // As in simulate: the reader may match our writer a little after we matched it, and a
      // best-effort sample sent before that is dropped.
      std::this_thread::sleep_for(std::chrono::milliseconds(f.settle_ms));
    }
    auto send = [&](const std::string& id, ChannelTally& c) {
      ++messages;
      ++c.messages;
      const bool ok = c.pending.size() == 1 ? writer.WriteSample(id, c.pending.front())
                                            : writer.WriteBatch(id, c.pending);
      if (ok) {
        sent += c.pending.size();
        c.sent += c.pending.size();
      } else {
        ++failures;
        ++c.failures;
      }
      c.pending.clear();
    };
    const std::int64_t t0_ns = order.empty() ? 0 : rows[order.front()].sample.t_ns;
    const auto start = std::chrono::steady_clock::now();
    auto last_progress = start;
    for (std::size_t i = 0; i < order.size() && !interrupted; ++i) {
      const io::RecordedRow& r = rows[order[i]];
      if (!f.as_fast_as_possible) {
        const auto due = start + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                     static_cast<double>(r.sample.t_ns - t0_ns) / f.speed));
        // A recording may pause for hours: wait in slices that a stop signal can end.
        for (auto now = std::chrono::steady_clock::now(); now < due && !interrupted;
             now = std::chrono::steady_clock::now()) {
          const auto left_ms =
              std::chrono::duration_cast<std::chrono::milliseconds>(due - now).count();
          if (left_ms < 1) {
            std::this_thread::sleep_until(due);
          } else if (signals.Wait(std::min<std::int64_t>(left_ms, 200)) != 0) {
            interrupted = true;
          }
        }
        if (interrupted) break;
      }
      ChannelTally& c = channels[r.channel_id];
      if (c.seq == 0) c.first_t_ns = r.sample.t_ns;
      c.last_t_ns = r.sample.t_ns;
      c.pending.push_back(InputSample{++c.seq, r.sample});
      if (c.pending.size() >= f.batch) send(r.channel_id, c);
      if (i % 64 == 0) {
        if (signals.Poll() != 0) interrupted = true;
        const auto now = std::chrono::steady_clock::now();
        if (f.progress_s > 0 &&
            now - last_progress >= std::chrono::duration<double>(f.progress_s)) {
          last_progress = now;
          spdlog::info("replay: {} of {} samples ({:.1f} %), file time +{:.1f} s", i + 1,
                       order.size(),
                       100.0 * static_cast<double>(i + 1) / static_cast<double>(order.size()),
                       static_cast<double>(r.sample.t_ns - t0_ns) * 1e-9);
        }
      }
    }
    for (auto& [id, c] : channels) {
      if (!c.pending.empty()) send(id, c);  // the last partial batch of each channel
    }
    elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // As in simulate: deleting the participant right after the last write can unmatch us before
    // the reader processed the last datagram.
    if (f.linger_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(f.linger_ms));
  }
  nlohmann::json per_channel = nlohmann::json::object();
  for (const auto& [id, c] : channels) {
    per_channel[id] = {{"samples_sent", c.sent},       {"messages", c.messages},
                       {"write_failures", c.failures}, {"last_seq", c.seq},
                       {"first_t_ns", c.first_t_ns},   {"last_t_ns", c.last_t_ns}};
  }
  const nlohmann::json summary = {
      {"type", "replay_summary"},
      {"input", f.input},
      {"input_format", data.format},
      {"samples_in_file", samples_in_file},
      {"samples_refused_by_reader", data.refused.size()},
      {"samples_time_out_of_range", out_of_range},
      {"samples_sent", sent},
      {"messages", messages},
      {"write_failures", failures},
      {"interrupted", interrupted},
      {"elapsed_s", elapsed_s},
      {"file_span_s", order.empty() ? 0.0
                                    : static_cast<double>(rows[order.back()].sample.t_ns -
                                                          rows[order.front()].sample.t_ns) *
                                          1e-9},
      {"channels", per_channel}};
  std::printf("%s\n", summary.dump(1).c_str());
  std::fflush(stdout);
  spdlog::info("replay: {} channels, {} samples in {} messages, {} write failures{}",
               channels.size(), sent, messages, failures, interrupted ? " (interrupted)" : "");
  return failures == 0 ? kExitOk : kExitFailure;
}

}  // namespace

void RegisterReplayCommand(CLI::App& app, int* exit_code) {
  auto f = std::make_shared<ReplayFlags>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Publish a recorded CSV or CCSDS TDM file (the formats of `estimate`) into DDS in time "
      "order: every channel's samples with seq 1, 2, ... and t_ns from the file's epochs. With "
      "`serve` (same window configuration) it gives the estimates `estimate` gives on the file. "
      "Prints a JSON summary (samples sent per channel); a malformed file exits 2 with "
      "FILE:LINE:COL: message and sends nothing.");
  cmd->add_option("--input,-i", f->input, "CSV or TDM file to replay ('-' for standard input)")
      ->required();
  cmd->add_option("--format", f->format, "input format: auto, csv or tdm (as `estimate`)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "csv", "tdm"}));
  cmd->add_option("--domain", f->domain, "DDS domain id")->required();
  CLI::Option* speed =
      cmd->add_option("--speed", f->speed, "pace: file time / wall time (1 = real time, 10 = 10x)")
          ->capture_default_str()
          ->check(CLI::PositiveNumber);
  cmd->add_flag("--as-fast-as-possible", f->as_fast_as_possible, "no pacing")->excludes(speed);
  cmd->add_option("--batch", f->batch,
                  "samples per AngleSampleBatch message, per channel (1 = one AngleSample per "
                  "message)")
      ->capture_default_str()
      ->check(CLI::Range(1u, SampleWriter::kMaxBatchSamples));
  cmd->add_option("--profile", f->profile, "participant QoS profile")->capture_default_str();
  cmd->add_option("--qos-file", f->qos_file, "XML profiles file");
  cmd->add_option("--samples-topic", f->samples_topic, "topic of single samples")
      ->capture_default_str();
  cmd->add_option("--batches-topic", f->batches_topic, "topic of sample batches")
      ->capture_default_str();
  cmd->add_option("--wait-match-s", f->wait_match_s, "wait this long for a subscriber")
      ->capture_default_str();
  cmd->add_option("--wait-readers", f->wait_readers,
                  "subscribers (service instances) to wait for before sending")
      ->capture_default_str();
  cmd->add_option("--settle-ms", f->settle_ms,
                  "after the first match, wait this long for discovery to settle")
      ->capture_default_str();
  cmd->add_option("--linger-ms", f->linger_ms,
                  "after the last sample, keep the participant this long")
      ->capture_default_str();
  cmd->add_option("--progress-s", f->progress_s,
                  "a progress line on stderr every this many seconds (0 = none)")
      ->capture_default_str();
  cmd->add_option("--log-level", f->log_level, "log level (stderr)")->capture_default_str();
  AddSecurityFlags(cmd, &f->security);
  cmd->add_option("--sensor-id", f->sensor_id,
                  "with security: publish in partition sensor.<ID> (default: the sensor of the "
                  "file's channels, which must then all be one sensor's)")
      ->group("DDS Security (all six, or none: docs/security.md)");
  cmd->callback([f, exit_code] { *exit_code = RunReplay(*f); });
}

}  // namespace goniobias::service
