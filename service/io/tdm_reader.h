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
// Time: every epoch becomes TAI nanoseconds since 1958-01-01T00:00:00 TAI (Sample::t_ns), per
// TIME_SYSTEM as tdm_time_scale.h says (epoch syntax, leap seconds, the scales converted and
// those refused). Each approximation made (UT1 taken as UTC, TDB as TT) is recorded in
// RecordedData::notes.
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

#include <istream>
#include <string_view>

#include "io/recorded_data.h"
#include "io/tdm_time_scale.h"  // EpochToTaiNs, TaiNsToEpoch: the reader's epochs

namespace goniobias::io {

// True when `text` looks like a TDM: after an optional UTF-8 byte-order mark and white space, it
// starts with '<' (XML: "<?xml", "<tdm") or its first keyword is CCSDS_TDM_VERS.
bool LooksLikeTdm(std::string_view text);

// Parses a whole TDM (KVN or XML, told apart by the first non-blank character) into *data
// (format "tdm"). Returns false and fills *error on the first fault that makes the file malformed.
// Not thread-safe per *data; allocates.
bool ReadTdm(std::string_view text, RecordedData* data, ReadError* error);
bool ReadTdm(std::istream& in, RecordedData* data, ReadError* error);

}  // namespace goniobias::io
