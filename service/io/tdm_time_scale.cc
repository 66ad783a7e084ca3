// TDM epochs <-> TAI ns since 1958 (tdm_time_scale.h): the epoch syntax, the civil calendar
// (std::chrono), the leap-second table and the fixed offsets of the other scales.
#include "io/tdm_time_scale.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <iterator>

namespace goniobias::io {
namespace {

using std::chrono::days;
using std::chrono::sys_days;
using std::chrono::year;
using std::chrono::year_month_day;

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kSPerDay = 86'400;
constexpr std::int64_t kNsPerDay = kSPerDay * kNsPerS;

// Day 0 of the TDM's count, 1958-01-01, as a proleptic Gregorian date.
constexpr sys_days kDay0 = year{1958} / std::chrono::January / 1;

// Days since 1958-01-01 of a valid date.
constexpr std::int64_t Days58(const year_month_day& date) {
  return (sys_days{date} - kDay0).count();
}
constexpr std::int64_t Days58(int y, unsigned m, unsigned d) {
  return Days58(year{y} / std::chrono::month{m} / std::chrono::day{d});
}

// TAI - UTC from each UTC date on (IERS Bulletin C). Must be extended when the IERS announces
// a new leap second; none has been since 2017-01-01 and none is scheduled at the time of writing.
struct LeapEntry {
  std::int64_t day58;  // UTC date of the change, days since 1958-01-01
  int tai_minus_utc_s;
};
constexpr std::array<LeapEntry, 28> kLeapSeconds = {{
    {Days58(1972, 1, 1), 10}, {Days58(1972, 7, 1), 11}, {Days58(1973, 1, 1), 12},
    {Days58(1974, 1, 1), 13}, {Days58(1975, 1, 1), 14}, {Days58(1976, 1, 1), 15},
    {Days58(1977, 1, 1), 16}, {Days58(1978, 1, 1), 17}, {Days58(1979, 1, 1), 18},
    {Days58(1980, 1, 1), 19}, {Days58(1981, 7, 1), 20}, {Days58(1982, 7, 1), 21},
    {Days58(1983, 7, 1), 22}, {Days58(1985, 7, 1), 23}, {Days58(1988, 1, 1), 24},
    {Days58(1990, 1, 1), 25}, {Days58(1991, 1, 1), 26}, {Days58(1992, 7, 1), 27},
    {Days58(1993, 7, 1), 28}, {Days58(1994, 7, 1), 29}, {Days58(1996, 1, 1), 30},
    {Days58(1997, 7, 1), 31}, {Days58(1999, 1, 1), 32}, {Days58(2006, 1, 1), 33},
    {Days58(2009, 1, 1), 34}, {Days58(2012, 7, 1), 35}, {Days58(2015, 7, 1), 36},
    {Days58(2017, 1, 1), 37},
}};

enum class Scale { kTai, kUtc, kUt1, kGps, kBdt, kTt };

struct TimeSystemInfo {
  std::string_view name;
  std::optional<Scale> scale;  // nullopt: a standard value this code does not convert
};
constexpr std::array<TimeSystemInfo, 15> kTimeSystems = {{
    {"UTC", Scale::kUtc},
    {"TAI", Scale::kTai},
    {"GPS", Scale::kGps},
    {"GST", Scale::kGps},
    {"QZSST", Scale::kGps},
    {"BDT", Scale::kBdt},
    {"TT", Scale::kTt},
    {"TDB", Scale::kTt},
    {"UT1", Scale::kUt1},
    {"TCB", std::nullopt},
    {"TCG", std::nullopt},
    {"GMST", std::nullopt},
    {"MET", std::nullopt},
    {"MRT", std::nullopt},
    {"SCLK", std::nullopt},
}};

const TimeSystemInfo* FindTimeSystem(std::string_view name) {
  for (const TimeSystemInfo& t : kTimeSystems) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

// Reads exactly n decimal digits at *pos.
bool Digits(std::string_view s, std::size_t* pos, std::size_t n, int* out) {
  if (*pos + n > s.size()) return false;
  int v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const char c = s[*pos + i];
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *pos += n;
  *out = v;
  return true;
}

bool Expect(std::string_view s, std::size_t* pos, char c) {
  if (*pos >= s.size() || s[*pos] != c) return false;
  ++*pos;
  return true;
}

// Calendar fields of an epoch, before any time-scale offset.
struct EpochFields {
  std::int64_t day58 = 0;
  int hour = 0, minute = 0, second = 0;
  std::int64_t frac_ns = 0;
};

std::optional<EpochFields> ParseEpochFields(std::string_view s) {
  EpochFields f;
  std::size_t pos = 0;
  int y = 0;
  if (!Digits(s, &pos, 4, &y) || !Expect(s, &pos, '-')) return std::nullopt;
  if (y < kMinEpochYear || y > kMaxEpochYear) return std::nullopt;
  int a = 0;
  if (!Digits(s, &pos, 2, &a)) return std::nullopt;
  if (pos < s.size() && s[pos] == '-') {  // YYYY-MM-DD
    ++pos;
    int d = 0;
    if (!Digits(s, &pos, 2, &d)) return std::nullopt;
    const year_month_day date{year{y}, std::chrono::month{static_cast<unsigned>(a)},
                              std::chrono::day{static_cast<unsigned>(d)}};
    if (!date.ok()) return std::nullopt;  // month 1..12, day 1..the month's last
    f.day58 = Days58(date);
  } else {  // YYYY-DDD
    int third = 0;
    if (!Digits(s, &pos, 1, &third)) return std::nullopt;
    const int doy = a * 10 + third;
    if (doy < 1 || doy > (year{y}.is_leap() ? 366 : 365)) return std::nullopt;
    f.day58 = Days58(y, 1, 1) + doy - 1;
  }
  if (!Expect(s, &pos, 'T') || !Digits(s, &pos, 2, &f.hour) || !Expect(s, &pos, ':') ||
      !Digits(s, &pos, 2, &f.minute) || !Expect(s, &pos, ':') || !Digits(s, &pos, 2, &f.second)) {
    return std::nullopt;
  }
  if (pos < s.size() && s[pos] == '.') {
    ++pos;
    std::size_t n = 0;
    std::int64_t scale = 100'000'000;
    bool round_up = false;
    for (; pos < s.size() && s[pos] >= '0' && s[pos] <= '9'; ++pos, ++n) {
      const int d = s[pos] - '0';
      if (n < 9) {
        f.frac_ns += d * scale;
        scale /= 10;
      } else if (n == 9) {
        round_up = d >= 5;
      }
    }
    if (n == 0) return std::nullopt;
    if (round_up) ++f.frac_ns;  // may reach 1 s: carried by the caller's sum
  }
  if (pos < s.size() && s[pos] == 'Z') ++pos;
  if (pos != s.size()) return std::nullopt;
  if (f.hour > 23 || f.minute > 59 || f.second > 60) return std::nullopt;
  return f;
}

// TAI - UTC on a UTC date, or nullopt before 1972.
std::optional<int> TaiMinusUtc(std::int64_t day58) {
  if (day58 < kLeapSeconds.front().day58) return std::nullopt;
  const auto it = std::upper_bound(kLeapSeconds.begin(), kLeapSeconds.end(), day58,
                                   [](std::int64_t d, const LeapEntry& e) { return d < e.day58; });
  return std::prev(it)->tai_minus_utc_s;
}

bool IsLeapSecondDay(std::int64_t day58) {
  const auto today = TaiMinusUtc(day58);
  const auto tomorrow = TaiMinusUtc(day58 + 1);
  return today && tomorrow && *tomorrow > *today;
}

}  // namespace

TimeSystemSupport SupportOf(std::string_view time_system) {
  const TimeSystemInfo* ts = FindTimeSystem(time_system);
  if (ts == nullptr) return TimeSystemSupport::kUnknown;
  return ts->scale ? TimeSystemSupport::kConverted : TimeSystemSupport::kUnsupported;
}

bool IsWellFormedEpoch(std::string_view epoch) { return ParseEpochFields(epoch).has_value(); }

std::optional<std::int64_t> EpochToTaiNs(std::string_view epoch, std::string_view time_system,
                                         std::string_view* reason) {
  const std::optional<EpochFields> f = ParseEpochFields(epoch);
  if (!f) {
    *reason = "malformed";
    return std::nullopt;
  }
  const TimeSystemInfo* ts = FindTimeSystem(time_system);
  if (ts == nullptr || !ts->scale) {
    *reason = "unsupported_time_system";
    return std::nullopt;
  }
  if (f->second == 60 && !(*ts->scale == Scale::kUtc && IsLeapSecondDay(f->day58))) {
    *reason = "malformed";  // second 60 exists only at the end of a UTC leap-second day
    return std::nullopt;
  }
  const std::int64_t s = f->day58 * kSPerDay + f->hour * 3600 + f->minute * 60 + f->second;
  std::int64_t ns = s * kNsPerS + f->frac_ns;
  switch (*ts->scale) {
    case Scale::kTai:
      break;
    case Scale::kUtc:
    case Scale::kUt1: {  // UT1 taken as UTC: |UT1 - UTC| < 0.9 s (see the header)
      const auto dat = TaiMinusUtc(f->day58);
      if (!dat) {
        *reason = "utc_before_1972";
        return std::nullopt;
      }
      ns += *dat * kNsPerS;
      break;
    }
    case Scale::kGps:
      ns += 19 * kNsPerS;
      break;  // TAI - GPS = 19 s exactly
    case Scale::kBdt:
      ns += 33 * kNsPerS;
      break;  // TAI - BDT = 33 s exactly
    case Scale::kTt:
      ns -= 32'184'000'000;
      break;  // TT - TAI = 32.184 s exactly
  }
  return ns;
}

std::optional<std::string> TaiNsToEpoch(std::int64_t tai_ns, std::string_view time_system,
                                        std::string_view* reason) {
  const TimeSystemInfo* ts = FindTimeSystem(time_system);
  if (ts == nullptr || !ts->scale) {
    *reason = "unsupported_time_system";
    return std::nullopt;
  }
  // Nanoseconds of the scale's own calendar count since 1958-01-01 (each day 86400 s), and
  // whether the instant is a UTC leap second (shown as second 60 of the day before).
  std::int64_t ns = tai_ns;
  bool leap_second = false;
  switch (*ts->scale) {
    case Scale::kTai:
      break;
    case Scale::kUtc:
    case Scale::kUt1: {  // UT1 written as UTC, the inverse of what EpochToTaiNs does
      // The entry in force: the last whose first instant (its UTC midnight, in TAI) is <= tai_ns.
      const auto after = std::upper_bound(
          kLeapSeconds.begin(), kLeapSeconds.end(), tai_ns, [](std::int64_t t, const LeapEntry& e) {
            return t < (e.day58 * kSPerDay + e.tai_minus_utc_s) * kNsPerS;
          });
      if (after == kLeapSeconds.begin()) {
        *reason = "utc_before_1972";
        return std::nullopt;
      }
      const LeapEntry& in_force = *std::prev(after);
      ns -= in_force.tai_minus_utc_s * kNsPerS;
      // The last second before the next entry is the inserted one: counted with the old
      // offset it lands on the next day's first second, which is really 23:59:60 of this day.
      if (after != kLeapSeconds.end() && ns >= after->day58 * kNsPerDay) {
        leap_second = true;
        ns -= kNsPerS;
      }
      break;
    }
    case Scale::kGps:
      ns -= 19 * kNsPerS;
      break;
    case Scale::kBdt:
      ns -= 33 * kNsPerS;
      break;
    case Scale::kTt:
      ns += 32'184'000'000;
      break;
  }
  // Epochs before 1958 are negative: the day is the floor, the time of day in [0, 1 day).
  const days day58 = std::chrono::floor<days>(std::chrono::nanoseconds{ns});
  const std::int64_t of_day_ns = ns - day58.count() * kNsPerDay;
  const year_month_day date{kDay0 + day58};
  const int y = static_cast<int>(date.year());
  if (y < kMinEpochYear || y > kMaxEpochYear) {
    *reason = "malformed";  // EpochToTaiNs would not read it back
    return std::nullopt;
  }
  const std::int64_t s = of_day_ns / kNsPerS;  // 23:59:59 within a leap second, shown as :60
  char buf[48];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02uT%02lld:%02lld:%02lld.%09lld", y,
                static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()),
                static_cast<long long>(s / 3600), static_cast<long long>(s / 60 % 60),
                static_cast<long long>(s % 60 + (leap_second ? 1 : 0)),
                static_cast<long long>(of_day_ns % kNsPerS));
  return std::string(buf);
}

}  // namespace goniobias::io
