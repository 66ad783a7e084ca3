// Fuzzes the CCSDS TDM reader (KVN and XML) and the offline estimator behind it. Invariants beyond
// "no crash, no sanitizer finding": a refused file says why; every number in the report is finite
// or null.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "cli/estimate_command.h"
#include "io/tdm_reader.h"

namespace {

void RequireFiniteNumbers(const nlohmann::json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) std::abort();
  if (j.is_structured()) {
    for (const auto& v : j) RequireFiniteNumbers(v);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  goniobias::io::RecordedData recorded;
  goniobias::io::ReadError error;
  if (!goniobias::io::ReadTdm(text, &recorded, &error)) {
    if (error.message.empty()) std::abort();
    return 0;
  }
  if (recorded.rows.size() > 2000) return 0;  // keep each run fast
  const goniobias::cli::EstimateSettings settings;
  RequireFiniteNumbers(goniobias::cli::EstimateChannels(recorded, settings));
  return 0;
}
