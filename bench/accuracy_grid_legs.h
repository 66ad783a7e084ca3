// The accuracy grid's pass cells: straight legs near the zenith and low, and an orbit-like arc,
// each estimated as a pass (core/pass.h) unbinned and in bins of up to 64 samples. Per cell the
// z of every finite pass estimate against the truth, the share the estimator calls `ok`, and the
// pass sigma against the raw samples' CRLB (docs/accuracy.md "Passes near the zenith, binned").
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

namespace goniobias::bench {

struct LegCell {
  double peak_elevation_deg = 0.0;  // 0: the orbit-like arc (55 deg plane, 100 deg of arc)
  int rate_hz = 10;
  std::size_t max_pass_bins = 2048;
  // results
  int trials = 0, finite = 0, ok = 0;
  int max_bin_size = 0;              // raw samples in the largest bin of any trial
  double mean_z = 0.0, rms_z = 0.0;  // over finite estimates
  double max_sigma_over_crlb = 0.0;  // pass sigma / sqrt(CRLB) of its raw samples
  double crlb_arcsec = 0.0;          // of the raw samples (heading-independent)
};

// Runs every cell: peaks 89.5, 87, 80, 70 and 20 deg plus the orbit, each at 10 Hz x 8192 bins
// (unbinned), 10 Hz x 512 and 100 Hz x 512 bins (bins of up to 64). 300 s, 4" noise, S_beta
// +120", S_alpha +30", 3 km height, 200 m/s, random heading. Cell i uses seed + i.
std::vector<LegCell> RunLegCells(int trials, unsigned seed);

// The cells as a JSON array (no trailing newline) and as a Markdown table.
void WriteLegCellsJson(std::FILE* f, const std::vector<LegCell>& cells);
void WriteLegCellsMarkdown(std::FILE* f, const std::vector<LegCell>& cells, int trials,
                           unsigned seed);

}  // namespace goniobias::bench
