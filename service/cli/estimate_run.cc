#include "cli/estimate_run.h"

#include <cctype>
#include <cstdio>
#include <map>
#include <sstream>
#include <string_view>
#include <thread>

#include "cli/corrected_writer.h"
#include "common/pointing_terms.h"
#include "config/service_config.h"
#include "io/tdm_reader.h"
#include "io/tdm_writer.h"

namespace goniobias::cli {

using io::LooksLikeTdm;
using io::ReadCsv;
using io::ReadError;
using io::ReadTdm;
using io::RecordedData;
using io::TdmChannelTimeSystems;
using io::TdmOutChannel;
using io::TdmOutOptions;
using io::WriteTdmKvn;
using nlohmann::json;

namespace {

// Writes the --tdm-out file; on failure says why on stderr and returns false.
bool WriteTdmOut(const EstimateArgs& args, const std::string& input_text, const RecordedData& data,
                 std::vector<EstimatedChannel> estimated) {
  std::vector<TdmOutChannel> channels;
  channels.reserve(estimated.size());
  for (EstimatedChannel& e : estimated) {
    TdmOutChannel ch;
    ch.channel_id = std::move(e.channel_id);
    ch.samples = std::move(e.samples);
    ch.status = core::ToString(e.estimate.status);
    ch.reason = e.estimate.reason;
    ch.method = e.from_passes ? "pass_combination" : core::ToString(e.estimate.method);
    ch.has_estimate = core::HasEstimate(e.estimate.status);
    ch.s_beta_rad = e.estimate.s_beta_rad;
    ch.sigma_s_beta_rad = e.estimate.sigma_s_beta_rad;
    ch.n_samples = e.estimate.n_samples;
    ch.n_refused = e.n_refused;
    channels.push_back(std::move(ch));
  }
  TdmOutOptions options;
  options.apply_correction = args.tdm_out_applied;
  options.csv_angle_type = args.tdm_angle_type;
  options.csv_t0 = args.tdm_t0;
  const std::map<std::string, std::string> time_systems =
      data.format == "tdm" ? TdmChannelTimeSystems(input_text, data)
                           : std::map<std::string, std::string>{};
  std::string tdm;
  std::string error;
  if (!WriteTdmKvn(data, channels, time_systems, options, &tdm, &error)) {
    std::fprintf(stderr, "%s: %s\n", args.tdm_out.c_str(), error.c_str());
    return false;
  }
  std::ofstream file(args.tdm_out);
  file << tdm;
  file.close();
  if (!file) {
    std::fprintf(stderr, "%s: cannot write file\n", args.tdm_out.c_str());
    return false;
  }
  return true;
}

}  // namespace

int DefaultThreads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

bool MakeEstimateSettings(const EstimateArgs& args, bool beta_declared, bool alpha_declared,
                          EstimateSettings* settings) {
  core::SensorMap sensor_map;
  if (!args.sensor_map.empty()) {
    // The parser `serve --sensor-map` and the config's sensors.map use: one rule offline and
    // live (strict JSON: a channel given twice is refused).
    std::ifstream mf(args.sensor_map);
    std::stringstream map_text;
    map_text << mf.rdbuf();
    std::string error;
    if (!mf || !service::ParseSensorMap(map_text.str(), &sensor_map, &error)) {
      std::fprintf(stderr, "%s: %s\n", args.sensor_map.c_str(),
                   error.empty() ? "cannot read" : error.c_str());
      return false;
    }
  }
  if (!args.station.empty()) {
    StationSensors station_sensors;
    std::string error;
    if (!LoadStationFile(args.station, &station_sensors, &error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return false;
    }
    settings->station = std::move(station_sensors);
    settings->two_sensor.model = args.joint_model == "quadratic"
                                     ? core::TrajectoryModel::kQuadratic
                                     : core::TrajectoryModel::kConstantVelocity;
    settings->two_sensor.estimate_clock_offset = args.estimate_clock_offset;
    settings->two_sensor.max_abs_bias_rad = args.max_bias_deg * core::kDegToRad;
  }
  settings->passes.gap_ns = static_cast<std::int64_t>(std::llround(args.pass_gap_s * 1e9));
  settings->passes.max_pass_bins = args.max_pass_bins;
  settings->sensor.process_noise_rad2_per_s = args.sensor_process_noise_rad2_per_s;
  {
    std::string error;
    if (!ParsePointingTerms(args.pointing_terms, &settings->sensor.pointing.terms, &error) ||
        !ParsePointingTerms(args.pointing_candidates, &settings->sensor.pointing.candidates,
                            &error)) {
      std::fprintf(stderr, "estimate: %s\n", error.c_str());
      return false;
    }
    if (settings->sensor.pointing.terms.Count() == 0) {
      std::fprintf(stderr, "estimate: --pointing-terms names no term (s_beta at least)\n");
      return false;
    }
  }
  settings->sensor_map = std::move(sensor_map);
  settings->default_sigma_beta_rad = args.sigma_beta_arcsec * core::kArcsecToRad;
  settings->default_sigma_alpha_rad = args.sigma_alpha_arcsec * core::kArcsecToRad;
  settings->estimator.window.max_abs_bias_rad = args.max_bias_deg * core::kDegToRad;
  settings->estimator.max_sigma_rad = args.max_sigma_arcsec * core::kArcsecToRad;
  settings->estimator.use_fit = args.method == "fit";
  settings->default_sigma_beta_declared = beta_declared;
  settings->default_sigma_alpha_declared = alpha_declared;
  if (args.sigma_source != "auto") {
    settings->sigma_source = args.sigma_source == "residuals" ? core::SigmaSource::kResiduals
                                                              : core::SigmaSource::kDeclared;
  }
  return true;
}

bool IsCsvByItsStart(std::ifstream& file) {
  constexpr std::size_t kPrefixBytes = 64 * 1024;
  std::string prefix(kPrefixBytes, '\0');
  file.read(prefix.data(), static_cast<std::streamsize>(kPrefixBytes));
  prefix.resize(static_cast<std::size_t>(file.gcount()));
  file.clear();
  file.seekg(0);
  std::size_t pos = prefix.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0;
  while (pos < prefix.size()) {
    std::size_t end = prefix.find('\n', pos);
    if (end == std::string::npos) {
      if (prefix.size() == kPrefixBytes) return false;  // the line runs on: not judged here
      end = prefix.size();
    }
    std::string_view line = std::string_view(prefix).substr(pos, end - pos);
    pos = end + 1;
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.front())))
      line.remove_prefix(1);
    if (line.empty()) continue;
    if (line.substr(0, 7) == "COMMENT") continue;
    return !LooksLikeTdm(line);
  }
  return false;
}

