#include "cli/csv_reader.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string_view>

namespace goniobias::cli {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// One field of a record: unquoted fields are trimmed of blanks, quoted ones kept verbatim.
struct Field {
  std::string text;
  bool quoted = false;
};

std::string_view StripCr(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

// Splits one record (RFC 4180) starting with `first_line`. A quoted field may run over line ends:
// further lines are read from `in` (each counted in *line_no). Returns false with *error set when
// text follows a closing quote or the file ends inside quotes.
bool SplitRecord(std::string_view first_line, std::istream& in, std::size_t* line_no,
                 std::vector<Field>* fields, CsvError* error) {
  const std::size_t record_line = *line_no;
  std::string continued;  // owns the current line once the record spans several
  std::string_view line = first_line;
  fields->clear();
  std::size_t i = 0;
  for (;;) {
    Field f;
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i < line.size() && line[i] == '"') {
      f.quoted = true;
      ++i;
      for (;;) {
        if (i == line.size()) {
          if (!std::getline(in, continued)) {
            *error = {record_line, fields->size() + 1,
                      "unterminated quoted field (the file ends inside quotes)"};
            return false;
          }
          ++*line_no;
          line = StripCr(continued);
          i = 0;
          f.text += '\n';
          continue;
        }
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            f.text += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        f.text += line[i++];
      }
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i < line.size() && line[i] != ',') {
        *error = {*line_no, fields->size() + 1, "text after the closing quote of a quoted field"};
        return false;
      }
    } else {
      const std::size_t comma = line.find(',', i);
      const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
      f.text = Trim(line.substr(i, end - i));
      i = end;
    }
    fields->push_back(std::move(f));
    if (i >= line.size()) return true;
    ++i;  // the comma
  }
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

struct Angle {
  int col = -1;
  double to_rad = 1.0;
};

// Finds NAME_deg / NAME_rad / NAME_arcsec (the ones allowed) among the header columns.
bool FindAngle(const std::map<std::string, int, std::less<>>& cols, const std::string& name,
               bool allow_arcsec, Angle* out, std::string* conflict) {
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
  std::string line;
  std::size_t line_no = 0;
  std::map<std::string, int, std::less<>> cols;
  std::size_t n_fields = 0;
  Angle beta, alpha, sigma_beta, sigma_alpha;
  int col_channel = -1, col_t = -1;

  std::size_t row_line = 0;  // where the current record starts
  auto fail = [&](std::size_t column, std::string message) {
    *error = {row_line, column, std::move(message)};
    return false;
  };

  std::vector<Field> fields;
  data->format = "csv";
  while (std::getline(in, line)) {
    ++line_no;
    std::string_view physical = StripCr(line);
    if (line_no == 1 && physical.substr(0, 3) == "\xEF\xBB\xBF") physical.remove_prefix(3);  // BOM
    const std::string_view trimmed = Trim(physical);
    if (trimmed.empty() || trimmed.front() == '#') continue;
    row_line = line_no;
    if (!SplitRecord(trimmed, in, &line_no, &fields, error)) return false;
    if (cols.empty()) {  // the header
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const std::string& name = fields[i].text;
        if (name.empty()) return fail(i + 1, "empty column name in the header");
        if (!cols.emplace(name, static_cast<int>(i)).second)
          return fail(i + 1, "duplicate column '" + name + "'");
      }
      n_fields = fields.size();
      std::string conflict;
      if (!FindAngle(cols, "beta", false, &beta, &conflict) ||
          !FindAngle(cols, "alpha", false, &alpha, &conflict) ||
          !FindAngle(cols, "sigma_beta", true, &sigma_beta, &conflict) ||
          !FindAngle(cols, "sigma_alpha", true, &sigma_alpha, &conflict)) {
        return fail(0, conflict);
      }
      if (auto it = cols.find("channel_id"); it != cols.end()) col_channel = it->second;
      if (auto it = cols.find("t_s"); it != cols.end()) col_t = it->second;
      std::string missing;
      if (col_channel < 0) missing += " channel_id";
      if (col_t < 0) missing += " t_s";
      if (beta.col < 0) missing += " beta_deg|beta_rad";
      if (alpha.col < 0) missing += " alpha_deg|alpha_rad";
      if (!missing.empty()) return fail(0, "header lacks required column(s):" + missing);
      for (const auto& [name, idx] : cols) {
        if (idx != col_channel && idx != col_t && idx != beta.col && idx != alpha.col &&
            idx != sigma_beta.col && idx != sigma_alpha.col) {
          data->ignored_columns.push_back(name);
        }
      }
      continue;
    }
    if (fields.size() != n_fields) {
      return fail(0, "expected " + std::to_string(n_fields) + " fields as in the header, found " +
                         std::to_string(fields.size()));
    }
    CsvRow row;
    row.line = row_line;
    row.channel_id = fields[col_channel].text;
    if (row.channel_id.empty()) return fail(col_channel + 1, "empty channel_id");
    auto number = [&](int col, const char* what, bool optional, double* out) {
      const std::string_view text = fields[col].quoted ? Trim(fields[col].text) : fields[col].text;
      if (optional && text.empty()) return true;
      const auto v = ParseDouble(text);
      if (!v) {
        *error = {row_line, static_cast<std::size_t>(col) + 1,
                  std::string("field '") + what + "' is not a number: '" + fields[col].text + "'"};
        return false;
      }
      *out = *v;
      return true;
    };
    double t_s = 0.0, b = 0.0, a = 0.0, sb = 0.0, sa = 0.0;
    if (!number(col_t, "t_s", false, &t_s)) return false;
    if (!std::isfinite(t_s)) return fail(col_t + 1, "t_s must be finite");
    if (!number(beta.col, "beta", false, &b) || !number(alpha.col, "alpha", false, &a))
      return false;
    if (sigma_beta.col >= 0 && !number(sigma_beta.col, "sigma_beta", true, &sb)) return false;
    if (sigma_alpha.col >= 0 && !number(sigma_alpha.col, "sigma_alpha", true, &sa)) return false;
    // Beyond int64 nanoseconds llround has no defined result: such a time becomes the nearest
    // int64, which core refuses as time_out_of_range on this row (a value, not a malformed file).
    const double t_ns = t_s * 1e9;
    constexpr double kInt64Limit = 9.2e18;  // below 2^63, above core::kMaxAbsTimeNs
    row.sample.t_ns = std::abs(t_ns) < kInt64Limit ? std::llround(t_ns)
                      : t_ns < 0.0                 ? std::numeric_limits<std::int64_t>::min()
                                                   : std::numeric_limits<std::int64_t>::max();
    row.sample.beta_rad = b * beta.to_rad;
    row.sample.alpha_rad = a * alpha.to_rad;
    row.sample.sigma_beta_rad = sb * sigma_beta.to_rad;
    row.sample.sigma_alpha_rad = sa * sigma_alpha.to_rad;
    data->rows.push_back(std::move(row));
  }
  if (cols.empty()) {
    *error = {line_no, 0, "no header line (the file is empty)"};
    return false;
  }
  return true;
}

}  // namespace goniobias::cli
