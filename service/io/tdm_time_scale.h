// The time scales of a CCSDS TDM (CCSDS 503.0-B-2 §3.3.2.6 TIME_SYSTEM) and its epoch text, as
// the TDM reader and writer use them: every epoch becomes TAI nanoseconds since
// 1958-01-01T00:00:00 TAI, a continuous scale, so that intervals across a leap second stay right.
//
// Per TIME_SYSTEM:
//   TAI as is; UTC + TAI-UTC from a built-in leap-second table (1972 .. 2017-01-01, 37 s;
//   UTC epochs before 1972 are refused); GPS, GST, QZSST + 19 s; BDT + 33 s; TT - 32.184 s;
//   TDB treated as TT (|TDB - TT| < 1.7 ms); UT1 treated as UTC (|UT1 - UTC| < 0.9 s, held
//   near-constant over a pass, so sample intervals are unaffected; absolute times are off by it).
//   TCB, TCG, GMST, MET, MRT and SCLK are standard values this code does not convert.
// Epochs are YYYY-MM-DDThh:mm:ss[.f...][Z] or YYYY-DDDThh:mm:ss[.f...][Z] (day of year), years
// kMinEpochYear..kMaxEpochYear; second 60 only on a UTC leap-second day; fractions beyond
// nanoseconds are rounded.
//
// The calendar is std::chrono's (C++20 year_month_day, sys_days). The leap seconds are a table of
// our own: the C++20 tzdb and utc_clock would carry them, but GCC 12's libstdc++ (Debian 12) has
// neither, nor chrono::parse. Pure functions: thread-safe, and only the text they return allocates.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace goniobias::io {

// The earliest and latest years of an epoch: TAI ns since 1958 in int64 covers +-292 years.
inline constexpr int kMinEpochYear = 1900;
inline constexpr int kMaxEpochYear = 2199;

// What this code makes of a TIME_SYSTEM value.
enum class TimeSystemSupport {
  kUnknown,      // not a CCSDS value: the file is malformed
  kUnsupported,  // a CCSDS value that is not converted (TCB, TCG, GMST, MET, MRT, SCLK)
  kConverted,    // converted to TAI as the file header says
};
TimeSystemSupport SupportOf(std::string_view time_system);

// True when `epoch` is an epoch of the syntax above with every field in range, whatever its
// time system (second 60 is accepted here; EpochToTaiNs checks it against the leap seconds).
bool IsWellFormedEpoch(std::string_view epoch);

// Epoch text in `time_system` -> TAI ns since 1958-01-01T00:00:00 TAI.
// Returns nullopt with *reason set: "malformed" (syntax or a field out of range, or second 60
// off a UTC leap-second day), "unsupported_time_system" (also for an unknown one), or
// "utc_before_1972" (a UTC or UT1 epoch before the leap-second table).
std::optional<std::int64_t> EpochToTaiNs(std::string_view epoch, std::string_view time_system,
                                         std::string_view* reason);

// The inverse of EpochToTaiNs: TAI ns since 1958 -> "YYYY-MM-DDThh:mm:ss.fffffffff" in
// `time_system` (nanosecond digits, so EpochToTaiNs gives back the same t_ns). UTC shows an
// instant inside an inserted leap second as second 60 (2016-12-31T23:59:60.5); UT1 and TDB are
// written as UTC and TT, as they are read. Returns nullopt with *reason set:
// "unsupported_time_system", "utc_before_1972", or "malformed" (a year outside
// kMinEpochYear..kMaxEpochYear).
std::optional<std::string> TaiNsToEpoch(std::int64_t tai_ns, std::string_view time_system,
                                        std::string_view* reason);

}  // namespace goniobias::io
