// Measurements CSV (docs/design.md §4.1) and its telemetry dialects: separator detection, column roles by
// alias or map, unit suffixes, ISO / basic / year-day / Unix times, duplicate and bad-row handling,
// with file:line:column errors; and an atomic writer. Times are UTC instants (ns), fields nT in
// the device frame D.
#include "magrec/io/measurements_csv.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/text.hpp"
#include "vector_csv.hpp"

namespace magrec {
namespace {

constexpr std::size_t kMaxBadLinesKept = 10;

// Header names each role is recognised by (lower case, unit suffix removed).
const std::array<std::vector<std::string_view>, 4>& role_aliases() {
  static const std::array<std::vector<std::string_view>, 4> aliases = {
      std::vector<std::string_view>{"time", "utc", "time_utc", "utc_time", "datetime", "date_time"},
      std::vector<std::string_view>{"h1", "hx", "bx", "b1", "mag_x", "magx"},
      std::vector<std::string_view>{"h2", "hy", "by", "b2", "mag_y", "magy"},
      std::vector<std::string_view>{"h3", "hz", "bz", "b3", "mag_z", "magz"}};
  return aliases;
}

bool is_blank_char(char c) { return c == ' ' || c == '\t'; }

// A header name split into its base and an optional unit suffix: "h1 [nT]" -> ("h1", "nT").
struct HeaderName {
  std::string full, base, unit;  // base lower case
};

HeaderName split_unit_suffix(std::string_view name) {
  HeaderName h{std::string(name), to_lower(name), ""};
  const std::string_view t = trim(name);
  if (t.size() >= 3 && (t.back() == ']' || t.back() == ')')) {
    const char open = t.back() == ']' ? '[' : '(';
    const std::size_t at = t.rfind(open);
    if (at != std::string_view::npos && at > 0) {
      h.base = to_lower(trim(t.substr(0, at)));
      h.unit = std::string(trim(t.substr(at + 1, t.size() - at - 2)));
    }
  }
  return h;
}

// Splits a row at `sep` (' ' means runs of blanks); each field trimmed and stripped of one pair of
// surrounding quotes. With blanks, a header token that opens with '[' or '(' joins the previous one
// ("h1 [nT]").
std::vector<std::string_view> split_fields(std::string_view row, char sep, bool header = false) {
  std::vector<std::string_view> fields;
  const auto unquote = [](std::string_view f) {
    f = trim(f);
    if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = trim(f.substr(1, f.size() - 2));
    return f;
  };
  if (sep != ' ') {
    while (true) {
      const std::size_t at = row.find(sep);
      fields.push_back(unquote(row.substr(0, at)));
      if (at == std::string_view::npos) break;
      row.remove_prefix(at + 1);
    }
    return fields;
  }
  row = trim(row);
  const char* base = row.data();
  std::size_t k = 0;
  while (k < row.size()) {
    std::size_t end = k;
    while (end < row.size() && !is_blank_char(row[end])) ++end;
    std::string_view token = row.substr(k, end - k);
    std::size_t next = end;
    while (next < row.size() && is_blank_char(row[next])) ++next;
    if (header && !fields.empty() && (token.front() == '[' || token.front() == '(')) {
      // Extend the previous field up to the end of this token.
      const std::string_view prev = fields.back();
      fields.back() = std::string_view(prev.data(), static_cast<std::size_t>(base + end - prev.data()));
    } else {
      fields.push_back(unquote(token));
    }
    k = next;
  }
  if (fields.empty()) fields.emplace_back();
  return fields;
}

// The separator of a header line: ',' ';' or tab, whichever occurs most, else blanks.
char detect_separator(std::string_view header) {
  const std::array<char, 3> candidates = {',', ';', '\t'};
  char best = ' ';
  std::ptrdiff_t best_count = 0;
  for (const char c : candidates) {
    const std::ptrdiff_t n = std::count(header.begin(), header.end(), c);
    if (n > best_count) {
      best = c;
      best_count = n;
    }
  }
  if (best == '\t') {
    // Tabs mixed with blank-aligned names ("time   h1 h2\th3") are a blank-separated file.
    std::string_view rest = header;
    while (true) {
      const std::size_t at = rest.find('\t');
      const HeaderName h = split_unit_suffix(rest.substr(0, at));
      const std::string_view name = h.unit.empty() ? trim(h.full) : std::string_view(h.base);
      if (std::any_of(name.begin(), name.end(), is_blank_char)) return ' ';
      if (at == std::string_view::npos) break;
      rest.remove_prefix(at + 1);
    }
  }
  return best;
}

std::string separator_name(char sep) {
  switch (sep) {
    case ',':
      return "','";
    case ';':
      return "';'";
    case '\t':
      return "tab";
    default:
      return "blanks";
  }
}

// A decimal number: optional sign, digits, optional fraction and exponent; finite; no hex, no nan.
// `decimal_comma`: a single ',' and no '.' is a decimal point.
double parse_number(std::string_view text, const InputLocation& where, bool decimal_comma) {
  if (text.empty()) throw InputError(where, "empty value, a number is required");
  std::string storage;
  if (decimal_comma && text.find(',') != std::string_view::npos && text.find('.') == std::string_view::npos &&
      std::count(text.begin(), text.end(), ',') == 1) {
    storage = std::string(text);
    std::replace(storage.begin(), storage.end(), ',', '.');
  }
  std::string_view s = storage.empty() ? text : std::string_view(storage);
  if (s.front() == '+') {
    s.remove_prefix(1);
    if (s.empty() || s.front() == '-' || s.front() == '+')
      throw InputError(where, fmt::format("cannot read a number from {}", quoted_text(text)));
  }
  for (const char c : s) {
    const bool ok =
        std::isdigit(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E';
    if (!ok) {
      const std::string l = to_lower(s);
      if (l.find("nan") != std::string::npos || l.find("inf") != std::string::npos)
        throw InputError(where, fmt::format("{} is not a finite number", quoted_text(text)));
      throw InputError(where, fmt::format("cannot read a number from {}", quoted_text(text)));
    }
  }
  double value = 0.0;
  const auto result = std::from_chars(s.data(), s.data() + s.size(), value, std::chars_format::general);
  if (result.ec == std::errc::result_out_of_range)
    throw InputError(where, fmt::format("{} is out of the range of double precision", quoted_text(text)));
  if (result.ec != std::errc() || result.ptr != s.data() + s.size())
    throw InputError(where, fmt::format("cannot read a number from {}", quoted_text(text)));
  if (!std::isfinite(value)) throw InputError(where, fmt::format("{} is not a finite number", quoted_text(text)));
  return value;
}

// A time for messages: milliseconds, or nanoseconds when it is not a whole millisecond.
std::string readable(const UtcInstant& t) {
  std::int64_t ns = t.ns_since_2000() % 1'000'000LL;
  if (ns < 0) ns += 1'000'000LL;
  return t.iso8601(ns == 0 ? 3 : 9);
}

bool is_comment_or_blank(std::string_view line) {
  const std::string_view t = trim(line);
  return t.empty() || t.front() == '#';
}

bool all_digits(std::string_view s, std::size_t from, std::size_t count) {
  if (s.size() < from + count) return false;
  for (std::size_t k = from; k < from + count; ++k)
    if (!std::isdigit(static_cast<unsigned char>(s[k]))) return false;
  return true;
}

// Unix seconds, "1693838903" or "1693838903.25" (any number of decimals, rounded to 1 ns).
UtcInstant parse_unix_seconds(std::string_view text) {
  std::string_view s = trim(text);
  if (s.empty()) throw InputError("empty time");
  bool negative = false;
  if (s.front() == '-' || s.front() == '+') {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  const std::size_t dot = s.find('.');
  const std::string_view whole = s.substr(0, dot);
  const std::string_view fraction = dot == std::string_view::npos ? std::string_view() : s.substr(dot + 1);
  if (whole.empty() || !all_digits(whole, 0, whole.size()) || !all_digits(fraction, 0, fraction.size()))
    throw InputError(fmt::format("{} is not Unix seconds (digits with an optional decimal point)", quoted_text(text)));
  if (whole.size() > 11)
    throw InputError(fmt::format("{} Unix seconds is outside the years 1708..2291", quoted_text(text)));
  std::int64_t seconds = 0;
  for (const char c : whole) seconds = seconds * 10 + (c - '0');
  std::int64_t ns = 0;
  std::size_t digits = 0;
  for (; digits < fraction.size() && digits < 9; ++digits) ns = ns * 10 + (fraction[digits] - '0');
  for (std::size_t k = digits; k < 9; ++k) ns *= 10;
  if (fraction.size() > 9 && fraction[9] >= '5') ++ns;  // round to the nearest ns
  constexpr std::int64_t kUnixSecondsAt2000 = 946'684'800;
  std::int64_t since_2000_s = (negative ? -seconds : seconds) - kUnixSecondsAt2000;
  std::int64_t signed_ns = negative ? -ns : ns;
  // The range of UtcInstant (years 1708..2291), checked before the multiplication can overflow.
  if (since_2000_s < -9'200'000'000LL || since_2000_s > 9'200'000'000LL)
    throw InputError(fmt::format("{} Unix seconds is outside the years 1708..2291", quoted_text(text)));
  const UtcInstant t = UtcInstant::from_ns_since_2000(since_2000_s * 1'000'000'000LL + signed_ns);
  const int year = t.calendar().year;
  if (year < 1708 || year > 2291)
    throw InputError(fmt::format("{} Unix seconds is outside the years 1708..2291", quoted_text(text)));
  return t;
}

}  // namespace

namespace detail {

std::map<std::string, std::string> parse_role_map(std::string_view text, std::string_view source,
                                                  const VectorCsvKind& kind) {
  const auto& roles = kind.roles;
  const std::string role_list = fmt::format("{}, {}, {}, {}", roles[0], roles[1], roles[2], roles[3]);
  const std::string_view example = kind.map_example;
  std::map<std::string, std::string> map;
  const std::string src(source);
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t comma = text.find(',', start);
    if (comma == std::string_view::npos) comma = text.size();
    const std::string_view item = trim(text.substr(start, comma - start));
    start = comma + 1;
    if (!item.empty()) {
      const std::size_t eq = item.find('=');
      if (eq == std::string_view::npos)
        throw InputError(InputLocation{src, 0, ""},
                         fmt::format("{} is not ROLE=NAME (e.g. {})", quoted_text(item), example));
      const std::string role = to_lower(trim(item.substr(0, eq)));
      const std::string name(trim(item.substr(eq + 1)));
      if (std::find(roles.begin(), roles.end(), role) == roles.end())
        throw InputError(InputLocation{src, 0, ""},
                         fmt::format("unknown role {} (the roles are {})", quoted_text(role), role_list));
      if (name.empty()) throw InputError(InputLocation{src, 0, role}, "no column name after '='");
      if (map.count(role))
        throw InputError(InputLocation{src, 0, role}, fmt::format("{} is given twice", quoted_text(role)));
      map[role] = name;
    }
    if (comma == text.size()) break;
  }
  if (map.empty()) throw InputError(InputLocation{src, 0, ""}, fmt::format("empty column map (e.g. {})", example));
  return map;
}

const VectorCsvKind& magnetometer_csv_kind() {
  static const VectorCsvKind kind{{"time", "h1", "h2", "h3"},
                                  &role_aliases(),
                                  &field_unit_to_nT,
                                  "nT, uT, mG, G, T",
                                  "field",
                                  "nT",
                                  "--columns",
                                  "--units",
                                  "time=utc,h1=mag_x,h2=mag_y,h3=mag_z",
                                  false,
                                  true};
  return kind;
}

}  // namespace detail

std::map<std::string, std::string> parse_column_map(std::string_view text, std::string_view source) {
  return detail::parse_role_map(text, source, detail::magnetometer_csv_kind());
}

std::optional<double> field_unit_to_nT(std::string_view unit) {
  const std::string_view u = trim(unit);
  if (u == "nT" || u == "nt") return 1.0;
  if (u == "uT" || u == "ut" || u == "\xC2\xB5T" || u == "\xCE\xBCT") return 1e3;
  if (u == "mG") return 100.0;
  if (u == "G") return 1e5;
  if (u == "T") return 1e9;
  return std::nullopt;
}

TimeFormat parse_time_format(std::string_view text, std::string_view source) {
  const std::string t = to_lower(trim(text));
  if (t == "iso") return TimeFormat::kIso;
  if (t == "unix") return TimeFormat::kUnix;
  throw InputError(InputLocation{std::string(source), 0, ""},
                   fmt::format("unknown time format {} (iso: ISO-8601 extended, basic or year-day; unix: Unix seconds)",
                               quoted_text(text)));
}

UtcInstant parse_measurement_time(std::string_view text, TimeFormat format) {
  if (format == TimeFormat::kUnix) return parse_unix_seconds(text);
  const std::string_view t = trim(text);
  // Year-day: YYYY-DDD[Thh:mm:ss...]
  if (all_digits(t, 0, 4) && t.size() >= 8 && t[4] == '-' && all_digits(t, 5, 3) &&
      (t.size() == 8 || !std::isdigit(static_cast<unsigned char>(t[8])))) {
    const int year = (t[0] - '0') * 1000 + (t[1] - '0') * 100 + (t[2] - '0') * 10 + (t[3] - '0');
    const int day = (t[5] - '0') * 100 + (t[6] - '0') * 10 + (t[7] - '0');
    const CalendarTime c = UtcInstant::from_year_day(year, day, 0).calendar();
    return UtcInstant::parse(fmt::format("{:04d}-{:02d}-{:02d}{}", c.year, c.month, c.day, t.substr(8)));
  }
  // Basic: YYYYMMDD[Thhmm[ss[.f]]][Z]
  if (all_digits(t, 0, 8) && (t.size() == 8 || t[8] == 'T' || t[8] == 't')) {
    std::string extended = fmt::format("{}-{}-{}", t.substr(0, 4), t.substr(4, 2), t.substr(6, 2));
    if (t.size() > 8) {
      const std::string_view time = t.substr(9);
      if (!all_digits(time, 0, 4))
        throw InputError(fmt::format("basic ISO-8601 time {}: expected hhmm[ss] after 'T'", quoted_text(text)));
      extended += fmt::format("T{}:{}", time.substr(0, 2), time.substr(2, 2));
      std::string_view rest = time.substr(4);
      if (all_digits(rest, 0, 2)) {
        extended += fmt::format(":{}", rest.substr(0, 2));
        rest.remove_prefix(2);
      }
      extended += std::string(rest);
    }
    return UtcInstant::parse(extended);
  }
  try {
    return UtcInstant::parse(t);
  } catch (const InputError& e) {
    const std::size_t dot = t.find('.');
    const std::string_view whole = t.substr(0, dot);
    if (whole.size() >= 9 && all_digits(whole, 0, whole.size()))
      throw InputError(e.description() + "; it looks like Unix seconds: use --time-format unix");
    throw;
  }
}

MeasurementSeries parse_measurements_csv(std::string_view text, std::string_view source,
                                         const MeasurementsReadOptions& options) {
  return detail::parse_vector_csv(text, source, options, detail::magnetometer_csv_kind());
}

namespace detail {

MeasurementSeries parse_vector_csv(std::string_view text, std::string_view source,
                                   const MeasurementsReadOptions& options, const VectorCsvKind& kind) {
  const auto& kRoles = kind.roles;
  const std::string header_example = fmt::format("{},{},{},{}", kRoles[0], kRoles[1], kRoles[2], kRoles[3]);
  MeasurementSeries series;
  series.source = std::string(source);
  const std::string file(source);
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);

  // Lines with their 1-based numbers; LF, CRLF and CR-only ends.
  std::vector<std::pair<int, std::string_view>> lines;
  {
    int number = 0;
    std::string_view rest = text;
    while (!rest.empty()) {
      const std::size_t end = rest.find_first_of("\r\n");
      const std::string_view l = rest.substr(0, end);
      ++number;
      if (!is_comment_or_blank(l)) lines.emplace_back(number, l);
      if (end == std::string_view::npos) break;
      const std::size_t skip = (rest[end] == '\r' && end + 1 < rest.size() && rest[end + 1] == '\n') ? 2 : 1;
      rest.remove_prefix(end + skip);
    }
    if (lines.empty())
      throw InputError(InputLocation{file, 0, ""},
                       number == 0
                           ? fmt::format("empty file: expected a header line `{}` and data rows", header_example)
                           : std::string("no header line: the file has only blank or comment lines"));
  }

  // Header: separator, names, unit suffixes.
  const auto [header_line, header_text] = lines.front();
  const char sep = detect_separator(header_text);
  const bool decimal_comma = sep != ',';
  const std::vector<std::string_view> names = split_fields(header_text, sep, true);
  std::vector<HeaderName> header;
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (names[c].empty())
      throw InputError(InputLocation{file, header_line, fmt::format("column {}", c + 1)},
                       "empty column name in the header");
    for (std::size_t other = 0; other < c; ++other)
      if (names[other] == names[c])
        throw InputError(InputLocation{file, header_line, std::string(names[c])},
                         fmt::format("column name {} appears twice in the header (columns {} and {})",
                                     quoted_text(names[c]), other + 1, c + 1));
    header.push_back(split_unit_suffix(names[c]));
  }
  const auto header_list = [&] {
    std::string list;
    for (std::size_t c = 0; c < names.size() && c < 20; ++c) list += (c ? "," : "") + std::string(names[c]);
    if (names.size() > 20) list += fmt::format(",... ({} columns)", names.size());
    return list;
  };
  // The column of a name: the base name or the full header text, case-insensitively.
  const auto find_column = [&](std::string_view wanted) -> int {
    const std::string w = to_lower(trim(wanted));
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c].base == w || to_lower(header[c].full) == w) return static_cast<int>(c);
    return -1;
  };

