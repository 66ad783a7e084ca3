// `goniobias history`: one sensor's passes and its estimate over time, read from the sensor store
// the service writes (service/store, docs/sensors.md "Store"). Text (units in every label), JSON
// (--json) and a PNG drawn by gnuplot (--plot: S_beta +- sigma per pass, the sensor estimate's
// band over time).
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

namespace goniobias::cli {

struct HistoryArgs {
  std::string sensor_id;
  std::string store_dir;    // --store
  std::string config_file;  // --config: its store.dir
  std::string plot_png;     // "" = no plot
  bool json = false;
};

// Returns the exit code: 0 ok; 1 no store, an unreadable one, no gnuplot or a failed plot; 2 an
// unknown sensor or no store named. Errors go to `err` as one line with the path.
int RunHistory(const HistoryArgs& args, std::ostream& out, std::ostream& err);

void RegisterHistoryCommand(CLI::App& app, int* exit_code);

}  // namespace goniobias::cli
