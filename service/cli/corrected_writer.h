// `goniobias estimate --corrected-out FILE.csv`: every accepted sample with its beta corrected by
// the estimated bias (core/compensation.h: the sensor's estimate, else the channel's ok estimate,
// else uncorrected and flagged), the widened sigma and which estimate was applied. Offline the
// estimates are the final ones of the file (the sensor's combination of all its passes, the
// channel's estimate over all its samples); the service applies the latest estimate it has when
// a sample arrives (docs/service.md, "Compensated angles").
#pragma once

#include <nlohmann/json.hpp>
#include <ostream>
#include <vector>

#include "cli/estimate_command.h"

namespace goniobias::cli {

// The header line (no newline): units in every column name.
extern const char* const kCorrectedCsvHeader;

// Writes the header and one row per sample of `estimated` (channels in their order, samples in
// time order). `report` is what EstimateChannels returned for the same data (its "sensors" and
// its channels' "sensor_id"). Never throws on data.
void WriteCorrectedCsv(const nlohmann::json& report, const std::vector<EstimatedChannel>& estimated,
                       std::ostream& out);

}  // namespace goniobias::cli
