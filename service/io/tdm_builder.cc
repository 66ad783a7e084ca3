// The format-independent part of the TDM reader (tdm_builder.h): segments, pairing of the angles
// of one epoch, channels and the reader's refusals.
#include "io/tdm_builder.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

#include "goniobias/core/types.h"
#include "io/tdm_time_scale.h"

namespace goniobias::io::internal {
namespace {

constexpr std::array<std::string_view, 4> kAngleTypes = {"AZEL", "RADEC", "XEYN", "XSYE"};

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

}  // namespace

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

bool CheckVersion(std::string_view v) { return v == "1.0" || v == "2.0"; }

void TdmBuilder::BeginSegment(Pos at) {
  seg_ = Segment{};
  seg_.meta_at = at;
}

bool TdmBuilder::Meta(std::string_view key, std::string_view value, Pos key_at, Pos value_at) {
  if (key == "COMMENT") return true;
  if (key == "ANGLE_1" || key == "ANGLE_2" || key == "EPOCH") {
    return Fail(key_at, "data keyword " + std::string(key) +
                            " among the metadata (META_STOP / DATA_START missing?)");
  }
  for (const auto& [k, line] : seg_.seen) {
    if (k == key) {
      return Fail(key_at, "metadata keyword " + std::string(key) +
                              " given twice in one segment (first at line " + std::to_string(line) +
                              ")");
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
    const TimeSystemSupport support = SupportOf(value);
    if (support == TimeSystemSupport::kUnknown) {
      return Fail(value_at, "unknown TIME_SYSTEM '" + std::string(value) + "'");
    }
    seg_.time_system = value;
    if (support == TimeSystemSupport::kUnsupported) seg_.refuse_all = "unsupported_time_system";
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

bool TdmBuilder::EndMeta(Pos at) {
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
bool TdmBuilder::Observation(std::string_view key, std::string_view epoch, std::string_view value,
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
    reason = IsWellFormedEpoch(epoch) ? std::string_view(seg_.refuse_all) : "malformed";
  }
  if (reason == "malformed") {
    return Fail(epoch_at, "malformed epoch '" + std::string(epoch) +
                              "' (expected YYYY-MM-DDThh:mm:ss[.f] or YYYY-DDDThh:mm:ss[.f], "
                              "years " +
                              std::to_string(kMinEpochYear) + ".." + std::to_string(kMaxEpochYear) +
                              ")");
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

bool TdmBuilder::Fail(Pos at, std::string message) {
  *error_ = {at.line, at.col, std::move(message)};
  return false;
}

// The first angle line of a segment: names the channel and checks it agrees with the channel's
// earlier segments.
bool TdmBuilder::StartAngles(Pos at) {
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

void TdmBuilder::Refuse(std::string reason, std::size_t line) {
  data_->refused.push_back({seg_.channel_id, std::move(reason), line});
}

void TdmBuilder::FlushPending() {
  Pending& p = seg_.pending;
  if (!p.active) return;
  p.active = false;
  if (!p.angle_deg[0]) Refuse("missing_angle_1", p.line_of[1]);
  if (!p.angle_deg[1]) Refuse("missing_angle_2", p.line_of[0]);
}

void TdmBuilder::Emit() {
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

}  // namespace goniobias::io::internal