  std::array<int, 4> index{-1, -1, -1, -1};  // column of time, h1, h2, h3
  for (const auto& [role, name] : options.columns)
    if (std::find(kRoles.begin(), kRoles.end(), role) == kRoles.end())
      throw InputError(
          InputLocation{options.columns_source, 0, role},
          fmt::format("unknown role (the roles are {}, {}, {}, {})", kRoles[0], kRoles[1], kRoles[2], kRoles[3]));
  for (std::size_t r = 0; r < kRoles.size(); ++r) {  // in role order: the time column is named first
    const auto mapped = options.columns.find(std::string(kRoles[r]));
    if (mapped == options.columns.end()) continue;
    const std::string& role = mapped->first;
    const std::string& name = mapped->second;
    index[r] = find_column(name);
    if (index[r] < 0)
      throw InputError(InputLocation{file, header_line, role},
                       fmt::format("{} maps {} to {}, but the header has columns {}", options.columns_source, role,
                                   quoted_text(name), header_list()));
  }
  for (std::size_t r = 0; r < kRoles.size(); ++r) {
    if (index[r] >= 0) continue;
    for (std::size_t c = 0; c < header.size(); ++c) {
      const auto& aliases = (*kind.aliases)[r];
      if (std::find(aliases.begin(), aliases.end(), header[c].base) == aliases.end()) continue;
      if (std::find(index.begin(), index.end(), static_cast<int>(c)) != index.end()) continue;
      if (index[r] >= 0)
        throw InputError(InputLocation{file, header_line, std::string(kRoles[r])},
                         fmt::format("columns {} ({}) and {} ({}) could both be {}: choose one with {} {}=NAME",
                                     quoted_text(names[static_cast<std::size_t>(index[r])]), index[r] + 1,
                                     quoted_text(names[c]), c + 1, kRoles[r], kind.columns_option, kRoles[r]));
      index[r] = static_cast<int>(c);
    }
  }
  for (std::size_t r = 0; r < kRoles.size(); ++r) {
    if (index[r] >= 0) continue;
    std::string hint;
    if (names.size() == 4 && !std::isalpha(static_cast<unsigned char>(names[0][0])))
      hint = fmt::format(" (the first line looks like data: a header line `{}` is required)", header_example);
    throw InputError(InputLocation{file, header_line, std::string(kRoles[r])},
                     fmt::format("missing required column {}: the header has columns {} (separator {}); no {} column: "
                                 "use {} {}=NAME{}",
                                 quoted_text(kRoles[r]), header_list(), separator_name(sep), kRoles[r],
                                 kind.columns_option, kRoles[r], hint));
  }
  for (std::size_t a = 0; a < kRoles.size(); ++a)
    for (std::size_t b = 0; b < a; ++b)
      if (index[a] == index[b])
        throw InputError(InputLocation{file, header_line, std::string(kRoles[a])},
                         fmt::format("column {} is used for both {} and {}",
                                     quoted_text(names[static_cast<std::size_t>(index[a])]), kRoles[b], kRoles[a]));

