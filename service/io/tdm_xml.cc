// The XML form of a TDM (CCSDS 505.0-B, the NDM/XML schema of 503.0): parsed by tinyxml2, then
// walked <tdm> <body> <segment> <metadata> <data> <observation>, each segment handed to the
// TdmBuilder (tdm_builder.h). Element names are taken without their namespace prefix.
#include <tinyxml2.h>

#include <algorithm>
#include <string>
#include <vector>

#include "io/tdm_builder.h"

namespace goniobias::io::internal {
namespace {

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

bool ReadXml(std::string_view text, RecordedData* data, ReadError* error) {
  return XmlReader(text, data, error).Read();
}

}  // namespace goniobias::io::internal
