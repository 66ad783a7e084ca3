#include "cli/estimate_command.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <unordered_map>

#include "cli/corrected_writer.h"
#include "cli/joint_tracks.h"
#include "cli/tdm_reader.h"
#include "cli/tdm_writer.h"
#include "config/service_config.h"

namespace goniobias::cli {
namespace {

using core::kRadToArcsec;
using core::kRadToDeg;
using nlohmann::json;

// A number for JSON: null when not finite, so no NaN or inf is ever written as a number.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// At most this many line numbers are listed per refusal reason (the count is always complete).
constexpr std::size_t kMaxListedLines = 20;

// What t_first_s/t_last_s count for a TDM input (tdm_reader.h converts every TIME_SYSTEM to it).
constexpr const char* kTdmTimeScale = "TAI seconds since 1958-01-01T00:00:00 TAI";

// What a TDM said about a channel: its angle type and the corrections its samples contain.
json SourceToJson(const ChannelSource& src) {
  json j;
  j["angle_type"] = src.angle_type.empty() ? json(nullptr) : json(src.angle_type);
  if (!src.reference_frame.empty()) j["reference_frame"] = src.reference_frame;
  j["tdm_segments"] = src.segments;
  // One set (the usual case): its numbers. Several (segments disagree): null numbers and the list.
  json corr = {{"angle_1_deg", 0.0}, {"angle_2_deg", 0.0}, {"added_by_reader", false}};
  if (src.corrections.size() == 1) {
    corr = {{"angle_1_deg", src.corrections[0].angle_1_deg},
            {"angle_2_deg", src.corrections[0].angle_2_deg},
            {"added_by_reader", src.corrections[0].added_by_reader}};
  } else if (src.corrections.size() > 1) {
    corr = {{"angle_1_deg", nullptr}, {"angle_2_deg", nullptr}, {"added_by_reader", nullptr}};
    json sets = json::array();
    for (const CorrectionSet& c : src.corrections) {
      sets.push_back({{"angle_1_deg", c.angle_1_deg},
                      {"angle_2_deg", c.angle_2_deg},
                      {"added_by_reader", c.added_by_reader},
                      {"n_samples", c.n_samples}});
    }
    corr["sets"] = sets;
  }
  j["corrections_applied"] = corr;
  return j;
}

double Seconds(std::int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }

json PassToJson(const core::PassEstimate& p) {
  json j = {{"pass_index", p.index},
            {"pass_t_first_s", Seconds(p.t_first_ns)},
            {"pass_t_last_s", Seconds(p.t_last_ns)},
            {"n_raw_samples", p.n_raw_samples},
            {"n_bins", p.n_bins},
            {"bin_size", p.bin_size},
            {"end", std::string(core::ToString(p.end))}};
  j.update(ReportToJson(p.estimate));
  return j;
}

// One sensor's passes: (channel id, pass) in order of pass end time, the order in which the
// service sees them close.
struct SensorPass {
  const std::string* channel_id;
  const core::PassEstimate* pass;
};

json SensorToJson(const std::string& sensor_id, const std::vector<std::string>& channels,
                  std::vector<SensorPass> passes, const core::SensorCombinerConfig& config) {
  std::stable_sort(passes.begin(), passes.end(), [](const SensorPass& a, const SensorPass& b) {
    return a.pass->t_last_ns < b.pass->t_last_ns;
  });
  core::SensorCombiner combiner(config);
  for (std::size_t i = 0; i < passes.size(); ++i) {
    combiner.Add(*passes[i].pass, static_cast<int>(i));
  }
  const core::SensorEstimate e = combiner.Estimate();
  json disagreeing = json::array();
  for (int id : e.disagreeing_pass_ids) {
    const SensorPass& sp = passes[static_cast<std::size_t>(id)];
    disagreeing.push_back(
        {{"channel_id", *sp.channel_id},
         {"pass_index", sp.pass->index},
         {"s_beta_arcsec", Num(sp.pass->estimate.s_beta_rad * kRadToArcsec)},
         {"sigma_s_beta_arcsec", Num(sp.pass->estimate.sigma_s_beta_rad * kRadToArcsec)}});
  }
  const bool has = std::isfinite(e.s_beta_rad);
  json j = {{"sensor_id", sensor_id},
            {"channels", channels},
            {"status", std::string(core::ToString(e.status))},
            {"s_beta_rad", Num(e.s_beta_rad)},
            {"sigma_s_beta_rad", Num(e.sigma_s_beta_rad)},
            {"s_beta_arcsec", Num(e.s_beta_rad * kRadToArcsec)},
            {"sigma_s_beta_arcsec", Num(e.sigma_s_beta_rad * kRadToArcsec)},
            {"filter_sigma_s_beta_arcsec", Num(e.filter_sigma_s_beta_rad * kRadToArcsec)},
            {"passes_seen", e.passes_seen},
            {"passes_used", e.passes_used},
            {"consistency",
             {{"chi2", Num(e.consistency_chi2)},
              {"dof", e.consistency_dof},
              {"threshold", Num(e.consistency_threshold)},
              {"false_alarm", config.consistency_false_alarm},
              {"pass_false_alarm", config.pass_false_alarm}}},
            {"disagreeing_passes", disagreeing},
            {"steps_detected", e.steps_detected},
            {"process_noise_rad2_per_s", config.process_noise_rad2_per_s}};
  if (!e.reason.empty()) j["reason"] = std::string(e.reason);
  j["step_t_s"] = e.steps_detected > 0 ? json(Seconds(e.step_t_ns)) : json(nullptr);
  j["t_first_s"] = has ? json(Seconds(e.t_first_ns)) : json(nullptr);
  j["t_last_s"] = has ? json(Seconds(e.t_last_ns)) : json(nullptr);
  j["t_estimate_s"] = has ? json(Seconds(e.t_estimate_ns)) : json(nullptr);
  return j;
}

}  // namespace

json ReportToJson(const core::BiasEstimate& e) {
  json j;
  j["status"] = std::string(core::ToString(e.status));
  if (!e.reason.empty()) j["reason"] = std::string(e.reason);
  j["method"] = std::string(core::ToString(e.method));
  j["s_beta_rad"] = Num(e.s_beta_rad);
  j["sigma_s_beta_rad"] = Num(e.sigma_s_beta_rad);
  j["s_beta_arcsec"] = Num(e.s_beta_rad * kRadToArcsec);
  j["sigma_s_beta_arcsec"] = Num(e.sigma_s_beta_rad * kRadToArcsec);
  j["n_samples"] = e.n_samples;
  j["t_first_s"] = static_cast<double>(e.t_first_ns) * 1e-9;
  j["t_last_s"] = static_cast<double>(e.t_last_ns) * 1e-9;
  j["triple"] = {{"s_beta_rad", Num(e.triple_s_beta_rad)},
                 {"sigma_s_beta_rad", Num(e.triple_sigma_s_beta_rad)},
                 {"s_beta_arcsec", Num(e.triple_s_beta_rad * kRadToArcsec)},
                 {"sigma_s_beta_arcsec", Num(e.triple_sigma_s_beta_rad * kRadToArcsec)},
                 {"n_triples_used", e.n_triples_used},
                 {"n_triples_rejected", e.n_triples_rejected}};
  j["crlb_sigma_s_beta_rad"] = Num(e.crlb_sigma_s_beta_rad);
  j["crlb_sigma_s_beta_arcsec"] = Num(e.crlb_sigma_s_beta_rad * kRadToArcsec);
  j["chi2"] = Num(e.chi2);
  j["dof"] = e.dof;
  j["plane_inclination_deg"] = Num(e.plane_inclination_rad * kRadToDeg);
  j["plane_node_deg"] = Num(e.plane_node_rad * kRadToDeg);
  j["drift_lr_chi2"] = Num(e.drift_lr_chi2);
  j["n_samples_window"] = e.n_samples_window;
  j["arc_deg"] = Num(e.arc_rad * kRadToDeg);
  j["plane_inclination_sigma_deg"] = Num(e.plane_inclination_sigma_rad * kRadToDeg);
  j["plane_node_sigma_deg"] = Num(e.plane_node_sigma_rad * kRadToDeg);
  j["fit"] = {{"s_beta_rad", Num(e.fit_s_beta_rad)},
              {"sigma_s_beta_rad", Num(e.fit_sigma_s_beta_rad)},
              {"s_beta_arcsec", Num(e.fit_s_beta_rad * kRadToArcsec)},
              {"sigma_s_beta_arcsec", Num(e.fit_sigma_s_beta_rad * kRadToArcsec)},
              {"iterations", e.fit_iterations},
              {"n_outliers", e.n_outliers}};
  // The model-validity evidence (docs/method.md §6): thresholds beside the statistics so a reader
  // can see how close a window came to being flagged.
  j["validity"] = {
      {"chi2", Num(e.chi2)},
      {"chi2_threshold", Num(e.chi2_threshold)},
      {"drift_score_chi2", Num(e.drift_score_chi2)},
      {"drift_lr_chi2", Num(e.drift_lr_chi2)},
      {"drift_lr_threshold", Num(e.drift_lr_threshold)},
      {"drift_s_beta_arcsec", Num(e.drift_s_beta_rad * kRadToArcsec)},
      {"drift_sigma_s_beta_arcsec", Num(e.drift_sigma_s_beta_rad * kRadToArcsec)},
      {"drift_turn_deg", Num(e.drift_turn_rad * kRadToDeg)},
      {"drift_shift_chi2", Num(e.drift_shift_chi2)},
      {"drift_shift_threshold", Num(e.drift_shift_threshold)},
      {"equivalent_turn_deg", Num(e.equivalent_turn_rad * kRadToDeg)},
      {"consider_sigma_s_beta_arcsec", Num(e.consider_sigma_s_beta_rad * kRadToArcsec)},
      {"chi2_test_applied", e.chi2_test_applied}};
  // Where the noise level of sigma comes from (docs/method.md, noise level from the residuals).
  j["sigma_source"] = std::string(core::ToString(e.sigma_source));
  j["noise_scale_beta"] = Num(e.noise_scale_beta);
  j["noise_scale_alpha"] = Num(e.noise_scale_alpha);
  j["noise_per_axis"] = e.noise_per_axis;
  if (e.change_point_t_ns != 0) {
    j["change_point_t_s"] = static_cast<double>(e.change_point_t_ns) * 1e-9;
  }
  return j;
}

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
    const core::BiasEstimate e = core::EstimateBias(samples, options);
    if (estimated != nullptr) estimated->push_back({order[c], samples_as_read, e, n_refused});
    if (settings.station) {
      kept_samples.push_back(samples);
      joint_inputs.push_back(
          {order[c], {}, e, options.sigma_source == core::SigmaSource::kDeclared});
    }
    json j = {{"channel_id", order[c]}};
    j.update(ReportToJson(e));
    json rej = {{"count", n_refused}, {"by_reason", json::object()}};
    for (const auto& [reason, v] : refused) {
      rej["by_reason"][reason] = {{"count", v.first}, {"lines", v.second}};
    }
    j["rejected"] = rej;
    channel_passes[c] = core::EstimatePasses(samples, pass_config);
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
    std::vector<SensorPass> passes;
    for (std::size_t c : sensor_channels[sensor]) {
      ids.push_back(order[c]);
      for (const core::PassEstimate& p : channel_passes[c]) passes.push_back({&order[c], &p});
    }
    sensors.push_back(SensorToJson(sensor, ids, std::move(passes), settings.sensor));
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

namespace {

// Writes the --tdm-out file; on failure says why on stderr and returns false.
template <typename Args>
bool WriteTdmOut(const Args& args, const std::string& input_text, const RecordedData& data,
                 std::vector<EstimatedChannel> estimated) {
  std::vector<TdmOutChannel> channels;
  channels.reserve(estimated.size());
  for (EstimatedChannel& e : estimated) {
    TdmOutChannel ch;
    ch.channel_id = std::move(e.channel_id);
    ch.samples = std::move(e.samples);
    ch.status = core::ToString(e.estimate.status);
    ch.reason = e.estimate.reason;
    ch.method = core::ToString(e.estimate.method);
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

void RegisterEstimateCommand(CLI::App& app, int* exit_code) {
  struct Args {
    std::string input;
    std::string truth;
    double sigma_beta_arcsec = 10.0;
    double sigma_alpha_arcsec = 10.0;
    double max_bias_deg = 5.0;
    double max_sigma_arcsec = 1800.0;
    std::string method = "fit";
    std::string sigma_source = "auto";
    bool table = false;
    std::string format = "auto";
    std::string tdm_out;
    bool tdm_out_applied = false;
    std::string tdm_angle_type = "AZEL";
    std::string tdm_t0 = "1970-01-01T00:00:00";
    double pass_gap_s = 60.0;
    std::size_t max_pass_bins = core::PassConfig{}.max_pass_bins;
    double sensor_process_noise_rad2_per_s = 0.0;
    std::string sensor_map;
    std::string corrected_out;
    std::string station;
    std::string joint_model = "constant_velocity";
    bool estimate_clock_offset = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "estimate",
      "Estimate S_beta (measured - true elevation bias) per channel from a recorded CSV file or\n"
      "CCSDS TDM (KVN or XML, 1.0/2.0; told apart by content, or --format).\n"
      "CSV columns (header row, any order): channel_id,t_s,beta_deg,alpha_deg (or beta_rad,\n"
      "alpha_rad), optional sigma_beta_deg|_rad|_arcsec, sigma_alpha_deg|_rad|_arcsec per row.\n"
      "TDM: a channel per PARTICIPANT_1/PARTICIPANT_2, beta = ANGLE_2, alpha = ANGLE_1 (AZEL,\n"
      "RADEC, XEYN, XSYE); CORRECTION_ANGLE_n added when CORRECTIONS_APPLIED = NO; times as TAI\n"
      "seconds since 1958; other observables counted under \"skipped_observables\".\n"
      "Prints JSON: "
      "{\"channels\":[{\"channel_id\",\"status\",\"s_beta_rad\",\"sigma_s_beta_rad\",\n"
      "\"s_beta_arcsec\",\"sigma_s_beta_arcsec\",\"n_samples\",\"method\",\"passes\",...}],\n"
      "\"sensors\":[{\"sensor_id\",\"status\",\"s_beta_arcsec\",...}]}: per channel its passes\n"
      "(split at --pass-gap-s and at manoeuvres), per sensor their combination. A channel that\n"
      "cannot be estimated gets a non-ok status and a reason; rows with unusable values are\n"
      "counted under \"rejected\" with their line numbers. A malformed file exits 2 with\n"
      "FILE:LINE:COL: message and prints no JSON.\n"
      "With --station: channels of two sensors of the file that name the same target\n"
      "(A/TGT-1, B/TGT-1) and overlap in time are fitted jointly: \"joint_tracks\" lists each\n"
      "fit (four biases, chi2, geometry), \"not_joint_tracked\" the other channels and why, and\n"
      "each sensor gains s_alpha_rad (and S_beta from the joint fit when it is better,\n"
      "\"method\": \"two_sensor\"); docs/two_sensor.md.");
  cmd->add_option("--input,-i", args->input, "CSV or TDM file to read ('-' for standard input)")
      ->required();
  cmd->add_option("--format", args->format,
                  "input format: auto (TDM when the file starts with CCSDS_TDM_VERS or '<'), "
                  "csv or tdm")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "csv", "tdm"}));
  cmd->add_option(
         "--sigma-beta-arcsec", args->sigma_beta_arcsec,
         "1-sigma noise of beta where the file gives none (given: declared, see --sigma-source)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--sigma-source", args->sigma_source,
                  "noise level of the reported sigma: declared (the sigmas are the noise), "
                  "residuals (they are weights; the noise per axis is estimated from the fit's "
                  "residuals, the chi-square test is not applied) or auto (residuals for a channel "
                  "with samples that have no sigma from the file nor from --sigma-*-arcsec)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "declared", "residuals"}));
  cmd->add_option(
         "--sigma-alpha-arcsec", args->sigma_alpha_arcsec,
         "1-sigma noise of alpha where the file gives none (given: declared, see --sigma-source)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-bias-deg", args->max_bias_deg, "prior bound on |S_beta|")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 44.0));
  cmd->add_option("--max-sigma-arcsec", args->max_sigma_arcsec,
                  "predicted sigma above this gives status weak_geometry")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--method", args->method,
                  "fit: likelihood fit started from the triples; triples: the paper's method only")
      ->capture_default_str()
      ->check(CLI::IsMember({"fit", "triples"}));
  cmd->add_option(
      "--truth", args->truth,
      "truth JSON {\"channels\":{ID:{\"s_beta_rad\":...}}} (from `goniobias example` or "
      "`simulate --truth-out`): adds the error and error/sigma per channel");
  cmd->add_flag("--table", args->table, "print a table for people instead of JSON");
  CLI::Option* tdm_out =
      cmd->add_option("--tdm-out", args->tdm_out,
                      "also write a CCSDS TDM 2.0 (KVN): per channel the angles estimated from, "
                      "CORRECTION_ANGLE_2 = -S_beta (CORRECTIONS_APPLIED = NO), status and sigma "
                      "in COMMENTs (docs/design.md); if it cannot be written: exit 2, no JSON");
  cmd->add_flag("--tdm-out-applied", args->tdm_out_applied,
                "with --tdm-out: write ANGLE_2 = beta - S_beta and CORRECTIONS_APPLIED = YES")
      ->needs(tdm_out);
  cmd->add_option("--tdm-angle-type", args->tdm_angle_type,
                  "ANGLE_TYPE written for a CSV input (a TDM input keeps its own)")
      ->capture_default_str()
      ->check(CLI::IsMember({"AZEL", "RADEC", "XEYN", "XSYE"}));
  cmd->add_option("--tdm-t0", args->tdm_t0,
                  "CSV input: the UTC instant of t_s = 0 (t_s counted as POSIX seconds); the "
                  "default makes t_s Unix time")
      ->capture_default_str();
  cmd->add_option("--pass-gap-s", args->pass_gap_s,
                  "a step in sample time above this starts a new pass of the channel "
                  "(docs/sensors.md)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-pass-bins", args->max_pass_bins,
                  "memory bound of one pass: at most this many bins of merged samples (even, >= "
                  "64; the service's passes.max_pass_bins is 512 by default: give 512 for its "
                  "numbers)")
      ->capture_default_str()
      ->check([](const std::string& v) -> std::string {
        const long n = std::strtol(v.c_str(), nullptr, 10);
        return n >= 64 && n % 2 == 0 ? "" : "must be even and >= 64";
      });
  cmd->add_option("--sensor-process-noise-rad2-per-s", args->sensor_process_noise_rad2_per_s,
                  "random-walk variance rate of a sensor's S_beta across passes; 0 = constant "
                  "bias (inverse-variance mean). (10 arcsec)^2 per day = 2.7e-14")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--sensor-map", args->sensor_map,
                  "JSON file {\"CHANNEL_ID\": \"SENSOR_ID\", ...}: channels assigned to sensors "
                  "explicitly; others belong to the part of their id before the first '/'");
  cmd->add_option("--corrected-out", args->corrected_out,
                  "also write a CSV of every accepted sample with beta_corrected_rad = beta - "
                  "S_beta of its sensor (else of its channel when ok; else uncorrected, "
                  "correction_source none), the sigma widened by the estimate's (root-sum-square) "
                  "and the estimate applied (docs/service.md, \"Compensated angles\"); if it "
                  "cannot be written: exit 2, no JSON");
  CLI::Option* station = cmd->add_option(
      "--station", args->station,
      "station JSON {\"sensors\": {ID: {\"lat_deg\", \"lon_deg\", \"height_m\"}}} (WGS-84): "
      "joint two-sensor fits of the channels that share a target (docs/two_sensor.md); a "
      "malformed file: exit 2, no JSON");
  cmd->add_option("--joint-model", args->joint_model,
                  "with --station: trajectory of a joint track, constant_velocity (a straight "
                  "leg) or quadratic (constant acceleration: a short curved span)")
      ->capture_default_str()
      ->check(CLI::IsMember({"constant_velocity", "quadratic"}))
      ->needs(station);
  cmd->add_flag("--estimate-clock-offset", args->estimate_clock_offset,
                "with --station: also estimate the clock offset of the second sensor of each "
                "joint track (else it is 0 and a score test checks it)")
      ->needs(station);
  cmd->callback([args, exit_code, cmd]() {
    std::ifstream file;
    std::istream* in = &std::cin;
    if (args->input != "-") {
      file.open(args->input);
      if (!file) {
        std::fprintf(stderr, "%s: cannot open file\n", args->input.c_str());
        *exit_code = 2;
        return;
      }
      in = &file;
    }
    std::ostringstream text_stream;
    text_stream << in->rdbuf();
    const std::string text = std::move(text_stream).str();
    const bool tdm = args->format == "tdm" || (args->format == "auto" && LooksLikeTdm(text));
    RecordedData data;
    ReadError err;
    std::istringstream text_in(text);
    if (!(tdm ? ReadTdm(text, &data, &err) : ReadCsv(text_in, &data, &err))) {
      std::fprintf(stderr, "%s:%zu:%zu: %s\n", args->input.c_str(), err.line, err.column,
                   err.message.c_str());
      *exit_code = 2;
      return;
    }
    for (const std::string& note : data.notes) {
      std::fprintf(stderr, "%s: note: %s\n", args->input.c_str(), note.c_str());
    }
    for (const std::string& c : data.ignored_columns) {
      std::fprintf(stderr, "%s: note: column '%s' is not used\n", args->input.c_str(), c.c_str());
    }
    json truth;
    if (!args->truth.empty()) {
      std::ifstream tf(args->truth);
      truth = json::parse(tf, nullptr, /*allow_exceptions=*/false);
      if (!tf || truth.is_discarded() || !truth.contains("channels")) {
        std::fprintf(stderr, "%s: not a truth JSON file with a \"channels\" object\n",
                     args->truth.c_str());
        *exit_code = 2;
        return;
      }
    }
    core::SensorMap sensor_map;
    if (!args->sensor_map.empty()) {
      // The parser `serve --sensor-map` and the config's sensors.map use: one rule offline and
      // live (strict JSON: a channel given twice is refused).
      std::ifstream mf(args->sensor_map);
      std::stringstream map_text;
      map_text << mf.rdbuf();
      std::string error;
      if (!mf || !service::ParseSensorMap(map_text.str(), &sensor_map, &error)) {
        std::fprintf(stderr, "%s: %s\n", args->sensor_map.c_str(),
                     error.empty() ? "cannot read" : error.c_str());
        *exit_code = 2;
        return;
      }
    }
    EstimateSettings settings;
    if (!args->station.empty()) {
      StationSensors station_sensors;
      std::string error;
      if (!LoadStationFile(args->station, &station_sensors, &error)) {
        std::fprintf(stderr, "%s\n", error.c_str());
        *exit_code = 2;
        return;
      }
      settings.station = std::move(station_sensors);
      settings.two_sensor.model = args->joint_model == "quadratic"
                                      ? core::TrajectoryModel::kQuadratic
                                      : core::TrajectoryModel::kConstantVelocity;
      settings.two_sensor.estimate_clock_offset = args->estimate_clock_offset;
      settings.two_sensor.max_abs_bias_rad = args->max_bias_deg * core::kDegToRad;
    }
    settings.passes.gap_ns = static_cast<std::int64_t>(std::llround(args->pass_gap_s * 1e9));
    settings.passes.max_pass_bins = args->max_pass_bins;
    settings.sensor.process_noise_rad2_per_s = args->sensor_process_noise_rad2_per_s;
    settings.sensor_map = std::move(sensor_map);
    settings.default_sigma_beta_rad = args->sigma_beta_arcsec * core::kArcsecToRad;
    settings.default_sigma_alpha_rad = args->sigma_alpha_arcsec * core::kArcsecToRad;
    settings.estimator.window.max_abs_bias_rad = args->max_bias_deg * core::kDegToRad;
    settings.estimator.max_sigma_rad = args->max_sigma_arcsec * core::kArcsecToRad;
    settings.estimator.use_fit = args->method == "fit";
    settings.default_sigma_beta_declared = cmd->count("--sigma-beta-arcsec") > 0;
    settings.default_sigma_alpha_declared = cmd->count("--sigma-alpha-arcsec") > 0;
    if (args->sigma_source != "auto") {
      settings.sigma_source = args->sigma_source == "residuals" ? core::SigmaSource::kResiduals
                                                                : core::SigmaSource::kDeclared;
    }
    std::vector<EstimatedChannel> estimated;
    const bool keep_samples = !args->tdm_out.empty() || !args->corrected_out.empty();
    json out = EstimateChannels(data, settings, keep_samples ? &estimated : nullptr);
    if (!args->corrected_out.empty()) {
      std::ofstream corrected(args->corrected_out);
      if (corrected) WriteCorrectedCsv(out, estimated, corrected);
      corrected.close();
      if (!corrected) {
        std::fprintf(stderr, "%s: cannot write file\n", args->corrected_out.c_str());
        *exit_code = 2;
        return;
      }
    }
    if (!args->tdm_out.empty() && !WriteTdmOut(*args, text, data, std::move(estimated))) {
      *exit_code = 2;
      return;
    }
    if (!truth.is_null()) {
      for (json& ch : out["channels"]) {
        const json* t = nullptr;
        const std::string id = ch["channel_id"];
        if (truth["channels"].contains(id)) t = &truth["channels"][id];
        if (t == nullptr || !t->contains("s_beta_rad") || !(*t)["s_beta_rad"].is_number()) continue;
        const double truth_rad = (*t)["s_beta_rad"];
        ch["truth_s_beta_rad"] = truth_rad;
        if (ch["s_beta_rad"].is_number() && ch["sigma_s_beta_rad"].is_number()) {
          const double err_rad = ch["s_beta_rad"].get<double>() - truth_rad;
          ch["error_arcsec"] = err_rad * kRadToArcsec;
          ch["error_over_sigma"] = Num(err_rad / ch["sigma_s_beta_rad"].get<double>());
        }
      }
    }
    if (!args->table) {
      std::cout << out.dump(2) << "\n";
      return;
    }
    std::printf("%-16s %-20s %8s %14s %12s %9s %10s\n", "channel_id", "status", "samples",
                "S_beta_arcsec", "sigma_arcsec", "rejected", "err/sigma");
    for (const json& ch : out["channels"]) {
      auto num = [&](const char* key, double scale) {
        return ch.contains(key) && ch[key].is_number() ? ch[key].get<double>() * scale : NAN;
      };
      auto cell = [](double v, int width, int prec) {
        char buf[32];
        if (std::isfinite(v))
          std::snprintf(buf, sizeof buf, "%*.*f", width, prec, v);
        else
          std::snprintf(buf, sizeof buf, "%*s", width, "-");
        return std::string(buf);
      };
      std::printf("%-16s %-20s %8d %s %s %9d %s\n", ch["channel_id"].get<std::string>().c_str(),
                  ch["status"].get<std::string>().c_str(), ch["n_samples"].get<int>(),
                  cell(num("s_beta_arcsec", 1.0), 14, 3).c_str(),
                  cell(num("sigma_s_beta_arcsec", 1.0), 12, 3).c_str(),
                  ch["rejected"]["count"].get<int>(),
                  cell(num("error_over_sigma", 1.0), 10, 2).c_str());
      if (ch.contains("reason"))
        std::printf("  reason: %s\n", ch["reason"].get<std::string>().c_str());
    }
    std::fputs(JointTracksTable(out).c_str(), stdout);
  });
}

}  // namespace goniobias::cli