  // Units of the components: the header suffix, the units option, or (when not required) the stored unit.
  std::array<double, 3> to_nT{1.0, 1.0, 1.0};
  std::optional<double> option_unit;
  if (!options.unit.empty()) {
    option_unit = kind.unit_factor(options.unit);
    if (!option_unit)
      throw InputError(
          InputLocation{options.unit_source, 0, ""},
          fmt::format("unknown {} unit {} ({})", kind.quantity, quoted_text(options.unit), kind.unit_list));
  }
  for (std::size_t i = 0; i < 3; ++i) {
    const HeaderName& h = header[static_cast<std::size_t>(index[i + 1])];
    // The suffix's factor, NaN when there is none or it is unknown (a plain double: GCC 12 sees an
    // optional returned through the kind's function pointer as maybe uninitialised).
    const double suffix = h.unit.empty() ? std::numeric_limits<double>::quiet_NaN()
                                         : kind.unit_factor(h.unit).value_or(std::numeric_limits<double>::quiet_NaN());
    const bool has_suffix = !std::isnan(suffix);
    if (!h.unit.empty() && !has_suffix && !option_unit)
      throw InputError(InputLocation{file, header_line, h.full},
                       fmt::format("unknown {} unit {} in the header ({}): give the unit with {}", kind.quantity,
                                   quoted_text(h.unit), kind.unit_list, kind.units_option));
    if (h.unit.empty() && !option_unit && kind.unit_required)
      throw InputError(InputLocation{file, header_line, h.full},
                       fmt::format("the unit of {} is not in the header ({} [unit]): give it with {} ({})",
                                   kRoles[i + 1], h.full, kind.units_option, kind.unit_list));
    if (has_suffix && option_unit && suffix != *option_unit)
      throw InputError(InputLocation{file, header_line, h.full},
                       fmt::format("the header says {}, {} says {}: remove one", quoted_text(h.unit),
                                   options.unit_source, quoted_text(options.unit)));
    to_nT[i] = option_unit ? *option_unit : (has_suffix ? suffix : 1.0);
  }

