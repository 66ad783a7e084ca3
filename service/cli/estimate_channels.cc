// `goniobias estimate`'s work: every channel of a recorded file, its passes and its summary
// (channel_summary.h), the sensors' combinations of their passes and, with a station file, the
// joint tracks (estimate_command.h, EstimateChannels).
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <unordered_map>

#include "cli/channel_summary.h"
#include "cli/estimate_command.h"
#include "cli/estimate_report.h"
#include "cli/joint_tracks.h"

namespace goniobias::cli {
namespace {

using nlohmann::json;

// At most this many line numbers are listed per refusal reason (the count is always complete).
constexpr std::size_t kMaxListedLines = 20;

// What t_first_s/t_last_s count for a TDM input (tdm_reader.h converts every TIME_SYSTEM to it).
constexpr const char* kTdmTimeScale = "TAI seconds since 1958-01-01T00:00:00 TAI";

}  // namespace

json EstimateChannels(const CsvData& data, const EstimateSettings& settings,
                      std::vector<EstimatedChannel>* estimated) {
  if (estimated != nullptr) estimated->clear();
  // Group row indices by channel; channels in order of the first line naming them (a row, or an
  // observation the reader refused).
  std::unordered_map<std::string, std::vector<std::size_t>> by_channel;
  std::unordered_map<std::string, std::vector<std::size_t>> refused_by_channel;
  std::unordered_map<std::string, std::size_t> first_line;
  auto seen = [&](const std::string& id, std::size_t line) {
    auto [it, inserted] = first_line.try_emplace(id, line);
    if (!inserted) it->second = std::min(it->second, line);
  };
  std::vector<std::string> order;
  for (std::size_t i = 0; i < data.rows.size(); ++i) {
    auto [it, inserted] = by_channel.try_emplace(data.rows[i].channel_id);
    if (inserted) order.push_back(data.rows[i].channel_id);
    it->second.push_back(i);
    seen(data.rows[i].channel_id, data.rows[i].line);
  }
  for (std::size_t i = 0; i < data.refused.size(); ++i) {
    auto [it, inserted] = refused_by_channel.try_emplace(data.refused[i].channel_id);
    if (inserted && !by_channel.contains(data.refused[i].channel_id)) {
      order.push_back(data.refused[i].channel_id);
    }
    it->second.push_back(i);
    seen(data.refused[i].channel_id, data.refused[i].line);
  }
  std::stable_sort(order.begin(), order.end(), [&](const std::string& a, const std::string& b) {
    return first_line[a] < first_line[b];
  });
  const bool progress = order.size() >= 100 && isatty(STDERR_FILENO) != 0;
  json channels = json::array();
  core::PassConfig pass_config = settings.passes;
  pass_config.estimator = settings.estimator;
  // Per channel (in `order`), its passes; per sensor, its channels in order of first appearance.
  std::vector<std::vector<core::PassEstimate>> channel_passes(order.size());
  std::vector<std::string> sensor_order;
  std::unordered_map<std::string, std::vector<std::size_t>> sensor_channels;
  std::vector<core::Sample> samples;
  std::vector<core::Sample> samples_as_read;  // alpha not normalized: what --tdm-out writes
  // With a station file: every channel's samples and single-sensor estimate, for the joint fits.
  std::vector<std::vector<core::Sample>> kept_samples;
  std::vector<JointTrackInput> joint_inputs;
  for (std::size_t c = 0; c < order.size(); ++c) {
    std::vector<std::size_t>& idx = by_channel[order[c]];
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
      return data.rows[a].sample.t_ns < data.rows[b].sample.t_ns;
    });
    samples.clear();
    samples_as_read.clear();
    std::map<std::string, std::pair<std::size_t, std::vector<std::size_t>>> refused;
    std::size_t n_refused = 0;
    auto refuse = [&](const std::string& reason, std::size_t line) {
      auto& [count, lines] = refused[reason];
      ++count;
      ++n_refused;
      if (lines.size() < kMaxListedLines) lines.push_back(line);
    };
    for (std::size_t i : refused_by_channel[order[c]]) {
      refuse(data.refused[i].reason, data.refused[i].line);
    }
    bool placeholder_sigma = false;  // a sample took a default nobody declared
    for (std::size_t i : idx) {
      core::Sample s = data.rows[i].sample;
      placeholder_sigma = placeholder_sigma ||
                          (s.sigma_beta_rad == 0.0 && !settings.default_sigma_beta_declared) ||
                          (s.sigma_alpha_rad == 0.0 && !settings.default_sigma_alpha_declared);
      if (s.sigma_beta_rad == 0.0) s.sigma_beta_rad = settings.default_sigma_beta_rad;
      if (s.sigma_alpha_rad == 0.0) s.sigma_alpha_rad = settings.default_sigma_alpha_rad;
      if (const core::Status check = core::CheckSample(s); !check) {
        refuse(std::string(core::ToString(check.error().code)), data.rows[i].line);
        continue;
      }
      // The service's plausibility bounds, on the sample as read (a zero sigma is "unknown").
      if (const core::Status check = core::CheckSampleBounds(data.rows[i].sample, {}); !check) {
        refuse(std::string(core::ToString(check.error().code)), data.rows[i].line);
        continue;
      }
      if (estimated != nullptr) samples_as_read.push_back(s);
      s.alpha_rad = core::NormalizeAlphaRad(s.alpha_rad);
      samples.push_back(s);
    }
    core::EstimatorOptions options = settings.estimator;
    options.sigma_source = settings.sigma_source.value_or(
        placeholder_sigma ? core::SigmaSource::kResiduals : core::SigmaSource::kDeclared);
    // The passes first: a channel of several is summarised from them (channel_summary.h).
    channel_passes[c] = core::EstimatePasses(samples, pass_config);
    const ChannelSummary summary =
        SummariseChannel(order[c], samples, channel_passes[c], options, settings.sensor);
    const core::BiasEstimate& e = summary.estimate;
    if (estimated != nullptr) {
      estimated->push_back({order[c], samples_as_read, e, n_refused, summary.from_passes});
    }
    if (settings.station) {
      kept_samples.push_back(samples);
      joint_inputs.push_back(
          {order[c], {}, e, options.sigma_source == core::SigmaSource::kDeclared});
    }
    json j = {{"channel_id", order[c]}};
    j.update(ChannelSummaryToJson(summary, channel_passes[c].size(), settings.sensor));
    json rej = {{"count", n_refused}, {"by_reason", json::object()}};
    for (const auto& [reason, v] : refused) {
      rej["by_reason"][reason] = {{"count", v.first}, {"lines", v.second}};
    }
    j["rejected"] = rej;
    json passes = json::array();
    for (const core::PassEstimate& p : channel_passes[c]) passes.push_back(PassToJson(p));
    j["sensor_id"] = std::string(core::SensorIdOf(order[c], settings.sensor_map));
    j["passes"] = std::move(passes);
    {
      const std::string sensor = j["sensor_id"];
      auto [it, inserted] = sensor_channels.try_emplace(sensor);
      if (inserted) sensor_order.push_back(sensor);
      it->second.push_back(c);
    }
    j["input_format"] = data.format;
    if (auto src = data.sources.find(order[c]); src != data.sources.end()) {
      j.update(SourceToJson(src->second));
    }
    channels.push_back(std::move(j));
    if (progress && (c + 1) % 100 == 0) {
      std::fprintf(stderr, "\restimate: %zu/%zu channels", c + 1, order.size());
    }
  }
  if (progress) std::fprintf(stderr, "\n");
  json sensors = json::array();
  for (const std::string& sensor : sensor_order) {
    std::vector<std::string> ids;
    std::vector<LabelledPass> passes;
    for (std::size_t c : sensor_channels[sensor]) {
      ids.push_back(order[c]);
      for (const core::PassEstimate& p : channel_passes[c]) passes.push_back({&order[c], &p});
    }
    const core::SensorEstimate e = CombinePasses(&passes, settings.sensor);
    json j = {{"sensor_id", sensor}, {"channels", ids}};
    j.update(CombinationToJson(e, passes, settings.sensor));
    sensors.push_back(std::move(j));
  }
  json out = {{"channels", channels}, {"sensors", sensors}};
  if (settings.station) {
    // The spans are taken only now: kept_samples no longer reallocates.
    for (std::size_t c = 0; c < joint_inputs.size(); ++c) joint_inputs[c].samples = kept_samples[c];
    AddJointTracks(joint_inputs, settings.sensor_map, *settings.station, settings.two_sensor, &out);
  }
  if (data.format == "tdm") {
    out["input_format"] = "tdm";
    out["time_scale"] = kTdmTimeScale;
    out["skipped_observables"] = data.skipped_observables;
  }
  return out;
}

}  // namespace goniobias::cli
