// Reads the angle data of a CCSDS Tracking Data Message (TDM, CCSDS 503.0-B-1 "1.0" and
// 503.0-B-2 "2.0"), in its KVN (keyword = value text) or XML form, into RecordedData for the
// offline estimator.
//
// What is taken from the message:
//   - one channel per PARTICIPANT_1/PARTICIPANT_2 pair, channel_id "P1/P2" (the sensor is
//     PARTICIPANT_1); the same pair in several segments is one channel;
//   - ANGLE_1 and ANGLE_2 of the same epoch are paired into one direction:
//     beta = ANGLE_2 (elevation, declination, Y angle: the latitude-like one whose bias is
//     estimated), alpha = ANGLE_1 (azimuth, right ascension, X angle), for ANGLE_TYPE AZEL,
//     RADEC, XEYN and XSYE alike; degrees in the file, radians in the samples;
//   - CORRECTION_ANGLE_1/2 (degrees): with CORRECTIONS_APPLIED = NO the reader adds them to the
//     angles; with YES they are already in the data. Either way ChannelSource::corrections
//     records what the samples contain;
//   - the TDM carries no per-sample noise: every sigma is 0 ("use the command-line default").
// Every other observable (RANGE, DOPPLER_*, RECEIVE_FREQ_n, MAG, RCS, ...) is skipped and
// counted by keyword in RecordedData::skipped_observables.
//
// Time: every epoch becomes TAI nanoseconds since 1958-01-01T00:00:00 TAI (Sample::t_ns), a
// continuous scale, so intervals across a leap second stay right. Per TIME_SYSTEM:
//   TAI as is; UTC + TAI-UTC from a built-in leap-second table (1972 .. 2017-01-01, 37 s;
//   UTC epochs before 1972 are refused); GPS, GST, QZSST + 19 s; BDT + 33 s; TT - 32.184 s;
//   TDB treated as TT (|TDB - TT| < 1.7 ms); UT1 treated as UTC (|UT1 - UTC| < 0.9 s, held
//   near-constant over a pass, so sample intervals are unaffected; absolute times are off by it).
//   Each such approximation is recorded in RecordedData::notes.
// Epochs are YYYY-MM-DDThh:mm:ss[.f...][Z] or YYYY-DDDThh:mm:ss[.f...][Z] (day of year);
// second 60 only on a UTC leap-second day; fractions beyond nanoseconds are rounded.
//
// Two kinds of bad input, kept apart on purpose (as in the CSV reader):
//   - a malformed file: ReadTdm fails with "FILE:LINE:COL: message" (COL = character, 1-based;
//     XML: the parser's line, COL of the element when found, else 0) and nothing is estimated.
//     These are: a missing or unknown CCSDS_TDM_VERS; META/DATA blocks out of order or
//     unclosed; a header keyword other than CREATION_DATE, ORIGINATOR, MESSAGE_ID; ANGLE_n among
//     the metadata; a line that is not "KEYWORD = value" (data: "KEYWORD = EPOCH VALUE"); an epoch
//     or angle that does not parse; an unknown ANGLE_TYPE or TIME_SYSTEM; a duplicated metadata
//     keyword; a segment without PARTICIPANT_1, or angles in one without PARTICIPANT_2; a
//     participant name containing '/' (it would make channel ids ambiguous);
//     CORRECTION_ANGLE_n without CORRECTIONS_APPLIED (or a value other than YES/NO);
//   - a well-formed observation that cannot be used: counted in RecordedData::refused with its
//     line under one of these reasons:
//       missing_angle_1 / missing_angle_2   an ANGLE_2 (ANGLE_1) with no partner of its epoch;
//       epoch_out_of_order                  a direction older than the previous one of its
//                                           segment (line of its first angle line);
//       angle_1_out_of_range                ANGLE_1 outside [-180, 360) deg;
//       angle_2_out_of_range                ANGLE_2 outside [-90, 90] deg;
//       no_angle_type                       angles in a segment without ANGLE_TYPE;
//       no_time_system                      angles in a segment without TIME_SYSTEM;
//       unsupported_time_system             a standard TIME_SYSTEM this reader cannot convert
//                                           (TCB, TCG, GMST, MET, MRT, SCLK);
//       utc_before_1972                     a UTC (or UT1) epoch before the leap-second table;
//       angle_frame_differs                 a segment whose ANGLE_TYPE/REFERENCE_FRAME differs
//                                           from the one the channel started with (never mixed).
//     A non-finite angle is kept, so the estimator refuses it as for CSV.
#pragma once

#include <cstdint>
#include <istream>
#include <optional>
#include <string>
#include <string_view>

#include "io/recorded_data.h"

namespace goniobias::io {

// True when `text` looks like a TDM: after an optional UTF-8 byte-order mark and white space, it
// starts with '<' (XML: "<?xml", "<tdm") or its first keyword is CCSDS_TDM_VERS.
bool LooksLikeTdm(std::string_view text);

// Parses a whole TDM (KVN or XML, told apart by the first non-blank character) into *data
// (format "tdm"). Returns false and fills *error on the first fault that makes the file malformed.
// Not thread-safe per *data; allocates.
bool ReadTdm(std::string_view text, RecordedData* data, ReadError* error);
bool ReadTdm(std::istream& in, RecordedData* data, ReadError* error);

// Epoch text in `time_system` -> TAI ns since 1958-01-01T00:00:00 TAI. Exposed for tests.
// Returns nullopt with *reason set: "malformed" (syntax or a field out of range), or a refusal
// reason of the list above (unsupported_time_system, utc_before_1972).
std::optional<std::int64_t> EpochToTaiNs(std::string_view epoch, std::string_view time_system,
                                         std::string_view* reason);

// The inverse of EpochToTaiNs: TAI ns since 1958 -> "YYYY-MM-DDThh:mm:ss.fffffffff" in
// `time_system` (nanosecond digits, so EpochToTaiNs gives back the same t_ns). UTC shows an
// instant inside an inserted leap second as second 60 (2016-12-31T23:59:60.5); UT1 and TDB are
// written as UTC and TT, as they are read. Returns nullopt with *reason set:
// "unsupported_time_system", "utc_before_1972", or "malformed" (a year outside 1900..2199).
std::optional<std::string> TaiNsToEpoch(std::int64_t tai_ns, std::string_view time_system,
                                        std::string_view* reason);

}  // namespace goniobias::io