  // Requested extra columns.
  std::vector<std::pair<std::string, int>> extras;
  for (const std::string& name : options.extra_columns) {
    const int c = find_column(name);
    if (c < 0)
      throw InputError(InputLocation{file, header_line, name},
                       fmt::format("no column {} in the header (columns {})", quoted_text(name), header_list()));
    extras.emplace_back(name, c);
    series.extra[name] = {};
  }
  if (kind.warn_unused_columns) {
    std::vector<std::size_t> unused;
    for (std::size_t c = 0; c < names.size(); ++c) {
      const bool used =
          std::find(index.begin(), index.end(), static_cast<int>(c)) != index.end() ||
          std::any_of(extras.begin(), extras.end(), [c](const auto& e) { return e.second == static_cast<int>(c); });
      if (!used) unused.push_back(c);
    }
    if (unused.size() == 1)
      series.warnings.push_back(fmt::format("{}:{}: column {} ({}) is not used and was ignored", file, header_line,
                                            quoted_text(names[unused[0]]), unused[0] + 1));
    else if (!unused.empty()) {
      std::string list;
      for (std::size_t k = 0; k < unused.size(); ++k)
        list += fmt::format("{}{} ({})", k ? ", " : "", quoted_text(names[unused[k]]), unused[k] + 1);
      series.warnings.push_back(
          fmt::format("{}:{}: {} columns are not used and were ignored: {}", file, header_line, unused.size(), list));
    }
  }

