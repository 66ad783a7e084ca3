// Samples to a recorded CSV and back, for the `goniobias estimate` tests: radians with 17
// digits and times in whole milliseconds, so that the round trip is exact for samples stamped in
// whole milliseconds.
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "goniobias/core/types.h"
#include "io/csv_reader.h"

namespace goniobias::testing {

// Channel -> samples as a CSV with a header row (channels in map order).
inline std::string ToCsv(const std::map<std::string, std::vector<core::Sample>>& channels) {
  std::ostringstream csv;
  csv.precision(17);
  csv << "channel_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,sigma_alpha_rad\n";
  for (const auto& [id, samples] : channels) {
    for (const core::Sample& s : samples) {
      csv << id << ',' << s.t_ns / 1'000'000 << "e-3," << s.beta_rad << ',' << s.alpha_rad << ','
          << s.sigma_beta_rad << ',' << s.sigma_alpha_rad << "\n";
    }
  }
  return csv.str();
}

// One channel's samples as `goniobias estimate` reads them back from ToCsv (alpha normalised).
inline std::vector<core::Sample> AsRead(const std::string& id,
                                        const std::vector<core::Sample>& samples) {
  io::CsvData data;
  io::CsvError err;
  std::istringstream in(ToCsv({{id, samples}}));
  EXPECT_TRUE(io::ReadCsv(in, &data, &err)) << err.message;
  std::vector<core::Sample> out;
  for (const io::CsvRow& row : data.rows) {
    core::Sample x = row.sample;
    x.alpha_rad = core::NormalizeAlphaRad(x.alpha_rad);
    out.push_back(x);
  }
  return out;
}

}  // namespace goniobias::testing
