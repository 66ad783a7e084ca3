// LooksLikeTdm and ReadTdm (tdm_reader.h): the form is told by the first non-blank character, then
// read by tdm_kvn.cc or tdm_xml.cc into one TdmBuilder (tdm_builder.h).
#include "io/tdm_reader.h"

#include <sstream>
#include <string>

#include "io/tdm_builder.h"

namespace goniobias::io {

using internal::IsSpace;
using internal::StripBom;
using internal::Trim;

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
  if (!body.empty() && body.front() == '<') return internal::ReadXml(text, data, error);
  return internal::ReadKvn(text, data, error);
}

bool ReadTdm(std::istream& in, RecordedData* data, ReadError* error) {
  std::ostringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  return ReadTdm(text, data, error);
}

}  // namespace goniobias::io
