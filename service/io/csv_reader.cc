#include "io/csv_reader.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <string_view>

namespace goniobias::io {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::string_view StripCr(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

// Parses a floating-point field. "nan", "inf" are accepted as numbers (the estimator refuses
// them per sample); anything else that is not a number is a malformed file.
std::optional<double> ParseDouble(std::string_view s) {
  if (s.empty()) return std::nullopt;
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec == std::errc() && ptr == s.data() + s.size()) return v;
  std::string lower(s);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "nan" || lower == "+nan" || lower == "-nan") return std::nan("");
  if (lower == "inf" || lower == "+inf" || lower == "infinity") return INFINITY;
  if (lower == "-inf" || lower == "-infinity") return -INFINITY;
  return std::nullopt;
}

// Finds NAME_deg / NAME_rad / NAME_arcsec (the ones allowed) among the header columns.
template <typename Column>
bool FindAngle(const std::map<std::string, int, std::less<>>& cols, const std::string& name,
               bool allow_arcsec, Column* out, std::string* conflict) {
  const std::pair<const char*, double> units[] = {
      {"_deg", core::kDegToRad}, {"_rad", 1.0}, {"_arcsec", core::kArcsecToRad}};
  int found = 0;
  for (const auto& [suffix, factor] : units) {
    if (!allow_arcsec && std::string_view(suffix) == "_arcsec") continue;
    auto it = cols.find(name + suffix);
    if (it == cols.end()) continue;
    if (++found > 1) {
      *conflict = name + " is given in more than one unit";
      return false;
    }
    *out = {it->second, factor};
  }
  return true;
}

}  // namespace

bool ReadCsv(std::istream& in, CsvData* data, CsvError* error) {
  data->format = "csv";
  CsvRowReader reader(in);
  CsvRow row;
  while (reader.Next(&row)) data->rows.push_back(row);
  if (reader.failed()) {
    *error = reader.error();
    return false;
  }
  data->ignored_columns = reader.ignored_columns();
  return true;
}

CsvRowReader::CsvRowReader(std::istream& in) : in_(in) {}

bool CsvRowReader::Fail(std::size_t line, std::size_t column, std::string message) {
  failed_ = true;
  error_ = {line, column, std::move(message)};
  return false;
}

bool CsvRowReader::NextLine(std::string_view* line) {
  for (;;) {
    const char* begin = buf_.data() + pos_;
    const std::size_t left = buf_.size() - pos_;
    const std::string_view rest(begin, left);
    if (const std::size_t len = rest.find('\n'); len != std::string_view::npos) {
      *line = rest.substr(0, len);
      pos_ += len + 1;
      ++line_no_;
      return true;
    }
    if (eof_) {
      if (left == 0) return false;
      *line = std::string_view(begin, left);  // the last line has no '\n'
      pos_ = buf_.size();
      ++line_no_;
      return true;
    }
    // Refill: the unfinished line moves to the front (views handed out before are void now).
    buf_.erase(0, pos_);
    pos_ = 0;
    const std::size_t old = buf_.size();
    buf_.resize(old + kBlockBytes);
    in_.read(buf_.data() + old, static_cast<std::streamsize>(kBlockBytes));
    const auto got = static_cast<std::size_t>(in_.gcount());
    buf_.resize(old + got);
    if (got < kBlockBytes) eof_ = true;
  }
}

bool CsvRowReader::Split(std::string_view record) {
  fields_.clear();
  if (record.find('"') == std::string_view::npos) {
    // No quotes: fields are the comma-separated pieces, trimmed, viewed in place.
    for (;;) {
      const std::size_t comma = record.find(',');
      fields_.push_back({Trim(record.substr(0, comma)), false});
      if (comma == std::string_view::npos) return true;
      record.remove_prefix(comma + 1);
    }
  }
  // RFC 4180: a quoted field may run over line ends (further lines are read and counted). Every
  // field's text is copied, as a continuation line replaces the buffer the record started in.
  std::vector<bool> quoted;
  quoted_text_.clear();
  std::string_view line = record;
  std::size_t i = 0;
  for (;;) {
    std::string text;
    bool is_quoted = false;
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i < line.size() && line[i] == '"') {
      is_quoted = true;
      ++i;
      for (;;) {
        if (i == line.size()) {
          std::string_view next;
          if (!NextLine(&next)) {
            return Fail(row_line_, quoted_text_.size() + 1,
                        "unterminated quoted field (the file ends inside quotes)");
          }
          line = StripCr(next);
          i = 0;
          text += '\n';
          continue;
        }
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            text += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        text += line[i++];
      }
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i < line.size() && line[i] != ',') {
        return Fail(line_no_, quoted_text_.size() + 1,
                    "text after the closing quote of a quoted field");
      }
    } else {
      const std::size_t comma = line.find(',', i);
      const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
      text = Trim(line.substr(i, end - i));
      i = end;
    }
    quoted_text_.push_back(std::move(text));
    quoted.push_back(is_quoted);
    if (i >= line.size()) break;
    ++i;  // the comma
  }
  for (std::size_t f = 0; f < quoted_text_.size(); ++f) {
    fields_.push_back({quoted_text_[f], quoted[f]});
  }
  return true;
}

