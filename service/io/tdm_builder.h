// Internal to the TDM reader (tdm_reader.h): the part both forms share. The KVN reader
// (tdm_kvn.cc) and the XML reader (tdm_xml.cc) walk their syntax and hand every segment's
// metadata and observations, with where they sit in the file, to one TdmBuilder, which applies
// the rules of tdm_reader.h (channels, pairing of ANGLE_1 with ANGLE_2, corrections, refusals)
// and fills RecordedData. Not thread-safe per builder; allocates.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/recorded_data.h"

namespace goniobias::io::internal {

bool IsSpace(char c);
std::string_view Trim(std::string_view s);
std::string_view StripBom(std::string_view s);
// A KVN keyword or XML observable name: [A-Z0-9_]+.
bool IsKeyword(std::string_view s);
// A CCSDS_TDM_VERS (KVN) or version attribute (XML) this reader accepts: 1.0 or 2.0.
bool CheckVersion(std::string_view v);

// Where a piece of text sits in the file (1-based; col 0: the whole line).
struct Pos {
  std::size_t line = 0;
  std::size_t col = 0;
};

// Each call that returns bool returns false after filling *error (the file is malformed); the
// reader then stops.
class TdmBuilder {
 public:
  TdmBuilder(RecordedData* data, ReadError* error) : data_(data), error_(error) {}

  void BeginSegment(Pos at);
  // One metadata keyword and its (non-empty) value.
  bool Meta(std::string_view key, std::string_view value, Pos key_at, Pos value_at);
  bool EndMeta(Pos at);
  // One observable of one epoch. key: the data keyword; epoch and value: its two fields.
  bool Observation(std::string_view key, std::string_view epoch, std::string_view value,
                   Pos line_at, Pos epoch_at, Pos value_at);
  void EndSegment() { FlushPending(); }

  bool Fail(Pos at, std::string message);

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
  bool StartAngles(Pos at);
  void Refuse(std::string reason, std::size_t line);
  void FlushPending();
  void Emit();

  RecordedData* data_;
  ReadError* error_;
  Segment seg_;
};

// The two forms, on the whole text (its byte-order mark included).
bool ReadKvn(std::string_view text, RecordedData* data, ReadError* error);
bool ReadXml(std::string_view text, RecordedData* data, ReadError* error);

}  // namespace goniobias::io::internal
