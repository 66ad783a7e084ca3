#include "cli/estimate_report.h"

#include <cmath>
#include <cstdio>
#include <string>

namespace goniobias::cli {
namespace {

using core::kRadToArcsec;
using core::kRadToDeg;
using nlohmann::json;

json Num(double v) { return NumberOrNull(v); }

double Seconds(std::int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }

// A table cell: the number, or "-" when there is none.
std::string Cell(double v, int width, int prec) {
  char buf[32];
  if (std::isfinite(v)) {
    std::snprintf(buf, sizeof buf, "%*.*f", width, prec, v);
  } else {
    std::snprintf(buf, sizeof buf, "%*s", width, "-");
  }
  return buf;
}

// A number of a report object, or NaN when it is null or absent.
double NumberOf(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
}

}  // namespace

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// What a TDM said about a channel: its angle type and the corrections its samples contain.
json SourceToJson(const io::ChannelSource& src) {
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
    for (const io::CorrectionSet& c : src.corrections) {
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

json CombinationToJson(const core::SensorEstimate& e, const std::vector<LabelledPass>& passes,
                       const core::SensorCombinerConfig& config) {
  json disagreeing = json::array();
  for (int id : e.disagreeing_pass_ids) {
    const LabelledPass& lp = passes[static_cast<std::size_t>(id)];
    disagreeing.push_back(
        {{"channel_id", *lp.channel_id},
         {"pass_index", lp.pass->index},
         {"s_beta_arcsec", Num(lp.pass->estimate.s_beta_rad * kRadToArcsec)},
         {"sigma_s_beta_arcsec", Num(lp.pass->estimate.sigma_s_beta_rad * kRadToArcsec)}});
  }
  const bool has = std::isfinite(e.s_beta_rad);
  json j = {{"status", std::string(core::ToString(e.status))},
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

json ChannelSummaryToJson(const ChannelSummary& summary, std::size_t n_passes,
                          const core::SensorCombinerConfig& config) {
  json j = ReportToJson(summary.estimate);
  j["n_passes"] = n_passes;
  if (!summary.from_passes) {
    j["summary"] = "one_fit";
    j["pass_combination"] = nullptr;
    return j;
  }
  j["summary"] = "pass_combination";
  j["method"] = "pass_combination";
  j["pass_combination"] = CombinationToJson(summary.combination, summary.passes, config);
  return j;
}

std::string EstimateTable(const json& report) {
  std::string text;
  char line[512];
  std::snprintf(line, sizeof line, "%-16s %-20s %8s %7s %14s %12s %9s %10s\n", "channel_id",
                "status", "samples", "passes", "S_beta_arcsec", "sigma_arcsec", "rejected",
                "err/sigma");
  text += line;
  for (const json& ch : report["channels"]) {
    // One fit: its single pass; several: those the combination used of those it saw.
    std::string passes = std::to_string(ch.value("n_passes", 0));
    if (ch.contains("pass_combination") && ch["pass_combination"].is_object()) {
      const json& c = ch["pass_combination"];
      passes = std::to_string(c["passes_used"].get<int>()) + "/" +
               std::to_string(c["passes_seen"].get<int>());
    }
    std::snprintf(line, sizeof line, "%-16s %-20s %8d %7s %s %s %9d %s\n",
                  ch["channel_id"].get<std::string>().c_str(),
                  ch["status"].get<std::string>().c_str(), ch["n_samples"].get<int>(),
                  passes.c_str(), Cell(NumberOf(ch, "s_beta_arcsec"), 14, 3).c_str(),
                  Cell(NumberOf(ch, "sigma_s_beta_arcsec"), 12, 3).c_str(),
                  ch["rejected"]["count"].get<int>(),
                  Cell(NumberOf(ch, "error_over_sigma"), 10, 2).c_str());
    text += line;
    if (ch.contains("reason")) text += "  reason: " + ch["reason"].get<std::string>() + "\n";
  }
  if (!report.contains("sensors") || report["sensors"].empty()) return text;
  std::snprintf(line, sizeof line, "\n%-16s %-20s %8s %7s %14s %12s\n", "sensor_id", "status", "",
                "passes", "S_beta_arcsec", "sigma_arcsec");
  text += line;
  for (const json& s : report["sensors"]) {
    const std::string passes = std::to_string(s["passes_used"].get<int>()) + "/" +
                               std::to_string(s["passes_seen"].get<int>());
    std::snprintf(line, sizeof line, "%-16s %-20s %8s %7s %s %s\n",
                  s["sensor_id"].get<std::string>().c_str(), s["status"].get<std::string>().c_str(),
                  "", passes.c_str(), Cell(NumberOf(s, "s_beta_arcsec"), 14, 3).c_str(),
                  Cell(NumberOf(s, "sigma_s_beta_arcsec"), 12, 3).c_str());
    text += line;
  }
  return text;
}

}  // namespace goniobias::cli