bool CsvRowReader::ReadHeader() {
  std::map<std::string, int, std::less<>> cols;
  for (std::size_t i = 0; i < fields_.size(); ++i) {
    const std::string name(fields_[i].text);
    if (name.empty()) return Fail(row_line_, i + 1, "empty column name in the header");
    if (!cols.emplace(name, static_cast<int>(i)).second)
      return Fail(row_line_, i + 1, "duplicate column '" + name + "'");
  }
  n_fields_ = fields_.size();
  std::string conflict;
  if (!FindAngle(cols, "beta", false, &beta_, &conflict) ||
      !FindAngle(cols, "alpha", false, &alpha_, &conflict) ||
      !FindAngle(cols, "sigma_beta", true, &sigma_beta_, &conflict) ||
      !FindAngle(cols, "sigma_alpha", true, &sigma_alpha_, &conflict)) {
    return Fail(row_line_, 0, conflict);
  }
  if (auto it = cols.find("channel_id"); it != cols.end()) col_channel_ = it->second;
  if (auto it = cols.find("t_s"); it != cols.end()) col_t_ = it->second;
  std::string missing;
  if (col_channel_ < 0) missing += " channel_id";
  if (col_t_ < 0) missing += " t_s";
  if (beta_.col < 0) missing += " beta_deg|beta_rad";
  if (alpha_.col < 0) missing += " alpha_deg|alpha_rad";
  if (!missing.empty()) return Fail(row_line_, 0, "header lacks required column(s):" + missing);
  for (const auto& [name, idx] : cols) {
    if (idx != col_channel_ && idx != col_t_ && idx != beta_.col && idx != alpha_.col &&
        idx != sigma_beta_.col && idx != sigma_alpha_.col) {
      ignored_.push_back(name);
    }
  }
  have_header_ = true;
  return true;
}

bool CsvRowReader::Next(CsvRow* row) {
  if (failed_) return false;
  std::string_view line;
  while (NextLine(&line)) {
    std::string_view physical = StripCr(line);
    if (line_no_ == 1 && physical.substr(0, 3) == "\xEF\xBB\xBF") physical.remove_prefix(3);  // BOM
    const std::string_view trimmed = Trim(physical);
    if (trimmed.empty() || trimmed.front() == '#') continue;
    row_line_ = line_no_;
    if (!Split(trimmed)) return false;
    if (!have_header_) {
      if (!ReadHeader()) return false;
      continue;
    }
    if (fields_.size() != n_fields_) {
      return Fail(row_line_, 0,
                  "expected " + std::to_string(n_fields_) + " fields as in the header, found " +
                      std::to_string(fields_.size()));
    }
    row->line = row_line_;
    row->channel_id.assign(fields_[static_cast<std::size_t>(col_channel_)].text);
    if (row->channel_id.empty()) return Fail(row_line_, col_channel_ + 1, "empty channel_id");
    auto number = [&](int col, const char* what, bool optional, double* out) {
      const FieldView& f = fields_[static_cast<std::size_t>(col)];
      const std::string_view text = f.quoted ? Trim(f.text) : f.text;
      if (optional && text.empty()) return true;
      const auto v = ParseDouble(text);
      if (!v) {
        return Fail(
            row_line_, static_cast<std::size_t>(col) + 1,
            std::string("field '") + what + "' is not a number: '" + std::string(f.text) + "'");
      }
      *out = *v;
      return true;
    };
    double t_s = 0.0, b = 0.0, a = 0.0, sb = 0.0, sa = 0.0;
    if (!number(col_t_, "t_s", false, &t_s)) return false;
    if (!std::isfinite(t_s)) return Fail(row_line_, col_t_ + 1, "t_s must be finite");
    if (!number(beta_.col, "beta", false, &b) || !number(alpha_.col, "alpha", false, &a))
      return false;
    if (sigma_beta_.col >= 0 && !number(sigma_beta_.col, "sigma_beta", true, &sb)) return false;
    if (sigma_alpha_.col >= 0 && !number(sigma_alpha_.col, "sigma_alpha", true, &sa)) return false;
    // Beyond int64 nanoseconds llround has no defined result: such a time becomes the nearest
    // int64, which core refuses as time_out_of_range on this row (a value, not a malformed file).
    const double t_ns = t_s * 1e9;
    constexpr double kInt64Limit = 9.2e18;  // below 2^63, above core::kMaxAbsTimeNs
    row->sample.t_ns = std::abs(t_ns) < kInt64Limit ? std::llround(t_ns)
                       : t_ns < 0.0                 ? std::numeric_limits<std::int64_t>::min()
                                                    : std::numeric_limits<std::int64_t>::max();
    row->sample.beta_rad = b * beta_.to_rad;
    row->sample.alpha_rad = a * alpha_.to_rad;
    row->sample.sigma_beta_rad = sb * sigma_beta_.to_rad;
    row->sample.sigma_alpha_rad = sa * sigma_alpha_.to_rad;
    return true;
  }
  if (!have_header_) Fail(line_no_, 0, "no header line (the file is empty)");
  return false;
}

}  // namespace goniobias::io
