#include "io/tdm_writer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <optional>
#include <set>
#include <utility>

#include "io/tdm_reader.h"

namespace goniobias::io {
namespace {

constexpr std::array<std::string_view, 4> kAngleTypes = {"AZEL", "RADEC", "XEYN", "XSYE"};

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::string Format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  const int n = std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  return n < 0 ? std::string() : std::string(buf, std::min<std::size_t>(n, sizeof buf - 1));
}

// Degrees with 12 decimals (1e-12 deg = 4e-9 arcsec): far below any sensor noise, and the
// angles read back within 2e-14 rad. Never called with a non-finite value.
std::string Deg(double deg) { return Format("%.12f", deg); }

// The values of TIME_SYSTEM given on one line of a KVN or XML TDM (XML may put several
// segments on one line).
std::vector<std::string> TimeSystemsOnLine(std::string_view line) {
  std::vector<std::string> found;
  const std::string_view t = Trim(line);
  if (t.substr(0, 7) == "COMMENT") return found;  // KVN comment: free text
  if (t.substr(0, 11) == "TIME_SYSTEM") {         // KVN: TIME_SYSTEM = value
    std::string_view rest = Trim(t.substr(11));
    if (!rest.empty() && rest.front() == '=') {
      found.emplace_back(Trim(rest.substr(1)));
      return found;
    }
  }
  // XML: <TIME_SYSTEM>value</TIME_SYSTEM>, possibly with a namespace prefix.
  std::size_t pos = 0;
  while ((pos = line.find("TIME_SYSTEM>", pos)) != std::string_view::npos) {
    const std::size_t open = line.rfind('<', pos);
    const std::size_t value_start = pos + 12;
    pos = value_start;
    if (open == std::string_view::npos || line.substr(open + 1, 1) == "/") continue;
    const std::string_view name = line.substr(open + 1, value_start - 1 - (open + 1));
    if (name != "TIME_SYSTEM" && (name.size() < 12 || name[name.size() - 12] != ':')) continue;
    const std::size_t value_end = line.find('<', value_start);
    found.emplace_back(Trim(line.substr(value_start, value_end - value_start)));
  }
  return found;
}

// PARTICIPANT_1 and PARTICIPANT_2 of a channel id; the reader refuses '/' inside a name.
std::pair<std::string, std::string> Participants(const std::string& id) {
  const std::size_t slash = id.find('/');
  if (slash != std::string::npos && slash > 0 && slash + 1 < id.size() &&
      id.find('/', slash + 1) == std::string::npos) {
    return {id.substr(0, slash), id.substr(slash + 1)};
  }
  std::string p1 = id;
  std::replace(p1.begin(), p1.end(), '/', '_');
  return {p1, std::string(kUnknownParticipant)};
}

std::string NowUtc() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

// ANGLE_1 within the reader's [-180, 360) deg: as given when it is, else in [0, 360).
double Angle1Deg(double alpha_rad) {
  const double deg = alpha_rad * core::kRadToDeg;
  if (deg >= -180.0 && deg < 360.0) return deg;
  const double wrapped = std::fmod(deg, 360.0);
  return wrapped < 0.0 ? wrapped + 360.0 : wrapped;
}

}  // namespace

std::map<std::string, std::string> TdmChannelTimeSystems(std::string_view tdm_text,
                                                         const RecordedData& data) {
  // (line, values on it), in line order.
  std::vector<std::pair<std::size_t, std::vector<std::string>>> marks;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < tdm_text.size()) {
    std::size_t end = tdm_text.find('\n', pos);
    if (end == std::string_view::npos) end = tdm_text.size();
    ++line_no;
    std::vector<std::string> on_line = TimeSystemsOnLine(tdm_text.substr(pos, end - pos));
    if (!on_line.empty()) marks.emplace_back(line_no, std::move(on_line));
    pos = end + 1;
  }
  std::map<std::string, std::string> result;
  std::set<std::string> unknown;  // channels whose time system cannot be told or is not one
  for (const RecordedRow& row : data.rows) {
    if (unknown.contains(row.channel_id)) continue;
    const auto after =
        std::upper_bound(marks.begin(), marks.end(), row.line,
                         [](std::size_t line, const auto& mark) { return line < mark.first; });
    std::optional<std::string> ts;
    if (after != marks.begin()) {
      const std::vector<std::string>& values = std::prev(after)->second;
      if (std::all_of(values.begin(), values.end(),
                      [&](const std::string& v) { return v == values.front(); })) {
        ts = values.front();
      }
    }
    auto [it, inserted] = result.try_emplace(row.channel_id, ts.value_or(""));
    if (!ts || it->second != *ts) {
      unknown.insert(row.channel_id);
      result.erase(it);
    }
  }
  return result;
}

