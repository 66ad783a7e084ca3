// `goniobias plan`: sensor sizing (docs/method.md §7). For a pass geometry (plane inclination, arc,
// samples or rate x duration) it prints either the achievable sigma of S_beta for a sensor noise,
// or the largest sensor noise that meets a target sigma. Numbers come from core/plan.h (the
// Cramer-Rao bound, which the ML fit reaches: docs/accuracy.md).
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "goniobias/core/plan.h"

namespace goniobias::cli {

// Parsed `plan` arguments, in the units of the flags.
struct PlanArgs {
  double inclination_deg = 0.0;
  double arc_deg = 0.0;
  double phase_start_deg = 0.0;
  int samples = 0;
  double rate_hz = 0.0;
  double duration_s = 0.0;
  double sigma_arcsec = 0.0;       // both channels
  double sigma_beta_arcsec = 0.0;  // or each one
  double sigma_alpha_arcsec = 0.0;
  double target_sigma_arcsec = 0.0;
  double alpha_over_beta = 1.0;  // target mode: sigma_alpha / sigma_beta of the sensor
  bool json = false;
};

// Runs the plan and writes the result (human-readable, units in every label, or JSON) to `out`;
// errors go to `err` as one line. Returns the exit code (0 ok, 2 bad arguments or geometry).
int RunPlan(const PlanArgs& args, std::ostream& out, std::ostream& err);

// The result as JSON (units in every key).
nlohmann::json PlanToJson(const PlanArgs& args, const core::PlanResult& result, bool target_mode);

// Registers the `plan` subcommand; sets *exit_code when it runs.
void RegisterPlanCommand(CLI::App& app, int* exit_code);

}  // namespace goniobias::cli
