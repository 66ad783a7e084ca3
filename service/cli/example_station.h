// `goniobias example --station-scale`: a station of real scale (core/synthetic_station.h) as the
// recorded CSV `estimate` reads, and its truth as JSON.
#pragma once

#include <cstdint>
#include <string>

#include "goniobias/core/synthetic_station.h"

namespace goniobias::cli {

// Writes every sample of MakeStation(spec, seed) to `csv_path` in time order (columns channel_id,
// t_s, beta_deg, alpha_deg, sigma_beta_arcsec, sigma_alpha_arcsec; times in whole milliseconds),
// and, when `truth_path` is not empty, the truth: per sensor its channels, S_beta and S_alpha
// (rad and arcsec), its noise and the combined CRLB of its legs; per leg its channel, span, peak
// elevation and CRLB (core::StationLegCrlbSigmaSBetaRad). Returns the exit code: 0, or 2 when a
// file cannot be written or `spec` is refused (the reason on stderr).
int WriteStationScaleExample(const core::StationSpec& spec, std::uint64_t seed,
                             const std::string& csv_path, const std::string& truth_path);

}  // namespace goniobias::cli
