// Reads recorded angle samples from CSV for the offline estimator.
//
// The first line is a header naming the columns (any order):
//   required: channel_id, t_s, and either beta_deg + alpha_deg or beta_rad + alpha_rad;
//   optional: sigma_beta_{deg,rad,arcsec}, sigma_alpha_{deg,rad,arcsec} (per-row 1-sigma noise;
//             empty or 0 means "use the command-line default").
// Unknown columns are reported and ignored. Blank lines and lines starting with '#' are skipped.
// Spellings other tools write are accepted: a UTF-8 byte-order mark before the header, CRLF line
// ends, and RFC 4180 quoting ("a, b" is one field, "" inside quotes is one quote, a quoted field
// may span lines; the row keeps the line it starts on).
//
// Two kinds of bad input, kept apart on purpose:
//   - a malformed file (missing column, wrong field count, a field that is not a number, text
//     after a closing quote, a quote left open at the end of the file):
//     ReadCsv fails with "FILE:LINE:COL: message" and nothing is estimated;
//   - a well-formed row whose values are unusable (NaN, beta beyond 90 deg, negative sigma):
//     kept, so the estimator refuses it, counts it per channel and names its line.
#pragma once

#include <istream>

#include "cli/recorded_data.h"

namespace goniobias::cli {

// The CSV names of the format-independent types (CSV rows are never refused by the reader).
using CsvRow = RecordedRow;
using CsvData = RecordedData;
using CsvError = ReadError;  // column = 1-based field number, 0 when the whole line is at fault

// Parses the whole stream. Returns false and fills *error on the first malformed line.
bool ReadCsv(std::istream& in, CsvData* data, CsvError* error);

}  // namespace goniobias::cli