bool EstimateInMemory(const EstimateArgs& args, std::istream& in, bool known_csv,
                      const EstimateSettings& settings, json* out) {
  // A CSV known as such is parsed as it is read; only a TDM (or a file not yet told apart) is
  // held as text (the TDM reader and --tdm-out's time systems take the text).
  std::string text;
  if (!known_csv) {
    std::ostringstream text_stream;
    text_stream << in.rdbuf();
    text = std::move(text_stream).str();
  }
  const bool tdm =
      !known_csv && (args.format == "tdm" || (args.format == "auto" && LooksLikeTdm(text)));
  RecordedData data;
  ReadError err;
  std::istringstream text_in(text);
  if (!(tdm ? ReadTdm(text, &data, &err) : ReadCsv(known_csv ? in : text_in, &data, &err))) {
    std::fprintf(stderr, "%s:%zu:%zu: %s\n", args.input.c_str(), err.line, err.column,
                 err.message.c_str());
    return false;
  }
  for (const std::string& note : data.notes) {
    std::fprintf(stderr, "%s: note: %s\n", args.input.c_str(), note.c_str());
  }
  for (const std::string& c : data.ignored_columns) {
    std::fprintf(stderr, "%s: note: column '%s' is not used\n", args.input.c_str(), c.c_str());
  }
  std::vector<EstimatedChannel> estimated;
  const bool keep_samples = !args.tdm_out.empty() || !args.corrected_out.empty();
  *out = EstimateChannels(data, settings, keep_samples ? &estimated : nullptr);
  if (!args.corrected_out.empty()) {
    std::ofstream corrected(args.corrected_out);
    // In the file's row order, as a streamed run writes them.
    std::map<std::string, core::BiasEstimate> channel_estimates;
    for (const EstimatedChannel& e : estimated) channel_estimates.emplace(e.channel_id, e.estimate);
    if (corrected) WriteCorrectedCsv(*out, channel_estimates, data.rows, settings, corrected);
    corrected.close();
    if (!corrected) {
      std::fprintf(stderr, "%s: cannot write file\n", args.corrected_out.c_str());
      return false;
    }
  }
  if (!args.tdm_out.empty() && !WriteTdmOut(args, text, data, std::move(estimated))) {
    return false;
  }
  return true;
}

}  // namespace goniobias::cli
