// Fuzzes the offline path a recorded file takes: ReadCsv, then EstimateChannels and the JSON
// report. Invariants checked beyond "no crash, no sanitizer finding": a file ReadCsv refuses has an
// error with a line number of the input and a message; every estimate number in the report is
// finite or null (the report never carries NaN or inf as a number).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "cli/estimate_command.h"
#include "io/csv_reader.h"

namespace {

void RequireFiniteNumbers(const nlohmann::json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) std::abort();
  if (j.is_structured()) {
    for (const auto& v : j) RequireFiniteNumbers(v);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  goniobias::io::CsvData csv;
  goniobias::io::CsvError error;
  if (!goniobias::io::ReadCsv(in, &csv, &error)) {
    // A refusal says why and names a line of the input (0: the input as a whole, e.g. no header).
    const auto lines = static_cast<std::size_t>(std::count(data, data + size, '\n')) + 1;
    if (error.message.empty() || error.line > lines) std::abort();
    return 0;
  }
  if (csv.rows.size() > 2000) return 0;  // keep each run fast; size is not what is fuzzed here
  const goniobias::cli::EstimateSettings settings;
  RequireFiniteNumbers(goniobias::cli::EstimateChannels(csv, settings));
  return 0;
}
