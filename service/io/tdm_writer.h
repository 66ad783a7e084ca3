// Writes the estimate of every channel back as a CCSDS TDM 2.0 (KVN), so a station's tools can
// ingest the correction (`goniobias estimate --tdm-out FILE [--tdm-out-applied]`).
//
// What the file contains (docs/design.md, "The TDM the estimator writes"):
//   - one segment per channel (not per input segment: the estimate is per channel), in the
//     report's channel order; a channel without any usable sample gets no segment, only a
//     header COMMENT;
//   - metadata: COMMENT lines with status, method, n_samples, S_beta and sigma (arcsec);
//     TIME_SYSTEM; PARTICIPANT_1/2 from channel_id "P1/P2" (a CSV id without exactly one '/'
//     inside: PARTICIPANT_1 = the id with '/' as '_', PARTICIPANT_2 = kUnknownParticipant);
//     MODE = SEQUENTIAL; PATH = 2,1; ANGLE_TYPE (and REFERENCE_FRAME) from the TDM input, or
//     TdmOutOptions::csv_angle_type; START_TIME/STOP_TIME; and, when the channel has an
//     estimate, CORRECTION_ANGLE_2 = -S_beta (degrees) with CORRECTIONS_APPLIED = NO, or YES
//     with the angles corrected (apply_correction). No estimate: neither keyword, and a COMMENT
//     saying why;
//   - data: ANGLE_1 = alpha, ANGLE_2 = beta of exactly the samples the estimator was given
//     (rows it or the reader refused are left out and counted in a COMMENT), in time order,
//     degrees with 12 decimals, epochs with 9 (nanoseconds: t_ns reads back unchanged).
//     The angles are the ones the estimate is about: corrections the reader added
//     (CORRECTIONS_APPLIED = NO in the input) are included in them and named in a COMMENT, and
//     the input's CORRECTION_ANGLE_n are not repeated, so that reading the file back yields the
//     same samples plus only CORRECTION_ANGLE_2 = -S_beta.
// Time: a TDM input's channel keeps the TIME_SYSTEM of its input segments (TAI when they
// differ or cannot be told); a CSV input is written in UTC, t_s taken as POSIX seconds (days of
// 86400 s) after TdmOutOptions::csv_t0 (default 1970-01-01T00:00:00, i.e. t_s = Unix time).
// The writer never emits NaN: non-finite numbers are left out.
#pragma once

#include <cstddef>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "goniobias/core/types.h"
#include "io/recorded_data.h"

namespace goniobias::io {

// PARTICIPANT_2 of a CSV channel whose id does not name a pair.
inline constexpr std::string_view kUnknownParticipant = "UNKNOWN";

// One channel as estimated, in the writer's own terms (strings, not core's enums, so the
// file format does not follow changes of core's status types).
struct TdmOutChannel {
  std::string channel_id;
  // The samples the estimator was given, in time order: radians, alpha as read (not
  // normalized), t_ns on the reader's scale (TDM: TAI ns since 1958; CSV: t_s in ns).
  std::vector<core::Sample> samples;
  std::string status;         // "ok", "weak_geometry", ..., "too_few_samples", ...
  std::string reason;         // empty when ok
  std::string method;         // "ml_fit", "triples", "pass_combination", "none"
  bool has_estimate = false;  // the status carries numbers (core::HasEstimate)
  double s_beta_rad = std::numeric_limits<double>::quiet_NaN();
  double sigma_s_beta_rad = std::numeric_limits<double>::quiet_NaN();
  int n_samples = 0;          // samples the estimate used
  std::size_t n_refused = 0;  // rows the reader or the estimator refused (not written)
};

struct TdmOutOptions {
  bool apply_correction = false;        // true: ANGLE_2 = beta - S_beta, CORRECTIONS_APPLIED = YES
  std::string csv_angle_type = "AZEL";  // ANGLE_TYPE of a CSV input: AZEL, RADEC, XEYN, XSYE
  std::string csv_t0 = "1970-01-01T00:00:00";  // the UTC calendar instant of a CSV's t_s = 0
  std::string creation_date;                   // CREATION_DATE (UTC); empty: the current time
  std::string originator = "GONIOBIAS";
};

// TIME_SYSTEM of each channel of a TDM input, found from the line each row came from (the
// reader keeps no time system, only TAI ns): the TIME_SYSTEM given last before the row's line.
// A channel whose rows fall under different time systems, or on a line holding several, is left
// out (the writer then uses TAI, which is always exact).
std::map<std::string, std::string> TdmChannelTimeSystems(std::string_view tdm_text,
                                                         const RecordedData& data);

// Writes `channels` (estimated from `data`) as a KVN TDM into *out. time_systems: from
// TdmChannelTimeSystems (TDM input; ignored for CSV). Returns false with *error set when nothing
// sound can be written: an unknown csv_angle_type or csv_t0, a CSV epoch before 1972 (UTC has no
// leap-second table there), or no channel with a sample.
bool WriteTdmKvn(const RecordedData& data, const std::vector<TdmOutChannel>& channels,
                 const std::map<std::string, std::string>& time_systems,
                 const TdmOutOptions& options, std::string* out, std::string* error);

}  // namespace goniobias::io