bool WriteTdmKvn(const RecordedData& data, const std::vector<TdmOutChannel>& channels,
                 const std::map<std::string, std::string>& time_systems,
                 const TdmOutOptions& options, std::string* out, std::string* error) {
  const bool csv = data.format != "tdm";
  std::string_view reason;
  std::int64_t csv_t0_ns = 0;  // calendar ns since 1958 of t_s = 0 (no leap seconds: POSIX)
  if (csv) {
    if (std::find(kAngleTypes.begin(), kAngleTypes.end(), options.csv_angle_type) ==
        kAngleTypes.end()) {
      *error = "unknown ANGLE_TYPE '" + options.csv_angle_type + "' (AZEL, RADEC, XEYN or XSYE)";
      return false;
    }
    // Read as TAI: plain calendar arithmetic, days of 86400 s, as POSIX time counts.
    const auto t0 = EpochToTaiNs(options.csv_t0, "TAI", &reason);
    if (!t0) {
      *error = "t0 '" + options.csv_t0 + "' is not an epoch YYYY-MM-DDThh:mm:ss[.f]";
      return false;
    }
    csv_t0_ns = *t0;
  }

  std::string text;
  text += "CCSDS_TDM_VERS = 2.0\n";
  text += "COMMENT written by goniobias estimate: one segment per channel; S_beta = measured -\n";
  text += "COMMENT true elevation (ANGLE_2) bias; CORRECTION_ANGLE_2 = -S_beta corrects ANGLE_2\n";
  text += options.apply_correction
              ? "COMMENT where a segment has CORRECTIONS_APPLIED = YES its ANGLE_2 is corrected\n"
              : "COMMENT ANGLE_2 below is as estimated (CORRECTIONS_APPLIED = NO)\n";
  if (csv) {
    text += "COMMENT input CSV: epochs are " + options.csv_t0 +
            " UTC + t_s (POSIX seconds); per-row sigmas are not carried\n";
  }
  std::string body;
  std::size_t written = 0;
  for (const TdmOutChannel& ch : channels) {
    // The samples as written: finite values only (the estimator refuses the others anyway).
    struct Line {
      std::string epoch;
      double angle_1_deg, angle_2_deg;
    };
    std::vector<Line> lines;
    std::size_t n_out_of_range = 0;
    const auto ts_it = time_systems.find(ch.channel_id);
    const std::string time_system = csv                           ? "UTC"
                                    : ts_it != time_systems.end() ? ts_it->second
                                                                  : "TAI";
    const double s_beta_deg = ch.s_beta_rad * core::kRadToDeg;
    const bool correct = ch.has_estimate && std::isfinite(s_beta_deg);
    for (const core::Sample& s : ch.samples) {
      if (!std::isfinite(s.alpha_rad) || !std::isfinite(s.beta_rad)) continue;
      std::optional<std::string> epoch;
      if (csv) {
        // --tdm-t0 near 2199 plus a t_s of a century: beyond int64, so beyond any epoch.
        std::int64_t t_ns = 0;
        if (__builtin_add_overflow(csv_t0_ns, s.t_ns, &t_ns)) {
          *error = "channel '" + ch.channel_id +
                   "': t_s = " + Format("%.9f", static_cast<double>(s.t_ns) * 1e-9) +
                   " after --tdm-t0 is beyond any epoch a TDM can carry";
          return false;
        }
        epoch = TaiNsToEpoch(t_ns, "TAI", &reason);  // the calendar: POSIX
        if (epoch && !EpochToTaiNs(*epoch, "UTC", &reason)) {
          *error = "channel '" + ch.channel_id +
                   "': t_s = " + Format("%.9f", static_cast<double>(s.t_ns) * 1e-9) + " is " +
                   *epoch +
                   " UTC, before 1972 (no leap-second table): give the UTC instant of t_s = 0";
          return false;
        }
      } else {
        epoch = TaiNsToEpoch(s.t_ns, time_system, &reason);
      }
      if (!epoch) {
        *error =
            "channel '" + ch.channel_id + "': epoch out of range (" + std::string(reason) + ")";
        return false;
      }
      double a2 = s.beta_rad * core::kRadToDeg;
      if (options.apply_correction && correct) a2 -= s_beta_deg;
      if (!(a2 >= -90.0 && a2 <= 90.0)) {  // a corrected elevation beyond the pole
        ++n_out_of_range;
        continue;
      }
      lines.push_back({*epoch, Angle1Deg(s.alpha_rad), a2});
    }
    if (lines.empty()) {
      text += "COMMENT channel " + ch.channel_id + ": no usable sample, not written (status " +
              ch.status + (ch.reason.empty() ? "" : ": " + ch.reason) + ")\n";
      continue;
    }
    ++written;
    const auto [p1, p2] = Participants(ch.channel_id);
    body += "\nMETA_START\n";
    body += Format("COMMENT goniobias estimate: status = %s, method = %s, n_samples = %d\n",
                   ch.status.c_str(), ch.method.c_str(), ch.n_samples);
    if (correct) {
      std::string line = Format("COMMENT S_beta = %.6f arcsec", ch.s_beta_rad * core::kRadToArcsec);
      if (std::isfinite(ch.sigma_s_beta_rad)) {
        line += Format(", sigma = %.6f arcsec", ch.sigma_s_beta_rad * core::kRadToArcsec);
      }
      body += line + "\n";
      if (!ch.reason.empty()) body += "COMMENT flagged: " + ch.reason + "\n";
    } else {
      body += "COMMENT no estimate (" + ch.status + (ch.reason.empty() ? "" : ": " + ch.reason) +
              "): no CORRECTION_ANGLE_2\n";
    }
    body += Format("COMMENT samples written: %zu; refused and not written: %zu\n", lines.size(),
                   ch.n_refused + n_out_of_range);
    if (n_out_of_range > 0) {
      body += Format("COMMENT %zu corrected ANGLE_2 beyond +-90 deg left out\n", n_out_of_range);
    }
    std::string angle_type = options.csv_angle_type;
    std::string frame;
    if (csv) {
      if (p2 == kUnknownParticipant) {
        body += "COMMENT CSV channel_id '" + ch.channel_id +
                "' names no pair: PARTICIPANT_2 = " + std::string(kUnknownParticipant) + "\n";
      }
    } else if (const auto src = data.sources.find(ch.channel_id); src != data.sources.end()) {
      angle_type = src->second.angle_type;
      frame = src->second.reference_frame;
      for (const CorrectionSet& c : src->second.corrections) {
        if (c.angle_1_deg == 0.0 && c.angle_2_deg == 0.0) continue;
        body += "COMMENT input CORRECTION_ANGLE_1 = " + Deg(c.angle_1_deg) +
                ", CORRECTION_ANGLE_2 = " + Deg(c.angle_2_deg) +
                (c.added_by_reader ? " (CORRECTIONS_APPLIED = NO, added by goniobias)"
                                   : " (CORRECTIONS_APPLIED = YES)") +
                Format(": included in the angles of %zu samples\n", c.n_samples);
      }
      if (ts_it == time_systems.end()) {
        body += "COMMENT input time system mixed or not known: epochs written in TAI\n";
      }
    }
    body += "TIME_SYSTEM = " + time_system + "\n";
    body += "START_TIME = " + lines.front().epoch + "\n";
    body += "STOP_TIME = " + lines.back().epoch + "\n";
    body += "PARTICIPANT_1 = " + p1 + "\n";
    body += "PARTICIPANT_2 = " + p2 + "\n";
    body += "MODE = SEQUENTIAL\nPATH = 2,1\n";
    body += "ANGLE_TYPE = " + angle_type + "\n";
    if (!frame.empty()) body += "REFERENCE_FRAME = " + frame + "\n";
    if (correct) {
      body += "CORRECTION_ANGLE_2 = " + Deg(-s_beta_deg) + "\n";
      body +=
          options.apply_correction ? "CORRECTIONS_APPLIED = YES\n" : "CORRECTIONS_APPLIED = NO\n";
    }
    body += "META_STOP\nDATA_START\n";
    for (const Line& l : lines) {
      body += "ANGLE_1 = " + l.epoch + " " + Deg(l.angle_1_deg) + "\n";
      body += "ANGLE_2 = " + l.epoch + " " + Deg(l.angle_2_deg) + "\n";
    }
    body += "DATA_STOP\n";
  }
  if (written == 0) {
    *error = "no channel has a usable sample: nothing to write";
    return false;
  }
  text += "CREATION_DATE = " + (options.creation_date.empty() ? NowUtc() : options.creation_date) +
          "\n";
  text += "ORIGINATOR = " + options.originator + "\n";
  *out = text + body;
  return true;
}

}  // namespace goniobias::io
