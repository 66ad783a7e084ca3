#include "io/tdm_reader.h"

#include <tinyxml2.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace goniobias::io {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kSPerDay = 86'400;

// ---- text helpers ----------------------------------------------------------------------------

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

std::string_view StripBom(std::string_view s) {
  if (s.substr(0, 3) == "\xEF\xBB\xBF") s.remove_prefix(3);
  return s;
}

bool IsKeyword(std::string_view s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  });
}

// A number in the file: finite or not (the estimator refuses non-finite angles per sample).
std::optional<double> ParseNumber(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return std::nullopt;
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

// Drops a trailing unit token "[deg]" (KVN allows units in brackets). Returns false when the
// unit is given and is not degrees.
bool StripDegUnit(std::string_view* value) {
  std::string_view v = Trim(*value);
  if (v.empty() || v.back() != ']') return true;
  const std::size_t open = v.rfind('[');
  if (open == std::string_view::npos) return false;
  std::string unit(Trim(v.substr(open + 1, v.size() - open - 2)));
  for (char& c : unit) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (unit != "deg") return false;
  *value = Trim(v.substr(0, open));
  return true;
}

// ---- time ------------------------------------------------------------------------------------

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's days_from_civil).
constexpr std::int64_t DaysFromCivil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

constexpr std::int64_t kDays1958 = DaysFromCivil(1958, 1, 1);
constexpr std::int64_t Days58(int y, unsigned m, unsigned d) {
  return DaysFromCivil(y, m, d) - kDays1958;
}

bool IsLeapYear(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

unsigned DaysInMonth(int y, unsigned m) {
  static constexpr std::array<unsigned, 12> kDays = {31, 28, 31, 30, 31, 30,
                                                     31, 31, 30, 31, 30, 31};
  return m == 2 && IsLeapYear(y) ? 29 : kDays[m - 1];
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
  std::optional<Scale> scale;  // nullopt: a standard value this reader does not convert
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

// The earliest and latest years accepted: TAI ns since 1958 in int64 covers +-292 years.
constexpr int kMinYear = 1900;
constexpr int kMaxYear = 2199;

std::optional<EpochFields> ParseEpochFields(std::string_view s) {
  EpochFields f;
  std::size_t pos = 0;
  int year = 0;
  if (!Digits(s, &pos, 4, &year) || !Expect(s, &pos, '-')) return std::nullopt;
  if (year < kMinYear || year > kMaxYear) return std::nullopt;
  int a = 0;
  if (!Digits(s, &pos, 2, &a)) return std::nullopt;
  if (pos < s.size() && s[pos] == '-') {  // YYYY-MM-DD
    ++pos;
    int day = 0;
    if (!Digits(s, &pos, 2, &day)) return std::nullopt;
    if (a < 1 || a > 12 || day < 1 || static_cast<unsigned>(day) > DaysInMonth(year, a))
      return std::nullopt;
    f.day58 = Days58(year, static_cast<unsigned>(a), static_cast<unsigned>(day));
  } else {  // YYYY-DDD
    int third = 0;
    if (!Digits(s, &pos, 1, &third)) return std::nullopt;
    const int doy = a * 10 + third;
    if (doy < 1 || doy > (IsLeapYear(year) ? 366 : 365)) return std::nullopt;
    f.day58 = Days58(year, 1, 1) + doy - 1;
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

// The proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's civil_from_days).
struct CivilDate {
  std::int64_t year;
  unsigned month, day;
};
constexpr CivilDate CivilFromDays(std::int64_t z) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  return {static_cast<std::int64_t>(yoe) + era * 400 + (m <= 2 ? 1 : 0), m, d};
}

// Floor division and its remainder in [0, d): epochs before 1958 are negative.
constexpr std::int64_t FloorDiv(std::int64_t a, std::int64_t d) {
  return a / d - ((a % d != 0 && (a < 0) != (d < 0)) ? 1 : 0);
}

}  // namespace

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
      if (after != kLeapSeconds.end() && ns >= after->day58 * kSPerDay * kNsPerS) {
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
  const std::int64_t day58 = FloorDiv(ns, kSPerDay * kNsPerS);
  const std::int64_t of_day_ns = ns - day58 * kSPerDay * kNsPerS;
  const CivilDate date = CivilFromDays(day58 + kDays1958);
  if (date.year < kMinYear || date.year > kMaxYear) {
    *reason = "malformed";  // EpochToTaiNs would not read it back
    return std::nullopt;
  }
  const std::int64_t s = of_day_ns / kNsPerS;  // 23:59:59 within a leap second, shown as :60
  char buf[48];
  std::snprintf(buf, sizeof buf, "%04lld-%02u-%02uT%02lld:%02lld:%02lld.%09lld",
                static_cast<long long>(date.year), date.month, date.day,
                static_cast<long long>(s / 3600), static_cast<long long>(s / 60 % 60),
                static_cast<long long>(s % 60 + (leap_second ? 1 : 0)),
                static_cast<long long>(of_day_ns % kNsPerS));
  return std::string(buf);
}

namespace {

// ---- the format-independent part: segments, pairing, channels --------------------------------

constexpr std::array<std::string_view, 4> kAngleTypes = {"AZEL", "RADEC", "XEYN", "XSYE"};

// Where a piece of text sits in the file.
struct Pos {
  std::size_t line = 0;
  std::size_t col = 0;
};

class TdmBuilder {
 public:
  TdmBuilder(RecordedData* data, ReadError* error) : data_(data), error_(error) {}

  void BeginSegment(Pos at) {
    seg_ = Segment{};
    seg_.meta_at = at;
  }

  bool Meta(std::string_view key, std::string_view value, Pos key_at, Pos value_at) {
    if (key == "COMMENT") return true;
    if (key == "ANGLE_1" || key == "ANGLE_2" || key == "EPOCH") {
      return Fail(key_at, "data keyword " + std::string(key) +
                              " among the metadata (META_STOP / DATA_START missing?)");
    }
    for (const auto& [k, line] : seg_.seen) {
      if (k == key) {
        return Fail(key_at, "metadata keyword " + std::string(key) +
                                " given twice in one segment (first at line " +
                                std::to_string(line) + ")");
      }
    }
    seg_.seen.emplace_back(std::string(key), key_at.line);
    if ((key == "PARTICIPANT_1" || key == "PARTICIPANT_2") &&
        value.find('/') != std::string_view::npos) {
      // "/" joins the pair into channel_id: inside a name it would let two pairs collide.
      return Fail(value_at, std::string(key) + " '" + std::string(value) +
                                "' contains '/', which separates the pair in channel_id");
    }
    if (key == "PARTICIPANT_1") {
      seg_.participant_1 = value;
    } else if (key == "PARTICIPANT_2") {
      seg_.participant_2 = value;
    } else if (key == "TIME_SYSTEM") {
      const TimeSystemInfo* ts = FindTimeSystem(value);
      if (ts == nullptr) return Fail(value_at, "unknown TIME_SYSTEM '" + std::string(value) + "'");
      seg_.time_system = value;
      if (!ts->scale) seg_.refuse_all = "unsupported_time_system";
    } else if (key == "ANGLE_TYPE") {
      if (std::find(kAngleTypes.begin(), kAngleTypes.end(), value) == kAngleTypes.end()) {
        return Fail(value_at, "unknown ANGLE_TYPE '" + std::string(value) +
                                  "' (expected AZEL, RADEC, XEYN or XSYE)");
      }
      seg_.angle_type = value;
    } else if (key == "REFERENCE_FRAME") {
      seg_.reference_frame = value;
    } else if (key == "CORRECTION_ANGLE_1" || key == "CORRECTION_ANGLE_2") {
      std::string_view v = value;
      const std::optional<double> deg = StripDegUnit(&v) ? ParseNumber(v) : std::nullopt;
      if (!deg || !std::isfinite(*deg)) {
        return Fail(value_at, std::string(key) + " is not a finite number of degrees: '" +
                                  std::string(value) + "'");
      }
      (key.back() == '1' ? seg_.correction_1_deg : seg_.correction_2_deg) = *deg;
      seg_.has_correction = true;
    } else if (key == "CORRECTIONS_APPLIED") {
      if (value != "YES" && value != "NO") {
        return Fail(value_at,
                    "CORRECTIONS_APPLIED must be YES or NO, not '" + std::string(value) + "'");
      }
      seg_.corrections_applied = value;
    }
    return true;  // other metadata (MODE, PATH, TRACK_ID, ...) does not change the angles
  }

  bool EndMeta(Pos at) {
    if (seg_.participant_1.empty()) {
      return Fail(at, "segment (META_START at line " + std::to_string(seg_.meta_at.line) +
                          ") has no PARTICIPANT_1");
    }
    if (seg_.has_correction && seg_.corrections_applied.empty()) {
      return Fail(at, "segment (META_START at line " + std::to_string(seg_.meta_at.line) +
                          ") gives CORRECTION_ANGLE_n but not CORRECTIONS_APPLIED");
    }
    if (seg_.refuse_all.empty() && seg_.time_system.empty()) seg_.refuse_all = "no_time_system";
    if (seg_.refuse_all.empty() && seg_.angle_type.empty()) seg_.refuse_all = "no_angle_type";
    seg_.add_corrections = seg_.corrections_applied == "NO";
    if (seg_.time_system == "UT1" || seg_.time_system == "TDB") {
      data_->notes.push_back("line " + std::to_string(seg_.meta_at.line) + ": TIME_SYSTEM " +
                             seg_.time_system +
                             (seg_.time_system == "UT1" ? " taken as UTC (|UT1 - UTC| < 0.9 s)"
                                                        : " taken as TT (|TDB - TT| < 1.7 ms)"));
    }
    return true;
  }

  // One observable of one epoch. key: the data keyword; epoch and value: its two fields.
  bool Observation(std::string_view key, std::string_view epoch, std::string_view value,
                   Pos line_at, Pos epoch_at, Pos value_at) {
    if (key != "ANGLE_1" && key != "ANGLE_2") {
      ++data_->skipped_observables[std::string(key)];
      return true;
    }
    const int which = key == "ANGLE_1" ? 1 : 2;
    std::string_view v = value;
    const std::optional<double> deg = StripDegUnit(&v) ? ParseNumber(v) : std::nullopt;
    if (!deg)
      return Fail(value_at,
                  std::string(key) + " value is not a number: '" + std::string(value) + "'");
    if (!seg_.started) {
      if (!StartAngles(line_at)) return false;
    }
    std::string_view reason;
    std::optional<std::int64_t> t_ns;
    if (seg_.refuse_all.empty()) {
      t_ns = EpochToTaiNs(epoch, seg_.time_system, &reason);
    } else {
      reason = ParseEpochFields(epoch) ? std::string_view(seg_.refuse_all) : "malformed";
    }
    if (reason == "malformed") {
      return Fail(epoch_at, "malformed epoch '" + std::string(epoch) +
                                "' (expected YYYY-MM-DDThh:mm:ss[.f] or YYYY-DDDThh:mm:ss[.f], "
                                "years " +
                                std::to_string(kMinYear) + ".." + std::to_string(kMaxYear) + ")");
    }
    if (!t_ns) {
      Refuse(std::string(reason), line_at.line);
      return true;
    }
    Pending& p = seg_.pending;
    if (p.active && p.t_ns == *t_ns && !p.angle_deg[which - 1]) {
      p.angle_deg[which - 1] = *deg;
      p.line_of[which - 1] = line_at.line;
      Emit();
      return true;
    }
    FlushPending();
    p = Pending{};
    p.active = true;
    p.t_ns = *t_ns;
    p.line = line_at.line;
    p.angle_deg[which - 1] = *deg;
    p.line_of[which - 1] = line_at.line;
    return true;
  }

  void EndSegment() { FlushPending(); }

  bool Fail(Pos at, std::string message) {
    *error_ = {at.line, at.col, std::move(message)};
    return false;
  }

 private:
  struct Pending {
    bool active = false;
    std::int64_t t_ns = 0;
    std::size_t line = 0;  // the first of its lines
    std::array<std::optional<double>, 2> angle_deg;
    std::array<std::size_t, 2> line_of = {0, 0};
  };

  struct Segment {
    Pos meta_at;
    std::vector<std::pair<std::string, std::size_t>> seen;  // metadata keyword, line
    std::string participant_1, participant_2, time_system, angle_type, reference_frame;
    std::string corrections_applied;
    bool has_correction = false;
    double correction_1_deg = 0.0, correction_2_deg = 0.0;
    bool add_corrections = false;
    std::string refuse_all;  // a reason refusing every angle of the segment, or empty
    bool started = false;    // its first angle line has been seen
    std::string channel_id;
    Pending pending;
    std::optional<std::int64_t> last_t_ns;
  };

  // The first angle line of a segment: names the channel and checks it agrees with the channel's
  // earlier segments.
  bool StartAngles(Pos at) {
    if (seg_.participant_2.empty()) {
      return Fail(at, "angle data in a segment without PARTICIPANT_2 (META_START at line " +
                          std::to_string(seg_.meta_at.line) + ")");
    }
    seg_.started = true;
    seg_.channel_id = seg_.participant_1 + "/" + seg_.participant_2;
    ChannelSource& src = data_->sources[seg_.channel_id];
    ++src.segments;
    if (!seg_.refuse_all.empty()) return true;
    const std::string frame = seg_.angle_type == "RADEC" ? seg_.reference_frame : std::string();
    if (src.angle_type.empty()) {
      src.angle_type = seg_.angle_type;
      src.reference_frame = frame;
    } else if (src.angle_type != seg_.angle_type || src.reference_frame != frame) {
      seg_.refuse_all = "angle_frame_differs";
    }
    return true;
  }

  void Refuse(std::string reason, std::size_t line) {
    data_->refused.push_back({seg_.channel_id, std::move(reason), line});
  }

  void FlushPending() {
    Pending& p = seg_.pending;
    if (!p.active) return;
    p.active = false;
    if (!p.angle_deg[0]) Refuse("missing_angle_1", p.line_of[1]);
    if (!p.angle_deg[1]) Refuse("missing_angle_2", p.line_of[0]);
  }

  void Emit() {
    Pending& p = seg_.pending;
    p.active = false;
    double a1 = *p.angle_deg[0];
    double a2 = *p.angle_deg[1];
    // Non-finite values pass on, for the estimator to refuse as it does for CSV.
    if (std::isfinite(a1) && !(a1 >= -180.0 && a1 < 360.0))
      return Refuse("angle_1_out_of_range", p.line_of[0]);
    if (std::isfinite(a2) && !(a2 >= -90.0 && a2 <= 90.0))
      return Refuse("angle_2_out_of_range", p.line_of[1]);
    if (seg_.last_t_ns && p.t_ns < *seg_.last_t_ns) return Refuse("epoch_out_of_order", p.line);
    seg_.last_t_ns = p.t_ns;
    if (seg_.add_corrections) {
      a1 += seg_.correction_1_deg;
      a2 += seg_.correction_2_deg;
    }
    RecordedRow row;
    row.channel_id = seg_.channel_id;
    row.line = p.line;
    row.sample.t_ns = p.t_ns;
    row.sample.beta_rad = a2 * core::kDegToRad;
    row.sample.alpha_rad = a1 * core::kDegToRad;
    data_->rows.push_back(std::move(row));
    CorrectionSet set;
    set.angle_1_deg = seg_.correction_1_deg;
    set.angle_2_deg = seg_.correction_2_deg;
    set.added_by_reader = seg_.add_corrections && seg_.has_correction;
    std::vector<CorrectionSet>& sets = data_->sources[seg_.channel_id].corrections;
    auto it = std::find_if(sets.begin(), sets.end(), [&](const CorrectionSet& c) {
      return c.angle_1_deg == set.angle_1_deg && c.angle_2_deg == set.angle_2_deg &&
             c.added_by_reader == set.added_by_reader;
    });
    if (it == sets.end()) it = sets.insert(sets.end(), set);
    ++it->n_samples;
  }

  RecordedData* data_;
  ReadError* error_;
  Segment seg_;
};

bool CheckVersion(std::string_view v) { return v == "1.0" || v == "2.0"; }

// ---- KVN -------------------------------------------------------------------------------------

bool ReadKvn(std::string_view text, RecordedData* data, ReadError* error) {
  TdmBuilder b(data, error);
  enum class State { kStart, kHeader, kMeta, kBetweenMetaAndData, kData, kAfterData };
  State state = State::kStart;
  std::size_t line_no = 0;
  std::size_t segment_line = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (line_no == 1) raw = StripBom(raw);
    const std::string_view line = Trim(raw);
    if (line.empty()) continue;
    auto col_of = [&](std::string_view part) {
      return static_cast<std::size_t>(part.data() - raw.data()) + 1;
    };
    const Pos line_at{line_no, col_of(line)};
    auto fail = [&](Pos at, std::string message) { return b.Fail(at, std::move(message)); };
    std::size_t word_end = 0;
    while (word_end < line.size() && !IsSpace(line[word_end]) && line[word_end] != '=') ++word_end;
    const std::string_view first = line.substr(0, word_end);
    if (first == "COMMENT") continue;
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
      if (line != first)
        return fail(line_at, "expected KEYWORD = value, found '" + std::string(line) + "'");
      if (state == State::kStart) {
        return fail(line_at,
                    "a TDM starts with CCSDS_TDM_VERS, found '" + std::string(first) + "'");
      }
      if (first == "META_START" && (state == State::kHeader || state == State::kAfterData)) {
        state = State::kMeta;
        segment_line = line_no;
        b.BeginSegment(line_at);
      } else if (first == "META_STOP" && state == State::kMeta) {
        if (!b.EndMeta(line_at)) return false;
        state = State::kBetweenMetaAndData;
      } else if (first == "DATA_START" && state == State::kBetweenMetaAndData) {
        state = State::kData;
      } else if (first == "DATA_STOP" && state == State::kData) {
        b.EndSegment();
        state = State::kAfterData;
      } else {
        static constexpr std::array<const char*, 6> kExpected = {
            "CCSDS_TDM_VERS", "META_START", "META_STOP", "DATA_START", "DATA_STOP", "META_START"};
        return fail(line_at, "unexpected '" + std::string(first) + "' (expected " +
                                 kExpected[static_cast<int>(state)] + ")");
      }
      continue;
    }
    const std::string_view key = Trim(line.substr(0, eq));
    const std::string_view value = Trim(line.substr(eq + 1));
    if (!IsKeyword(key)) return fail(line_at, "malformed keyword '" + std::string(key) + "'");
    const Pos value_at{line_no, value.empty() ? col_of(line) + eq + 1 : col_of(value)};
    switch (state) {
      case State::kStart:
        if (key != "CCSDS_TDM_VERS") {
          return fail(line_at,
                      "a TDM starts with CCSDS_TDM_VERS, found '" + std::string(key) + "'");
        }
        if (!CheckVersion(value)) {
          return fail(value_at,
                      "unsupported CCSDS_TDM_VERS '" + std::string(value) + "' (1.0 or 2.0)");
        }
        state = State::kHeader;
        break;
      case State::kHeader:
        // CREATION_DATE, ORIGINATOR, MESSAGE_ID (2.0): the whole header; not needed here.
        if (key != "CREATION_DATE" && key != "ORIGINATOR" && key != "MESSAGE_ID") {
          return fail(line_at,
                      "unexpected '" + std::string(key) + "' in the header (META_START missing?)");
        }
        break;
      case State::kMeta:
        if (value.empty())
          return fail(value_at, "metadata keyword " + std::string(key) + " has no value");
        if (!b.Meta(key, value, line_at, value_at)) return false;
        break;
      case State::kData: {
        // KEYWORD = EPOCH VALUE [unit]
        std::size_t split = 0;
        while (split < value.size() && !IsSpace(value[split])) ++split;
        const std::string_view epoch = value.substr(0, split);
        const std::string_view rest = Trim(value.substr(split));
        if (epoch.empty() || rest.empty()) {
          return fail(value_at, "data line must be KEYWORD = EPOCH VALUE");
        }
        if (key == "ANGLE_1" || key == "ANGLE_2") {
          const bool unit = rest.back() == ']';
          if (!unit && std::any_of(rest.begin(), rest.end(), IsSpace)) {
            return fail(Pos{line_no, col_of(rest)},
                        "one observable per line: extra field after '" +
                            std::string(rest.substr(0, rest.find_first_of(" \t"))) + "'");
          }
        }
        if (!b.Observation(key, epoch, rest, line_at, Pos{line_no, col_of(epoch)},
                           Pos{line_no, col_of(rest)})) {
          return false;
        }
        break;
      }
      default:
        return fail(line_at, "'" + std::string(key) + "' outside a META or DATA block");
    }
  }
  switch (state) {
    case State::kAfterData:
      return true;
    case State::kStart:
      return b.Fail({line_no, 0}, "empty file: no CCSDS_TDM_VERS");
    case State::kHeader:
      return b.Fail({line_no, 0}, "no segment (META_START) in the message");
    default:
      return b.Fail({line_no, 0}, "file ends inside the segment opened at line " +
                                      std::to_string(segment_line) + " (DATA_STOP missing)");
  }
}

// ---- XML -------------------------------------------------------------------------------------

std::string_view LocalName(const char* name) {
  std::string_view n(name);
  const std::size_t colon = n.find(':');
  return colon == std::string_view::npos ? n : n.substr(colon + 1);
}

std::string_view Text(const tinyxml2::XMLElement* e) {
  const char* t = e->GetText();
  return t == nullptr ? std::string_view() : Trim(t);
}

class XmlReader {
 public:
  XmlReader(std::string_view text, RecordedData* data, ReadError* error)
      : text_(text), b_(data, error) {
    std::size_t p = 0;
    line_start_.push_back(0);
    while ((p = text.find('\n', p)) != std::string_view::npos) line_start_.push_back(++p);
  }

  bool Read() {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(text_.data(), text_.size()) != tinyxml2::XML_SUCCESS) {
      return b_.Fail({static_cast<std::size_t>(std::max(doc.ErrorLineNum(), 0)), 0},
                     std::string("XML: ") + doc.ErrorStr());
    }
    const tinyxml2::XMLElement* root = doc.RootElement();
    if (root == nullptr || LocalName(root->Name()) != "tdm") {
      return b_.Fail(root ? At(root) : Pos{1, 0}, "XML root element is not <tdm>");
    }
    const char* version = root->Attribute("version");
    if (version == nullptr || !CheckVersion(version)) {
      return b_.Fail(At(root), std::string("unsupported <tdm version=\"") +
                                   (version ? version : "") + "\"> (1.0 or 2.0)");
    }
    const tinyxml2::XMLElement* body = nullptr;
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string_view n = LocalName(e->Name());
      if (n == "body" && body == nullptr)
        body = e;
      else if (n != "header" && n != "COMMENT")
        return Unexpected(e, "<tdm>");
    }
    if (body == nullptr) return b_.Fail(At(root), "<tdm> has no <body>");
    bool any = false;
    for (auto* seg = body->FirstChildElement(); seg; seg = seg->NextSiblingElement()) {
      if (LocalName(seg->Name()) == "COMMENT") continue;
      if (LocalName(seg->Name()) != "segment") return Unexpected(seg, "<body>");
      if (!Segment(seg)) return false;
      any = true;
    }
    if (!any) return b_.Fail(At(body), "<body> has no <segment>");
    return true;
  }

 private:
  // The element's line from the parser; its column found in that line when the tag is there.
  Pos At(const tinyxml2::XMLElement* e) const {
    const auto line = static_cast<std::size_t>(std::max(e->GetLineNum(), 1));
    std::size_t col = 0;
    if (line <= line_start_.size()) {
      const std::size_t start = line_start_[line - 1];
      const std::size_t end = line < line_start_.size() ? line_start_[line] : text_.size();
      const std::size_t found = text_.substr(start, end - start).find(std::string("<") + e->Name());
      if (found != std::string_view::npos) col = found + 1;
    }
    return {line, col};
  }

  bool Unexpected(const tinyxml2::XMLElement* e, const char* parent) {
    return b_.Fail(At(e), "unexpected <" + std::string(e->Name()) + "> in " + parent);
  }

  bool Segment(const tinyxml2::XMLElement* seg) {
    const tinyxml2::XMLElement* meta = nullptr;
    const tinyxml2::XMLElement* data = nullptr;
    for (auto* e = seg->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string_view n = LocalName(e->Name());
      if (n == "metadata" && meta == nullptr && data == nullptr)
        meta = e;
      else if (n == "data" && meta != nullptr && data == nullptr)
        data = e;
      else if (n != "COMMENT")
        return Unexpected(e, "<segment> (expected <metadata> then <data>)");
    }
    if (meta == nullptr) return b_.Fail(At(seg), "<segment> has no <metadata>");
    if (data == nullptr) return b_.Fail(At(seg), "<segment> has no <data>");
    b_.BeginSegment(At(meta));
    for (auto* e = meta->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string_view key = LocalName(e->Name());
      const std::string_view value = Text(e);
      if (key == "COMMENT") continue;
      if (value.empty()) return b_.Fail(At(e), "metadata <" + std::string(key) + "> has no value");
      if (!b_.Meta(key, value, At(e), At(e))) return false;
    }
    if (!b_.EndMeta(At(meta))) return false;
    for (auto* obs = data->FirstChildElement(); obs; obs = obs->NextSiblingElement()) {
      const std::string_view n = LocalName(obs->Name());
      if (n == "COMMENT") continue;
      if (n != "observation") return Unexpected(obs, "<data>");
      const tinyxml2::XMLElement* epoch = nullptr;
      std::vector<const tinyxml2::XMLElement*> values;
      for (auto* e = obs->FirstChildElement(); e; e = e->NextSiblingElement()) {
        if (LocalName(e->Name()) == "EPOCH" && epoch == nullptr)
          epoch = e;
        else
          values.push_back(e);
      }
      if (epoch == nullptr) return b_.Fail(At(obs), "<observation> has no <EPOCH>");
      if (values.empty()) return b_.Fail(At(obs), "<observation> has no observable");
      for (const tinyxml2::XMLElement* v : values) {
        const std::string_view key = LocalName(v->Name());
        if (key == "EPOCH") return b_.Fail(At(v), "<observation> has two <EPOCH>");
        if (!IsKeyword(key))
          return b_.Fail(At(v), "malformed observable <" + std::string(key) + ">");
        if (Text(v).empty()) return b_.Fail(At(v), "<" + std::string(key) + "> has no value");
        if (!b_.Observation(key, Text(epoch), Text(v), At(v), At(epoch), At(v))) return false;
      }
    }
    b_.EndSegment();
    return true;
  }

  std::string_view text_;
  std::vector<std::size_t> line_start_;
  TdmBuilder b_;
};

}  // namespace

bool LooksLikeTdm(std::string_view text) {
  text = StripBom(text);
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = Trim(text.substr(pos, end - pos));
    pos = end + 1;
    if (line.empty()) continue;
    if (line.front() == '<') return true;
    if (line.substr(0, 7) == "COMMENT" && (line.size() == 7 || IsSpace(line[7]))) continue;
    const std::string_view key = Trim(line.substr(0, line.find('=')));
    return key == "CCSDS_TDM_VERS";
  }
  return false;
}

bool ReadTdm(std::string_view text, RecordedData* data, ReadError* error) {
  data->format = "tdm";
  const std::string_view body = Trim(StripBom(text));
  if (!body.empty() && body.front() == '<') return XmlReader(text, data, error).Read();
  return ReadKvn(text, data, error);
}

bool ReadTdm(std::istream& in, RecordedData* data, ReadError* error) {
  std::ostringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  return ReadTdm(text, data, error);
}

}  // namespace goniobias::io
