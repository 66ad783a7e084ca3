// The KVN form of a TDM (keyword = value lines, CCSDS 503.0-B-2 §3): a state machine over the
// header, META and DATA blocks that hands each segment to the TdmBuilder (tdm_builder.h).
#include <algorithm>
#include <array>
#include <string>

#include "io/tdm_builder.h"

namespace goniobias::io::internal {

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

}  // namespace goniobias::io::internal
