#include "cli/plan_command.h"

#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "common/exit_code.h"
#include "goniobias/core/geodesy.h"

namespace goniobias::cli {
namespace {

using core::kArcsecToRad;
using core::kDegToRad;
using core::kRadToArcsec;

std::string_view ErrorText(core::ErrorCode code) {
  switch (code) {
    case core::ErrorCode::kTooFewSamples:
      return "fewer than 4 samples: give --samples N >= 4, or --rate-hz and --duration-s";
    case core::ErrorCode::kInvalidSigma:
      return "every sigma (and the alpha/beta ratio) must be a finite number > 0";
    case core::ErrorCode::kDegenerateGeometry:
      return "S_beta is unobservable for this geometry (plane through the pole axis, zero arc, or "
             "non-finite angles)";
    default:
      return "invalid plan";
  }
}

std::string_view TwoSensorErrorText(core::ErrorCode code) {
  switch (code) {
    case core::ErrorCode::kTooFewSamples:
      return "fewer than 3 samples per sensor: raise --rate-hz or --duration-s";
    case core::ErrorCode::kInvalidSigma:
      return "every sigma and the rate must be a finite number > 0";
    case core::ErrorCode::kNonFinite:
      return "the leg is not finite";
    case core::ErrorCode::kDegenerateGeometry:
      return "the target leg passes through a station";
    default:
      return "invalid two-sensor plan";
  }
}

Eigen::Vector3d Vec3(const std::vector<double>& v) {
  return v.size() == 3 ? Eigen::Vector3d(v[0], v[1], v[2]) : Eigen::Vector3d::Zero();
}

// "E, N, U" with the digits the user typed (the plan's text is at 4 significant digits, which
// would print a start of -30000 m as -3e+04).
std::string Vec3Text(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << std::setprecision(10) << v.x() << ", " << v.y() << ", " << v.z();
  return s.str();
}

nlohmann::json Vec3Json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json NumJson(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

double BaselineM(const core::TwoSensorPlanInput& in) {
  return (core::GeodeticToEcef(in.sensors[1]) - core::GeodeticToEcef(in.sensors[0])).norm();
}

}  // namespace

core::TwoSensorPlanInput TwoSensorPlanInputOf(const PlanArgs& a, const StationSensors& station) {
  core::TwoSensorPlanInput in;
  for (std::size_t k = 0; k < 2 && k < a.sensors.size(); ++k) {
    if (const auto it = station.find(a.sensors[k]); it != station.end()) in.sensors[k] = it->second;
  }
  in.leg.start_enu_m = Vec3(a.leg_start_enu_m);
  in.leg.velocity_enu_mps = Vec3(a.leg_velocity_enu_mps);
  in.leg.acceleration_enu_mps2 = Vec3(a.leg_acceleration_enu_mps2);
  in.leg.duration_s = a.duration_s;
  in.rate_hz = a.rate_hz;
  const double sb = a.sigma_arcsec > 0.0 ? a.sigma_arcsec : a.sigma_beta_arcsec;
  const double sa = a.sigma_arcsec > 0.0 ? a.sigma_arcsec : a.sigma_alpha_arcsec;
  in.sigma_beta_rad = sb * kArcsecToRad;
  in.sigma_alpha_rad = sa * kArcsecToRad;
  in.options.model = a.model == "quadratic" ? core::TrajectoryModel::kQuadratic
                                            : core::TrajectoryModel::kConstantVelocity;
  in.options.estimate_clock_offset = a.estimate_clock_offset;
  return in;
}

nlohmann::json TwoSensorPlanToJson(const PlanArgs& a, const core::TwoSensorPlanInput& in,
                                   const core::TwoSensorPlan& p) {
  nlohmann::json j;
  j["mode"] = "two_sensor";
  nlohmann::json sensors = nlohmann::json::array();
  for (std::size_t k = 0; k < 2; ++k) {
    sensors.push_back({{"sensor_id", a.sensors[k]},
                       {"lat_deg", in.sensors[k].lat_deg},
                       {"lon_deg", in.sensors[k].lon_deg},
                       {"height_m", in.sensors[k].height_m},
                       {"sigma_s_beta_rad", NumJson(p.sigma_s_beta_rad[k])},
                       {"sigma_s_alpha_rad", NumJson(p.sigma_s_alpha_rad[k])},
                       {"sigma_s_beta_arcsec", NumJson(p.sigma_s_beta_rad[k] * kRadToArcsec)},
                       {"sigma_s_alpha_arcsec", NumJson(p.sigma_s_alpha_rad[k] * kRadToArcsec)}});
  }
  j["sensors"] = sensors;
  j["baseline_m"] = NumJson(BaselineM(in));
  j["leg"] = {{"start_enu_m", Vec3Json(in.leg.start_enu_m)},
              {"velocity_enu_mps", Vec3Json(in.leg.velocity_enu_mps)},
              {"acceleration_enu_mps2", Vec3Json(in.leg.acceleration_enu_mps2)},
              {"duration_s", in.leg.duration_s}};
  j["model"] = a.model;
  j["rate_hz"] = in.rate_hz;
  j["n_samples_per_sensor"] = p.n_samples_per_sensor;
  j["sigma_beta_arcsec"] = in.sigma_beta_rad * kRadToArcsec;
  j["sigma_alpha_arcsec"] = in.sigma_alpha_rad * kRadToArcsec;
  j["estimate_clock_offset"] = in.options.estimate_clock_offset;
  j["sigma_clock_offset_s"] = NumJson(p.sigma_clock_offset_s);
  j["status"] = std::string(core::ToString(p.status));
  j["reason"] = p.reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(std::string(p.reason));
  j["reciprocal_condition"] = NumJson(p.reciprocal_condition);
  j["baseline_tilt_deg"] = NumJson(p.baseline_tilt_rad * core::kRadToDeg);
  j["median_parallax_deg"] = NumJson(p.median_parallax_rad * core::kRadToDeg);
  return j;
}

int RunTwoSensorPlan(const PlanArgs& a, const StationSensors& station, std::ostream& out,
                     std::ostream& err) {
  if (a.sensors.size() != 2 || a.sensors[0] == a.sensors[1]) {
    err << "goniobias plan: --sensors takes two different sensor ids (A,B)\n";
    return kExitUsage;
  }
  for (const std::string& id : a.sensors) {
    if (!station.contains(id)) {
      err << "goniobias plan: sensor \"" << id << "\" is not in " << a.station << "\n";
      return kExitUsage;
    }
  }
  if (a.leg_start_enu_m.size() != 3 || a.leg_velocity_enu_mps.size() != 3 ||
      (!a.leg_acceleration_enu_mps2.empty() && a.leg_acceleration_enu_mps2.size() != 3)) {
    err << "goniobias plan: --leg-start-enu-m and --leg-velocity-enu-mps (and "
           "--leg-acceleration-enu-mps2) take three numbers E,N,U\n";
    return kExitUsage;
  }
  const core::TwoSensorPlanInput in = TwoSensorPlanInputOf(a, station);
  const core::Result<core::TwoSensorPlan> r = core::PlanTwoSensor(in);
  if (!r) {
    err << "goniobias plan: " << TwoSensorErrorText(r.error().code) << "\n";
    return kExitUsage;
  }
  if (r->status == core::EstimateStatus::kDegenerateGeometry) {
    // As the one-sensor plan: an unobservable geometry is refused, not printed as numbers.
    err << "goniobias plan: the biases are unobservable for this geometry ("
        << (r->reason.empty() ? std::string_view("singular Fisher information") : r->reason)
        << ")\n";
    return kExitUsage;
  }
  if (a.json) {
    out << TwoSensorPlanToJson(a, in, *r).dump(2) << "\n";
    return kExitOk;
  }
  out << std::setprecision(4);
  out << "two sensors: " << a.sensors[0] << " and " << a.sensors[1] << ", baseline "
      << BaselineM(in) << " m\n";
  out << "leg (ENU of " << a.sensors[0] << "): start (" << Vec3Text(in.leg.start_enu_m)
      << ") m, velocity (" << Vec3Text(in.leg.velocity_enu_mps) << ") m/s, " << in.leg.duration_s
      << " s, " << a.model << "; " << r->n_samples_per_sensor << " samples per sensor at "
      << in.rate_hz << " Hz\n";
  out << "sensor noise: sigma_beta " << in.sigma_beta_rad * kRadToArcsec << " arcsec, sigma_alpha "
      << in.sigma_alpha_rad * kRadToArcsec << " arcsec\n";
  out << "achievable sigmas (Cramer-Rao bound, reached by the joint ML fit):\n";
  for (std::size_t k = 0; k < 2; ++k) {
    out << "  " << a.sensors[k] << ": S_beta " << r->sigma_s_beta_rad[k] * kRadToArcsec
        << " arcsec, S_alpha " << r->sigma_s_alpha_rad[k] * kRadToArcsec << " arcsec\n";
  }
  if (in.options.estimate_clock_offset) {
    out << "  clock offset of " << a.sensors[1] << ": " << r->sigma_clock_offset_s << " s\n";
  }
  out << "median parallax " << r->median_parallax_rad * core::kRadToDeg << " deg, baseline tilt "
      << r->baseline_tilt_rad * core::kRadToDeg << " deg from the vertical\n";
  out << "status: " << core::ToString(r->status) << "\n";
  if (!r->reason.empty()) out << "warning: weak geometry: " << r->reason << "\n";
  return kExitOk;
}

nlohmann::json PlanToJson(const PlanArgs& a, const core::PlanResult& r, bool target_mode) {
  nlohmann::json j;
  j["mode"] = target_mode ? "max_sensor_noise" : "achievable_sigma";
  j["inclination_deg"] = a.inclination_deg;
  j["arc_deg"] = a.arc_deg;
  j["phase_start_deg"] = a.phase_start_deg;
  j["n_samples"] = r.n_samples;
  if (a.samples == 0) {
    j["rate_hz"] = a.rate_hz;
    j["duration_s"] = a.duration_s;
  }
  j["sigma_beta_arcsec"] = r.sigma_beta_rad * kRadToArcsec;
  j["sigma_alpha_arcsec"] = r.sigma_alpha_rad * kRadToArcsec;
  j["crlb_sigma_s_beta_arcsec"] = r.crlb_sigma_s_beta_rad * kRadToArcsec;
  j["sigma_s_beta_per_sigma_beta"] = r.sensitivity;
  if (target_mode) j["target_sigma_s_beta_arcsec"] = a.target_sigma_arcsec;
  j["weak_geometry"] =
      r.weak_reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(std::string(r.weak_reason));
  return j;
}

int RunPlan(const PlanArgs& a, std::ostream& out, std::ostream& err) {
  core::PlanGeometry g;
  g.inclination_rad = a.inclination_deg * kDegToRad;
  g.arc_rad = a.arc_deg * kDegToRad;
  g.phase_start_rad = a.phase_start_deg * kDegToRad;
  g.n_samples = a.samples;
  g.rate_hz = a.rate_hz;
  g.duration_s = a.duration_s;
  const bool target_mode = a.target_sigma_arcsec > 0.0;
  core::Result<core::PlanResult> r = core::Error{core::ErrorCode::kInvalidSigma, -1};
  if (target_mode) {
    r = core::PlanMaxSensorNoise(g, a.target_sigma_arcsec * kArcsecToRad, a.alpha_over_beta);
  } else {
    const double sb = a.sigma_arcsec > 0.0 ? a.sigma_arcsec : a.sigma_beta_arcsec;
    const double sa = a.sigma_arcsec > 0.0 ? a.sigma_arcsec : a.sigma_alpha_arcsec;
    r = core::PlanAchievableSigma(g, sb * kArcsecToRad, sa * kArcsecToRad);
  }
  if (!r) {
    err << "goniobias plan: " << ErrorText(r.error().code) << "\n";
    return kExitUsage;
  }
  if (a.json) {
    out << PlanToJson(a, *r, target_mode).dump(2) << "\n";
    return kExitOk;
  }
  out << std::setprecision(4);
  out << "geometry: plane inclination " << a.inclination_deg << " deg, arc " << a.arc_deg
      << " deg from phase " << a.phase_start_deg << " deg, " << r->n_samples << " samples\n";
  if (target_mode) {
    out << "target sigma of S_beta: " << a.target_sigma_arcsec << " arcsec\n";
    out << "largest sensor noise that meets it: sigma_beta " << r->sigma_beta_rad * kRadToArcsec
        << " arcsec, sigma_alpha " << r->sigma_alpha_rad * kRadToArcsec
        << " arcsec (sigma_alpha / sigma_beta = " << a.alpha_over_beta << ")\n";
  } else {
    out << "sensor noise: sigma_beta " << r->sigma_beta_rad * kRadToArcsec
        << " arcsec, sigma_alpha " << r->sigma_alpha_rad * kRadToArcsec << " arcsec\n";
    out << "achievable sigma of S_beta (Cramer-Rao bound, reached by the ML fit): "
        << r->crlb_sigma_s_beta_rad * kRadToArcsec << " arcsec\n";
  }
  out << "sigma of S_beta per arcsec of sigma_beta: " << r->sensitivity << "\n";
  if (!r->weak_reason.empty()) out << "warning: weak geometry: " << r->weak_reason << "\n";
  return kExitOk;
}

void RegisterPlanCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand(
      "plan",
      "Sensor sizing: achievable sigma of S_beta for a pass geometry and sensor noise, or "
      "the largest sensor noise that meets a target sigma (docs/method.md §7).\n"
      "Two sensors: --station FILE --sensors A,B --leg-start-enu-m E,N,U "
      "--leg-velocity-enu-mps E,N,U --duration-s T --rate-hz R --sigma-arcsec S prints the "
      "achievable sigmas of S_beta and S_alpha of both sensors for one target leg "
      "(docs/two_sensor.md)");
  auto* inclination = cmd->add_option("--inclination-deg", args->inclination_deg,
                                      "plane inclination theta to beta = 0, deg (eq. 5; "
                                      "required for one sensor)");
  auto* arc = cmd->add_option("--arc-deg", args->arc_deg,
                              "angle swept along the plane, deg (required for one sensor)");
  cmd->add_option("--phase-start-deg", args->phase_start_deg,
                  "phase of the first sample from the ascending node, deg (default 0)");
  auto* samples = cmd->add_option("--samples", args->samples, "number of samples N");
  auto* rate = cmd->add_option("--rate-hz", args->rate_hz, "sample rate, Hz (with --duration-s)");
  auto* duration = cmd->add_option("--duration-s", args->duration_s, "pass duration, s");
  samples->excludes(rate)->excludes(duration);
  rate->needs(duration);
  duration->needs(rate);
  auto* sigma = cmd->add_option("--sigma-arcsec", args->sigma_arcsec,
                                "sensor noise of both channels, arcsec (1 sigma)");
  auto* sigma_b = cmd->add_option("--sigma-beta-arcsec", args->sigma_beta_arcsec,
                                  "sensor noise of beta, arcsec (with --sigma-alpha-arcsec)");
  auto* sigma_a = cmd->add_option("--sigma-alpha-arcsec", args->sigma_alpha_arcsec,
                                  "sensor noise of alpha, arcsec");
  auto* target = cmd->add_option("--target-sigma-arcsec", args->target_sigma_arcsec,
                                 "target sigma of S_beta, arcsec: prints the largest sensor noise");
  auto* ratio = cmd->add_option("--alpha-to-beta-ratio", args->alpha_over_beta,
                                "with --target-sigma-arcsec: sigma_alpha / sigma_beta of the "
                                "sensor (default 1)");
  sigma->excludes(sigma_b)->excludes(sigma_a)->excludes(target);
  sigma_b->needs(sigma_a)->excludes(target);
  sigma_a->needs(sigma_b)->excludes(target);
  ratio->needs(target);
  cmd->add_flag("--json", args->json, "print JSON instead of text");
  auto* station = cmd->add_option("--station", args->station,
                                  "two-sensor plan: station JSON {\"sensors\": {ID: {\"lat_deg\", "
                                  "\"lon_deg\", \"height_m\"}}} (WGS-84)");
  auto* sensors = cmd->add_option("--sensors", args->sensors,
                                  "two-sensor plan: the two sensor ids of the station file, A,B "
                                  "(the leg is given in A's east-north-up frame)")
                      ->delimiter(',')
                      ->expected(2);
  auto* leg_start = cmd->add_option("--leg-start-enu-m", args->leg_start_enu_m,
                                    "two-sensor plan: target position at the leg's start, E,N,U "
                                    "metres from the first sensor")
                        ->delimiter(',')
                        ->expected(3);
  auto* leg_velocity = cmd->add_option("--leg-velocity-enu-mps", args->leg_velocity_enu_mps,
                                       "two-sensor plan: target velocity E,N,U, m/s")
                           ->delimiter(',')
                           ->expected(3);
  auto* leg_acceleration =
      cmd->add_option("--leg-acceleration-enu-mps2", args->leg_acceleration_enu_mps2,
                      "two-sensor plan: target acceleration E,N,U, m/s^2 (default 0; used by "
                      "--model quadratic)")
          ->delimiter(',')
          ->expected(3);
  auto* model = cmd->add_option("--model", args->model,
                                "two-sensor plan: trajectory model of the fit, constant_velocity "
                                "or quadratic")
                    ->capture_default_str()
                    ->check(CLI::IsMember({"constant_velocity", "quadratic"}));
  auto* clock = cmd->add_flag("--estimate-clock-offset", args->estimate_clock_offset,
                              "two-sensor plan: the fit also estimates the second sensor's clock "
                              "offset");
  station->needs(sensors)->needs(leg_start)->needs(leg_velocity);
  station->excludes(inclination)->excludes(arc)->excludes(samples)->excludes(target);
  for (CLI::Option* o : {sensors, leg_start, leg_velocity, leg_acceleration, model, clock}) {
    o->needs(station);
  }
  cmd->callback(
      [args, exit_code, samples, rate, sigma, sigma_b, target, inclination, arc, station]() {
        if (station->count() > 0) {
          if (rate->count() == 0 || (sigma->count() == 0 && sigma_b->count() == 0)) {
            std::cerr << "goniobias plan: a two-sensor plan needs --rate-hz, --duration-s and "
                         "--sigma-arcsec (or --sigma-beta-arcsec and --sigma-alpha-arcsec)\n";
            *exit_code = kExitUsage;
            return;
          }
          StationSensors station_sensors;
          std::string error;
          if (!LoadStationFile(args->station, &station_sensors, &error)) {
            std::cerr << error << "\n";
            *exit_code = kExitUsage;
            return;
          }
          *exit_code = RunTwoSensorPlan(*args, station_sensors, std::cout, std::cerr);
          return;
        }
        if (inclination->count() == 0 || arc->count() == 0) {
          std::cerr << "goniobias plan: give --inclination-deg and --arc-deg (one sensor), or "
                       "--station and --sensors (two sensors)\n";
          *exit_code = kExitUsage;
          return;
        }
        if (samples->count() == 0 && rate->count() == 0) {
          std::cerr << "goniobias plan: give --samples N, or --rate-hz R --duration-s T\n";
          *exit_code = kExitUsage;
          return;
        }
        if (sigma->count() == 0 && sigma_b->count() == 0 && target->count() == 0) {
          std::cerr << "goniobias plan: give --sigma-arcsec (or --sigma-beta-arcsec and "
                       "--sigma-alpha-arcsec), or --target-sigma-arcsec\n";
          *exit_code = kExitUsage;
          return;
        }
        *exit_code = RunPlan(*args, std::cout, std::cerr);
      });
}

}  // namespace goniobias::cli
