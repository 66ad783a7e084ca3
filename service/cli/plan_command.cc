#include "cli/plan_command.h"

#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <string>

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

}  // namespace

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
    return 2;
  }
  if (a.json) {
    out << PlanToJson(a, *r, target_mode).dump(2) << "\n";
    return 0;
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
  return 0;
}

void RegisterPlanCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand(
      "plan",
      "Sensor sizing: achievable sigma of S_beta for a pass geometry and sensor noise, or "
      "the largest sensor noise that meets a target sigma (docs/method.md §7)");
  cmd->add_option("--inclination-deg", args->inclination_deg,
                  "plane inclination theta to beta = 0, deg (eq. 5)")
      ->required();
  cmd->add_option("--arc-deg", args->arc_deg, "angle swept along the plane, deg")->required();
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
  cmd->callback([args, exit_code, samples, rate, sigma, sigma_b, target]() {
    if (samples->count() == 0 && rate->count() == 0) {
      std::cerr << "goniobias plan: give --samples N, or --rate-hz R --duration-s T\n";
      *exit_code = 2;
      return;
    }
    if (sigma->count() == 0 && sigma_b->count() == 0 && target->count() == 0) {
      std::cerr << "goniobias plan: give --sigma-arcsec (or --sigma-beta-arcsec and "
                   "--sigma-alpha-arcsec), or --target-sigma-arcsec\n";
      *exit_code = 2;
      return;
    }
    *exit_code = RunPlan(*args, std::cout, std::cerr);
  });
}

}  // namespace goniobias::cli
