#include "cli/joint_tracks.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include "goniobias/core/geodesy.h"
#include "pipeline/joint_fit_outcome.h"

namespace goniobias::cli {
namespace {

using core::kRadToArcsec;
using core::kRadToDeg;
using nlohmann::json;

// A number for JSON: null when not finite, so no NaN or inf is ever written as a number.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Why the fit could not run, for people (the code itself goes to "status").
json BiasesToJson(const std::string& channel_id, const std::string& sensor_id,
                  const core::SensorBiases& b, double s_beta_start_rad) {
  return {{"channel_id", channel_id},
          {"sensor_id", sensor_id},
          {"s_beta_rad", Num(b.s_beta_rad)},
          {"sigma_s_beta_rad", Num(b.sigma_s_beta_rad)},
          {"s_beta_arcsec", Num(b.s_beta_rad * kRadToArcsec)},
          {"sigma_s_beta_arcsec", Num(b.sigma_s_beta_rad * kRadToArcsec)},
          {"s_alpha_rad", Num(b.s_alpha_rad)},
          {"sigma_s_alpha_rad", Num(b.sigma_s_alpha_rad)},
          {"s_alpha_arcsec", Num(b.s_alpha_rad * kRadToArcsec)},
          {"sigma_s_alpha_arcsec", Num(b.sigma_s_alpha_rad * kRadToArcsec)},
          {"chi2", Num(b.chi2)},
          {"n_samples", b.n_samples},
          {"s_beta_start_rad", s_beta_start_rad}};
}

// The joint track's report: what EstimateTwoSensor said, or why it could not run.
json FitToJson(const JointTrackPair& pair, const std::vector<JointTrackInput>& channels,
               const StationSensors& station, const core::TwoSensorOptions& options) {
  const JointTrackInput& c0 = channels[pair.channel[0]];
  const JointTrackInput& c1 = channels[pair.channel[1]];
  const core::SensorTrack t0{station.find(pair.sensor_id[0])->second, c0.samples,
                             SBetaStartRad(c0.single)};
  const core::SensorTrack t1{station.find(pair.sensor_id[1])->second, c1.samples,
                             SBetaStartRad(c1.single)};
  const core::Result<core::TwoSensorEstimate> r = core::EstimateTwoSensor(t0, t1, options);
  json j = {{"target_id", pair.target_id},
            {"channels", {c0.channel_id, c1.channel_id}},
            {"sensor_ids", {pair.sensor_id[0], pair.sensor_id[1]}},
            {"sigmas_declared", c0.sigmas_declared && c1.sigmas_declared},
            {"method", "two_sensor"},
            {"model", options.model == core::TrajectoryModel::kQuadratic ? "quadratic"
                                                                         : "constant_velocity"}};
  // Geometry that does not need the fit: the baseline, and the overlap the association measured.
  const Eigen::Vector3d b_m = core::GeodeticToEcef(t1.position) - core::GeodeticToEcef(t0.position);
  j["baseline_m"] = Num(b_m.norm());
  j["overlap_s"] = static_cast<double>(pair.overlap_ns) * 1e-9;
  if (!r) {
    j["status"] = std::string(core::ToString(service::JointFitStatusOf(r.error().code)));
    j["reason"] = service::JointFitReason(r.error(), c0.samples.size());
    core::SensorBiases none;
    none.n_samples = static_cast<int>(c0.samples.size());
    j["biases"] =
        json::array({BiasesToJson(c0.channel_id, pair.sensor_id[0], none, t0.s_beta_start_rad)});
    none.n_samples = static_cast<int>(c1.samples.size());
    j["biases"].push_back(
        BiasesToJson(c1.channel_id, pair.sensor_id[1], none, t1.s_beta_start_rad));
    for (const char* key :
         {"chi2", "dof", "chi2_threshold", "clock_score_chi2", "clock_score_threshold",
          "iterations", "median_parallax_rad", "median_parallax_deg", "overlap_fraction",
          "reciprocal_condition", "baseline_tilt_deg"}) {
      j[key] = nullptr;
    }
    return j;
  }
  const core::TwoSensorEstimate& e = *r;
  j["status"] = std::string(core::ToString(e.status));
  if (!e.reason.empty()) j["reason"] = std::string(e.reason);
  j["biases"] = json::array(
      {BiasesToJson(c0.channel_id, pair.sensor_id[0], e.sensors[0], t0.s_beta_start_rad),
       BiasesToJson(c1.channel_id, pair.sensor_id[1], e.sensors[1], t1.s_beta_start_rad)});
  j["chi2"] = Num(e.chi2);
  j["dof"] = e.dof;
  j["chi2_threshold"] = Num(e.chi2_threshold);
  j["clock_score_chi2"] = Num(e.clock_score_chi2);
  j["clock_score_threshold"] = Num(e.clock_score_threshold);
  j["clock_offset_estimated"] = e.clock_offset_estimated;
  j["clock_offset_s"] = Num(e.clock_offset_s);
  j["sigma_clock_offset_s"] = Num(e.sigma_clock_offset_s);
  j["iterations"] = e.iterations;
  j["baseline_m"] = Num(e.baseline_m);
  j["baseline_tilt_deg"] = Num(e.baseline_tilt_rad * kRadToDeg);
  j["median_parallax_rad"] = Num(e.median_parallax_rad);
  j["median_parallax_deg"] = Num(e.median_parallax_rad * kRadToDeg);
  j["overlap_s"] = Num(e.overlap_s);
  j["overlap_fraction"] = Num(e.overlap_fraction);
  j["reciprocal_condition"] = Num(e.reciprocal_condition);
  j["n_start_points"] = e.n_start_points;
  return j;
}

double SigmaOrInf(const json& v) {
  return v.is_number() ? v.get<double>() : std::numeric_limits<double>::infinity();
}

// Updates one sensor of the report from the usable joint track that gives it the smallest S_alpha
// sigma (none: S_alpha null, one sensor alone cannot observe it).
void UpdateSensor(const json& joint_tracks, json* sensor) {
  const std::string id = (*sensor)["sensor_id"];
  int best = -1;
  const json* best_biases = nullptr;
  double best_sigma = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < joint_tracks.size(); ++t) {
    const json& jt = joint_tracks[t];
    if (jt["status"] != "ok" || !jt["sigmas_declared"].get<bool>()) continue;
    for (const json& b : jt["biases"]) {
      if (b["sensor_id"] != id) continue;
      const double s = SigmaOrInf(b["sigma_s_alpha_rad"]);
      if (s < best_sigma) {
        best_sigma = s;
        best = static_cast<int>(t);
        best_biases = &b;
      }
    }
  }
  json& s = *sensor;
  s["method"] = "pass_combination";
  if (best_biases == nullptr) {
    for (const char* key :
         {"s_alpha_rad", "sigma_s_alpha_rad", "s_alpha_arcsec", "sigma_s_alpha_arcsec"}) {
      s[key] = nullptr;
    }
    s["joint_track"] = nullptr;
    return;
  }
  const json& b = *best_biases;
  for (const char* key :
       {"s_alpha_rad", "sigma_s_alpha_rad", "s_alpha_arcsec", "sigma_s_alpha_arcsec"}) {
    s[key] = b[key];
  }
  s["joint_track"] = best;
  if (SigmaOrInf(b["sigma_s_beta_rad"]) < SigmaOrInf(s["sigma_s_beta_rad"])) {
    json combination = {{"status", s["status"]}};
    for (const char* key :
         {"s_beta_rad", "sigma_s_beta_rad", "s_beta_arcsec", "sigma_s_beta_arcsec"}) {
      combination[key] = s[key];
      s[key] = b[key];
    }
    if (s.contains("reason")) {
      combination["reason"] = s["reason"];
      s.erase("reason");
    }
    s["pass_combination"] = combination;
    s["status"] = "ok";
    s["method"] = "two_sensor";
  }
}

}  // namespace

