// `goniobias estimate`'s run apart from its flags: the settings the flags make, and the path that
// reads a whole file into memory (a TDM, standard input, --tdm-out, --station, a CSV whose rows
// are not in time order per channel); a CSV file otherwise streams (estimate_stream.h).
#pragma once

#include <cstddef>
#include <fstream>
#include <istream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/estimate_command.h"

namespace goniobias::cli {

// The machine's cores (at least 1): the default of --threads.
int DefaultThreads();

// The flags of `goniobias estimate` (estimate_command.cc documents each).
struct EstimateArgs {
  std::string input;
  std::string format = "auto";
  std::string truth;
  double sigma_beta_arcsec = 10.0;
  double sigma_alpha_arcsec = 10.0;
  double max_bias_deg = 5.0;
  double max_sigma_arcsec = 1800.0;
  std::string method = "fit";
  std::string sigma_source = "auto";
  bool table = false;
  std::string tdm_out;
  bool tdm_out_applied = false;
  std::string tdm_angle_type = "AZEL";
  std::string tdm_t0 = "1970-01-01T00:00:00";
  double pass_gap_s = 60.0;
  std::size_t max_pass_bins = core::PassConfig{}.max_pass_bins;
  double sensor_process_noise_rad2_per_s = 0.0;
  std::string pointing_terms = "s_beta";
  std::string pointing_candidates;
  std::string sensor_map;
  std::string corrected_out;
  std::string station;
  std::string joint_model = "constant_velocity";
  bool estimate_clock_offset = false;
  int threads = DefaultThreads();
};

// The settings of `args` (`*_declared`: the --sigma-*-arcsec flags were given). Reads the sensor
// map and the station file; on a problem says it on stderr and returns false (exit 2).
bool MakeEstimateSettings(const EstimateArgs& args, bool beta_declared, bool alpha_declared,
                          EstimateSettings* settings);

// True when the file, judged by its start, is a CSV and not a TDM (tdm_reader.h LooksLikeTdm).
// Rewinds the file. A start of comments only (a TDM's header comments can run long) is not judged
// (false): the caller then reads the whole file.
bool IsCsvByItsStart(std::ifstream& file);

// Reads all of `in` (CSV or TDM; known_csv: a CSV, parsed as read without holding its text),
// estimates it (EstimateChannels) into *out and writes --corrected-out and --tdm-out. On a
// problem says it on stderr and returns false (exit 2).
bool EstimateInMemory(const EstimateArgs& args, std::istream& in, bool known_csv,
                      const EstimateSettings& settings, nlohmann::json* out);

}  // namespace goniobias::cli
