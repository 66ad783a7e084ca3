// `goniobias estimate`'s work: every channel of a recorded file fed to its ChannelStream (its
// refusals, passes and summary: channel_stream.h), the report of the channels and of the
// sensors' combinations of their passes and, with a station file, the joint tracks
// (estimate_command.h, EstimateChannels and ReportChannels).
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <unordered_map>

#include "cli/channel_stream.h"
#include "cli/estimate_command.h"
#include "cli/estimate_report.h"
#include "cli/joint_tracks.h"
#include "cli/pointing_json.h"

namespace goniobias::cli {
namespace {

using nlohmann::json;

// What t_first_s/t_last_s count for a TDM input (tdm_reader.h converts every TIME_SYSTEM to it).
constexpr const char* kTdmTimeScale = "TAI seconds since 1958-01-01T00:00:00 TAI";

}  // namespace

json ReportChannels(const std::vector<const ChannelStream*>& streams,
                    const EstimateSettings& settings, const std::string& format,
                    const std::map<std::string, io::ChannelSource>& sources) {
  json channels = json::array();
  // Per sensor, its channels (positions in `streams`) in order of first appearance.
  std::vector<std::string> sensor_order;
  std::unordered_map<std::string, std::vector<std::size_t>> sensor_channels;
  for (std::size_t c = 0; c < streams.size(); ++c) {
    const ChannelStream& ch = *streams[c];
    json j = {{"channel_id", ch.channel_id()}};
    j.update(ChannelSummaryToJson(ch.summary(), ch.passes().size(), settings.sensor));
    json rej = {{"count", ch.n_refused()}, {"by_reason", json::object()}};
    for (const auto& [reason, v] : ch.refused()) {
      rej["by_reason"][reason] = {{"count", v.first}, {"lines", v.second}};
    }
    j["rejected"] = rej;
    json passes = json::array();
    for (const core::PassEstimate& p : ch.passes()) passes.push_back(PassToJson(p));
    const std::string sensor(core::SensorIdOf(ch.channel_id(), settings.sensor_map));
    j["sensor_id"] = sensor;
    j["passes"] = std::move(passes);
    auto [it, inserted] = sensor_channels.try_emplace(sensor);
    if (inserted) sensor_order.push_back(sensor);
    it->second.push_back(c);
    j["input_format"] = format;
    if (auto src = sources.find(ch.channel_id()); src != sources.end()) {
      j.update(SourceToJson(src->second));
    }
    channels.push_back(std::move(j));
  }
  json sensors = json::array();
  for (const std::string& sensor : sensor_order) {
    std::vector<std::string> ids;
    std::vector<LabelledPass> passes;
    for (std::size_t c : sensor_channels[sensor]) {
      ids.push_back(streams[c]->channel_id());
      const std::vector<core::PassEstimate>& own = streams[c]->passes();
      for (std::size_t k = 0; k < own.size(); ++k) {
        passes.push_back({&streams[c]->channel_id(), &own[k], streams[c]->pass_closes()[k]});
      }
    }
    const SensorCombination combined = CombinePasses(&passes, settings.sensor);
    json j = {{"sensor_id", sensor}, {"channels", ids}};
    j.update(CombinationToJson(combined.estimate, passes, settings.sensor));
    if (core::ModelsPointing(settings.sensor)) {
      j["pointing_model"] = combined.model
                                ? PointingModelToJson(*combined.model, settings.sensor.pointing)
                                : json(nullptr);
    }
    sensors.push_back(std::move(j));
  }
  return {{"channels", channels}, {"sensors", sensors}};
}

json EstimateChannels(const io::CsvData& data, const EstimateSettings& settings,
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
  const bool keep_samples = estimated != nullptr || settings.station.has_value();
  std::vector<std::unique_ptr<ChannelStream>> streams;
  std::vector<const ChannelStream*> finished;
  for (std::size_t c = 0; c < order.size(); ++c) {
    std::vector<std::size_t>& idx = by_channel[order[c]];
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
      return data.rows[a].sample.t_ns < data.rows[b].sample.t_ns;
    });
    auto stream = std::make_unique<ChannelStream>(order[c], settings, keep_samples);
    for (std::size_t i : refused_by_channel[order[c]]) {
      stream->Refuse(data.refused[i].reason, data.refused[i].line);
    }
    for (std::size_t i : idx) stream->Add(data.rows[i].sample, data.rows[i].line);
    stream->Finish();
    finished.push_back(stream.get());
    streams.push_back(std::move(stream));
    if (progress && (c + 1) % 100 == 0) {
      std::fprintf(stderr, "\restimate: %zu/%zu channels", c + 1, order.size());
    }
  }
  if (progress) std::fprintf(stderr, "\n");
  json out = ReportChannels(finished, settings, data.format, data.sources);
  if (settings.station) {
    std::vector<JointTrackInput> joint_inputs;
    joint_inputs.reserve(streams.size());
    for (const auto& s : streams) {
      joint_inputs.push_back({s->channel_id(), s->samples(), s->summary().estimate,
                              s->options().sigma_source == core::SigmaSource::kDeclared});
    }
    AddJointTracks(joint_inputs, settings.sensor_map, *settings.station, settings.two_sensor, &out);
  }
  if (estimated != nullptr) {
    for (const auto& s : streams) {
      estimated->push_back({s->channel_id(), std::move(s->samples_as_read()), s->summary().estimate,
                            s->n_refused(), s->summary().from_passes});
    }
  }
  if (data.format == "tdm") {
    out["input_format"] = "tdm";
    out["time_scale"] = kTdmTimeScale;
    out["skipped_observables"] = data.skipped_observables;
  }
  return out;
}

}  // namespace goniobias::cli