  // Rows.
  if (lines.size() == 1)
    throw InputError(InputLocation{file, header_line, ""}, "the file has a header but no data rows");
  const std::size_t rows = lines.size() - 1;
  series.time.reserve(rows);
  series.line.reserve(rows);
  std::vector<Eigen::Vector3d> h;
  h.reserve(rows);
  std::vector<std::vector<double>> extra_values(extras.size());
  std::vector<int> duplicate_lines;
  std::string first_bad;
  for (std::size_t k = 0; k < rows; ++k) {
    const auto [number, row] = lines[k + 1];
    UtcInstant t;
    Eigen::Vector3d value;
    std::vector<double> extra_row(extras.size());
    try {
      const std::vector<std::string_view> fields = split_fields(row, sep);
      if (fields.size() != names.size())
        throw InputError(InputLocation{file, number, ""},
                         fmt::format("the row has {} fields, the header has {} (separator {})", fields.size(),
                                     names.size(), separator_name(sep)));
      const std::string_view time_text = fields[static_cast<std::size_t>(index[0])];
      try {
        t = parse_measurement_time(time_text, options.time_format);
      } catch (const InputError& e) {
        throw InputError(InputLocation{file, number, std::string(names[static_cast<std::size_t>(index[0])])},
                         fmt::format("cannot read the time {}: {}", quoted_text(time_text), e.description()));
      }
      for (std::size_t i = 0; i < 3; ++i) {
        const auto column = static_cast<std::size_t>(index[i + 1]);
        const std::string field = header[column].base == kRoles[i + 1]
                                      ? std::string(names[column])
                                      : fmt::format("{} ({})", kRoles[i + 1], names[column]);
        value[static_cast<Eigen::Index>(i)] =
            parse_number(fields[column], InputLocation{file, number, field}, decimal_comma) * to_nT[i];
        if (!std::isfinite(value[static_cast<Eigen::Index>(i)]))
          throw InputError(InputLocation{file, number, field},
                           fmt::format("out of the range of double precision in {}", kind.stored_unit));
      }
      for (std::size_t e = 0; e < extras.size(); ++e)
        extra_row[e] = parse_number(fields[static_cast<std::size_t>(extras[e].second)],
                                    InputLocation{file, number, extras[e].first}, decimal_comma);
    } catch (const InputError& e) {
      if (!options.skip_bad_rows) throw;
      if (series.bad_rows_dropped == 0) first_bad = e.what();
      ++series.bad_rows_dropped;
      if (series.bad_row_lines.size() < kMaxBadLinesKept) series.bad_row_lines.push_back(number);
      continue;
    }
    if (!series.time.empty() && !(series.time.back() < t)) {
      // An earlier row of the same time: a repeat if the values agree, else a conflict.
      const auto at = std::lower_bound(series.time.begin(), series.time.end(), t);
      if (at != series.time.end() && *at == t) {
        const auto j = static_cast<std::size_t>(at - series.time.begin());
        bool same = h[j] == value;
        for (std::size_t e = 0; e < extras.size(); ++e) same = same && extra_values[e][j] == extra_row[e];
        if (same) {
          ++series.duplicates_dropped;
          if (duplicate_lines.size() < kMaxBadLinesKept) duplicate_lines.push_back(number);
          continue;
        }
        throw InputError(
            InputLocation{file, number, "time"},
            fmt::format("duplicate time {} (also on line {}) with different values", readable(t), series.line[j]));
      }
      throw InputError(InputLocation{file, number, "time"},
                       fmt::format("time {} is earlier than {} on line {}: times must increase", readable(t),
                                   readable(series.time.back()), series.line.back()));
    }
    series.time.push_back(t);
    series.line.push_back(number);
    h.push_back(value);
    for (std::size_t e = 0; e < extras.size(); ++e) extra_values[e].push_back(extra_row[e]);
  }
  const auto line_list = [](const std::vector<int>& v, std::size_t total) {
    std::string s;
    for (std::size_t k = 0; k < v.size(); ++k) s += fmt::format("{}{}", k ? ", " : "", v[k]);
    if (total > v.size()) s += ", ...";
    return s;
  };
  if (series.duplicates_dropped > 0)
    series.warnings.push_back(
        fmt::format("{}: dropped {} duplicated row{} (identical to an earlier row of the same "
                    "time; line{} {})",
                    file, series.duplicates_dropped, series.duplicates_dropped == 1 ? "" : "s",
                    series.duplicates_dropped == 1 ? "" : "s", line_list(duplicate_lines, series.duplicates_dropped)));
  if (series.bad_rows_dropped > 0) {
    if (series.time.empty())
      throw InputError(
          InputLocation{file, 0, ""},
          fmt::format("no readable rows: all {} rows were skipped; the first: {}", series.bad_rows_dropped, first_bad));
    series.warnings.push_back(fmt::format("{}: skipped {} unreadable row{} (--skip-bad-rows; lines {}); the first: {}",
                                          file, series.bad_rows_dropped, series.bad_rows_dropped == 1 ? "" : "s",
                                          line_list(series.bad_row_lines, series.bad_rows_dropped), first_bad));
  }
  series.h_device_nT.resize(3, static_cast<Eigen::Index>(h.size()));
  for (std::size_t k = 0; k < h.size(); ++k) series.h_device_nT.col(static_cast<Eigen::Index>(k)) = h[k];
  for (std::size_t e = 0; e < extras.size(); ++e) series.extra[extras[e].first] = std::move(extra_values[e]);
  return series;
}

}  // namespace detail

