// Reads recorded angle samples from CSV for the offline estimator.
//
// The first line is a header naming the columns (any order):
//   required: channel_id, t_s, and either beta_deg + alpha_deg or beta_rad + alpha_rad;
//   optional: sigma_beta_{deg,rad,arcsec}, sigma_alpha_{deg,rad,arcsec} (per-row 1-sigma noise;
//             empty or 0 means "use the command-line default").
// Unknown columns are reported and ignored. Blank lines and lines starting with '#' are skipped.
//
// Two kinds of bad input, kept apart on purpose:
//   - a malformed file (missing column, wrong field count, a field that is not a number):
//     ReadCsv fails with "FILE:LINE:COL: message" and nothing is estimated;
//   - a well-formed row whose values are unusable (NaN, beta beyond 90 deg, negative sigma):
//     kept, so the estimator refuses it, counts it per channel and names its line.
#pragma once

#include <cstddef>
#include <istream>
#include <string>
#include <vector>

#include "goniobias/core/types.h"

namespace goniobias::cli {

struct CsvRow {
  std::string channel_id;
  core::Sample sample;  // radians; sigma 0 = use the default
  std::size_t line = 0;
};

struct CsvData {
  std::vector<CsvRow> rows;
  std::vector<std::string> ignored_columns;
};

struct CsvError {
  std::size_t line = 0;    // 1-based
  std::size_t column = 0;  // 1-based field number, 0 when the whole line is at fault
  std::string message;
};

// Parses the whole stream. Returns false and fills *error on the first malformed line.
bool ReadCsv(std::istream& in, CsvData* data, CsvError* error);

}  // namespace goniobias::cli
