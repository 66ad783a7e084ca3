// The in-memory form of a recorded angle file, whatever its format (CSV or CCSDS TDM): the rows
// the estimator will see, the observations the reader itself refused (with line and reason), and
// what the file said about each channel. The readers fill it; EstimateChannels consumes it.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "goniobias/core/types.h"

namespace goniobias::io {

// One usable direction of one channel, in the order the file gave it.
struct RecordedRow {
  std::string channel_id;
  core::Sample sample;   // radians; sigma 0 = use the command-line default
  std::size_t line = 0;  // 1-based line of the row (TDM: of the ANGLE_1 or ANGLE_2 line first seen)
};

// An observation the reader could not turn into a sample although the file as a whole is sound
// (e.g. an ANGLE_2 without its ANGLE_1). Counted per channel and reason beside the estimator's own
// refusals. `reason` is a stable snake_case name.
struct RefusedRow {
  std::string channel_id;
  std::string reason;
  std::size_t line = 0;  // 1-based
};

// Corrections contained in the angles a channel's samples were built from (TDM only), degrees.
// `added_by_reader`: the file said CORRECTIONS_APPLIED = NO and the reader added them;
// false: the file said YES (already in the data) or gave no correction at all.
struct CorrectionSet {
  double angle_1_deg = 0.0;
  double angle_2_deg = 0.0;
  bool added_by_reader = false;
  std::size_t n_samples = 0;  // samples of the channel built with this set
};

// What a TDM said about one channel (PARTICIPANT_1/PARTICIPANT_2 pair), over all its segments.
struct ChannelSource {
  std::string angle_type;       // AZEL, RADEC, XEYN or XSYE
  std::string reference_frame;  // REFERENCE_FRAME of the segments (RADEC), else empty
  std::size_t segments = 0;
  std::vector<CorrectionSet> corrections;  // distinct sets, in order of first use
};

struct RecordedData {
  std::string format = "csv";  // "csv" or "tdm"
  std::vector<RecordedRow> rows;
  std::vector<RefusedRow> refused;                         // reader refusals, in file order
  std::vector<std::string> ignored_columns;                // CSV: header columns not used
  std::map<std::string, std::size_t> skipped_observables;  // TDM: data keyword -> lines skipped
  std::map<std::string, ChannelSource> sources;            // TDM: channel_id -> metadata
  std::vector<std::string> notes;  // for people: approximations made (e.g. UT1 taken as UTC)
};

// Why a file could not be read at all: "FILE:LINE:COL: message" once the caller adds FILE.
struct ReadError {
  std::size_t line = 0;    // 1-based
  std::size_t column = 0;  // 1-based (CSV: field number; TDM: character), 0 = the whole line
  std::string message;
};

}  // namespace goniobias::io
