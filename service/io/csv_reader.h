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
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "io/recorded_data.h"

namespace goniobias::io {

// The CSV names of the format-independent types (CSV rows are never refused by the reader).
using CsvRow = RecordedRow;
using CsvData = RecordedData;
using CsvError = ReadError;  // column = 1-based field number, 0 when the whole line is at fault

// Parses the whole stream. Returns false and fills *error on the first malformed line.
bool ReadCsv(std::istream& in, CsvData* data, CsvError* error);

// The same parser one row at a time, for a file too large to hold (`estimate` streams it): reads
// `in` in blocks of kBlockBytes, splits a line without quotes in place (no allocation per row)
// and a quoted one as RFC 4180 says. Memory: one block plus the longest record. Not thread-safe;
// `in` must outlive the reader.
class CsvRowReader {
 public:
  static constexpr std::size_t kBlockBytes = 1 << 20;
  explicit CsvRowReader(std::istream& in);

  // The next row into *row (its channel_id assigned, so a reused row keeps its buffer). Returns
  // false at the end of the file, and when the file is malformed: then failed() is true and
  // error() says where (the header is read by the first call).
  bool Next(CsvRow* row);
  [[nodiscard]] bool failed() const { return failed_; }
  [[nodiscard]] const CsvError& error() const { return error_; }
  // Header columns not used (known once the first Next returned).
  [[nodiscard]] const std::vector<std::string>& ignored_columns() const { return ignored_; }

 private:
  struct Column {
    int col = -1;
    double to_rad = 1.0;
  };
  struct FieldView {
    std::string_view text;
    bool quoted = false;
  };
  bool NextLine(std::string_view* line);  // a physical line without its '\n'
  bool Split(std::string_view record);    // into fields_
  bool ReadHeader();
  bool Fail(std::size_t line, std::size_t column, std::string message);

  std::istream& in_;
  std::string buf_;
  std::size_t pos_ = 0;
  bool eof_ = false;
  std::size_t line_no_ = 0;
  std::size_t row_line_ = 0;
  std::vector<FieldView> fields_;
  std::vector<std::string> quoted_text_;  // the texts of a quoted record's fields
  std::size_t n_fields_ = 0;
  bool have_header_ = false;
  int col_channel_ = -1, col_t_ = -1;
  Column beta_, alpha_, sigma_beta_, sigma_alpha_;
  std::vector<std::string> ignored_;
  bool failed_ = false;
  CsvError error_;
};

}  // namespace goniobias::io
