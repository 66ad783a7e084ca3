// `goniobias plan`: sensor sizing (docs/method.md §7). For a pass geometry (plane inclination, arc,
// samples or rate x duration) it prints either the achievable sigma of S_beta for a sensor noise,
// or the largest sensor noise that meets a target sigma. Numbers come from core/plan.h (the
// Cramer-Rao bound, which the ML fit reaches: docs/accuracy.md).
// With --station and --sensors A,B it plans the two-sensor estimate instead: the achievable sigmas
// of both biases of both sensors for their baseline, a target leg and a noise
// (core::PlanTwoSensor, docs/two_sensor.md).
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/station_file.h"
#include "goniobias/core/plan.h"
#include "goniobias/core/two_sensor.h"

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
  // Two-sensor plan: the two sensors of the station file, and the leg in the first sensor's ENU
  // frame (origin at the sensor); rate_hz, duration_s and the sigmas as above.
  std::string station;
  std::vector<std::string> sensors;               // exactly two ids of the station file
  std::vector<double> leg_start_enu_m;            // 3 numbers
  std::vector<double> leg_velocity_enu_mps;       // 3 numbers
  std::vector<double> leg_acceleration_enu_mps2;  // 3 numbers, or empty (0)
  std::string model = "constant_velocity";        // or "quadratic"
  bool estimate_clock_offset = false;
};

// Runs the plan and writes the result (human-readable, units in every label, or JSON) to `out`;
// errors go to `err` as one line. Returns the exit code (0 ok, 2 bad arguments or geometry).
int RunPlan(const PlanArgs& args, std::ostream& out, std::ostream& err);

// The result as JSON (units in every key).
nlohmann::json PlanToJson(const PlanArgs& args, const core::PlanResult& result, bool target_mode);

// The core input of a two-sensor plan (sensors, leg, rate, noise, model) from the arguments; the
// sensors must be in `station` (RunTwoSensorPlan checks).
core::TwoSensorPlanInput TwoSensorPlanInputOf(const PlanArgs& args, const StationSensors& station);

// The two-sensor plan's result as JSON (units in every key, NaN as null).
nlohmann::json TwoSensorPlanToJson(const PlanArgs& args, const core::TwoSensorPlanInput& input,
                                   const core::TwoSensorPlan& plan);

// Runs a two-sensor plan (text or JSON to `out`, one error line to `err`); returns the exit code
// (0 ok, also for a weak or degenerate geometry, which the output states; 2 bad arguments).
int RunTwoSensorPlan(const PlanArgs& args, const StationSensors& station, std::ostream& out,
                     std::ostream& err);

// Registers the `plan` subcommand; sets *exit_code when it runs.
void RegisterPlanCommand(CLI::App& app, int* exit_code);

}  // namespace goniobias::cli