double SBetaStartRad(const core::BiasEstimate& single) {
  return core::HasEstimate(single.status) && std::isfinite(single.s_beta_rad) ? single.s_beta_rad
                                                                              : 0.0;
}

void AddJointTracks(const std::vector<JointTrackInput>& channels, const core::SensorMap& sensor_map,
                    const StationSensors& station, const core::TwoSensorOptions& options,
                    json* report) {
  std::vector<ChannelSpan> spans;
  spans.reserve(channels.size());
  for (const JointTrackInput& c : channels) {
    ChannelSpan span{c.channel_id, 0, 0, !c.samples.empty()};
    if (span.has_samples) {
      span.t_first_ns = c.samples.front().t_ns;
      span.t_last_ns = c.samples.back().t_ns;
    }
    spans.push_back(std::move(span));
  }
  const Association association = AssociateChannels(spans, sensor_map, station);
  json joint_tracks = json::array();
  for (const JointTrackPair& pair : association.pairs) {
    joint_tracks.push_back(FitToJson(pair, channels, station, options));
  }
  json not_joint = json::array();
  for (const NotJointTracked& n : association.not_joint) {
    not_joint.push_back({{"channel_id", channels[n.channel].channel_id},
                         {"sensor_id", n.sensor_id},
                         {"reason", n.reason}});
  }
  for (json& sensor : (*report)["sensors"]) UpdateSensor(joint_tracks, &sensor);
  (*report)["joint_tracks"] = std::move(joint_tracks);
  (*report)["not_joint_tracked"] = std::move(not_joint);
}

std::string JointTracksTable(const json& report) {
  std::string out;
  char line[512];
  auto arcsec = [](const json& v) { return v.is_number() ? v.get<double>() : NAN; };
  for (const json& jt : report.value("joint_tracks", json::array())) {
    std::snprintf(
        line, sizeof line, "joint track %s: %s + %s: %s",
        jt["target_id"].get<std::string>().c_str(), jt["channels"][0].get<std::string>().c_str(),
        jt["channels"][1].get<std::string>().c_str(), jt["status"].get<std::string>().c_str());
    out += line;
    for (const json& b : jt["biases"]) {
      std::snprintf(line, sizeof line,
                    "; %s S_beta %.3f +- %.3f arcsec, S_alpha %.3f +- %.3f arcsec",
                    b["sensor_id"].get<std::string>().c_str(), arcsec(b["s_beta_arcsec"]),
                    arcsec(b["sigma_s_beta_arcsec"]), arcsec(b["s_alpha_arcsec"]),
                    arcsec(b["sigma_s_alpha_arcsec"]));
      out += line;
    }
    if (jt.contains("reason")) out += " (" + jt["reason"].get<std::string>() + ")";
    out += "\n";
  }
  for (const json& n : report.value("not_joint_tracked", json::array())) {
    out += "not joint-tracked: " + n["channel_id"].get<std::string>() + ": " +
           n["reason"].get<std::string>() + "\n";
  }
  return out;
}

}  // namespace goniobias::cli