MeasurementSeries read_measurements_csv(const std::string& path, const MeasurementsReadOptions& options) {
  return parse_measurements_csv(read_file_text(path, "measurements file"), path, options);
}

void check_enough_measurements(const MeasurementSeries& all, std::size_t kept, bool interval_given,
                               int free_parameters) {
  const auto enough = [free_parameters](std::size_t n) {
    return n >= 2 && 3 * static_cast<long long>(n) - free_parameters - 3 > 0;
  };
  if (enough(kept)) return;
  const auto count = [](std::size_t n) { return fmt::format("{} measurement{}", n, n == 1 ? "" : "s"); };
  if (interval_given && enough(all.size()))
    throw InputError(InputLocation{all.source, 0, "--from/--to"},
                     fmt::format("only {} of the file's {} ({} .. {}) are in the interval", kept, all.size(),
                                 readable(all.time.front()), readable(all.time.back())));
  if (kept < 2)
    throw InputError(InputLocation{all.source, 0, ""},
                     fmt::format("the file holds only {}; a fit needs a session of many samples", count(all.size())));
  throw InputError(InputLocation{all.source, 0, ""},
                   fmt::format("{} (3N = {} residuals) are too few for {} free parameters and 3 biases; a fit needs a "
                               "session of many samples",
                               count(kept), 3 * kept, free_parameters));
}

std::string format_measurements_csv(const MeasurementSeries& series, int decimals) {
  if (decimals < 0 || decimals > 12) throw InputError(fmt::format("decimals {} is not in 0..12", decimals));
  if (series.h_device_nT.cols() != static_cast<Eigen::Index>(series.time.size()))
    throw InputError(fmt::format("measurement series has {} times but {} field columns", series.time.size(),
                                 series.h_device_nT.cols()));
  // Enough second decimals that every time round-trips exactly: 3, 6 or 9.
  int time_decimals = 3;
  for (const UtcInstant& t : series.time) {
    std::int64_t ns = t.ns_since_2000() % 1'000'000'000LL;
    if (ns < 0) ns += 1'000'000'000LL;
    if (ns % 1000 != 0) time_decimals = 9;
    else if (ns % 1'000'000 != 0 && time_decimals < 6) time_decimals = 6;
  }
  std::string out = "time,h1,h2,h3\n";
  out.reserve(series.time.size() * 60 + 16);
  for (std::size_t k = 0; k < series.time.size(); ++k) {
    if (k > 0 && !(series.time[k - 1] < series.time[k]))
      throw InputError(fmt::format("measurement times must increase: row {} ({}) is not after row {}", k + 1,
                                   readable(series.time[k]), k));
    const auto col = static_cast<Eigen::Index>(k);
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(series.h_device_nT(i, col)))
        throw InputError(fmt::format("measurement row {} has a non-finite h{}", k + 1, i + 1));
    out +=
        fmt::format("{},{:.{}f},{:.{}f},{:.{}f}\n", series.time[k].iso8601(time_decimals), series.h_device_nT(0, col),
                    decimals, series.h_device_nT(1, col), decimals, series.h_device_nT(2, col), decimals);
  }
  return out;
}

void write_measurements_csv(const std::string& path, const MeasurementSeries& series, int decimals) {
  write_file_atomically(path, format_measurements_csv(series, decimals));
}

}  // namespace magrec
