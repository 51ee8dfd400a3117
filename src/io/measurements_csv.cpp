// Measurements CSV (DESIGN.md §4): parser with file:line:column errors, and an atomic writer.
// Times are UTC instants (ns), fields are nT in the device frame D.
#include "magrec/io/measurements_csv.hpp"

#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/text.hpp"

namespace magrec {
namespace {

constexpr std::array<std::string_view, 4> kRequired = {"time", "h1", "h2", "h3"};

// Splits a row at commas; each field trimmed and stripped of one pair of surrounding quotes.
std::vector<std::string_view> split_fields(std::string_view row) {
  std::vector<std::string_view> fields;
  while (true) {
    const std::size_t comma = row.find(',');
    std::string_view f = trim(row.substr(0, comma));
    if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = trim(f.substr(1, f.size() - 2));
    fields.push_back(f);
    if (comma == std::string_view::npos) break;
    row.remove_prefix(comma + 1);
  }
  return fields;
}

// A decimal number: optional sign, digits, optional fraction and exponent; finite; no hex, no nan.
double parse_number(std::string_view text, const InputLocation& where) {
  if (text.empty()) throw InputError(where, "empty value, a number in nT is required");
  std::string_view s = text;
  if (s.front() == '+') {
    s.remove_prefix(1);
    if (s.empty() || s.front() == '-' || s.front() == '+')
      throw InputError(where, fmt::format("cannot read a number from {}", quoted_text(text)));
  }
  for (const char c : s) {
    const bool ok = std::isdigit(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+' || c == 'e' ||
                    c == 'E';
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

}  // namespace

MeasurementSeries parse_measurements_csv(std::string_view text, std::string_view source) {
  MeasurementSeries series;
  series.source = std::string(source);
  const std::string file(source);
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);

  // Lines with their 1-based numbers, CR removed.
  std::vector<std::pair<int, std::string_view>> lines;
  {
    int number = 0;
    std::string_view rest = text;
    while (!rest.empty()) {
      const std::size_t end = rest.find('\n');
      std::string_view l = rest.substr(0, end);
      if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
      ++number;
      if (!is_comment_or_blank(l)) lines.emplace_back(number, l);
      if (end == std::string_view::npos) break;
      rest.remove_prefix(end + 1);
    }
    if (lines.empty())
      throw InputError(InputLocation{file, 0, ""},
                       number == 0 ? "empty file: expected a header line `time,h1,h2,h3` and data rows"
                                   : "no header line: the file has only blank or comment lines");
  }

  // Header.
  const auto [header_line, header_text] = lines.front();
  const std::vector<std::string_view> names = split_fields(header_text);
  std::array<int, 4> index{-1, -1, -1, -1};  // column of time, h1, h2, h3
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (names[c].empty())
      throw InputError(InputLocation{file, header_line, fmt::format("column {}", c + 1)},
                       "empty column name in the header");
    for (std::size_t other = 0; other < c; ++other)
      if (names[other] == names[c])
        throw InputError(InputLocation{file, header_line, std::string(names[c])},
                         fmt::format("column name {} appears twice in the header (columns {} and {})",
                                     quoted_text(names[c]), other + 1, c + 1));
    bool used = false;
    for (std::size_t r = 0; r < kRequired.size(); ++r)
      if (names[c] == kRequired[r]) {
        index[r] = static_cast<int>(c);
        used = true;
      }
    if (!used)
      series.warnings.push_back(fmt::format("{}:{}: column {} ({}) is not used and was ignored", file, header_line,
                                            quoted_text(names[c]), c + 1));
  }
  for (std::size_t r = 0; r < kRequired.size(); ++r) {
    if (index[r] >= 0) continue;
    std::string hint;
    for (const std::string_view n : names)
      if (to_lower(n) == kRequired[r]) hint = fmt::format(" (found {}; names are case-sensitive)", quoted_text(n));
    if (hint.empty() && names.size() == 4 && names[0] != "time" && !std::isalpha(static_cast<unsigned char>(names[0][0])))
      hint = " (the first line looks like data: a header line `time,h1,h2,h3` is required)";
    throw InputError(InputLocation{file, header_line, std::string(kRequired[r])},
                     fmt::format("missing required column {} in the header{}", quoted_text(kRequired[r]), hint));
  }

  // Rows.
  if (lines.size() == 1)
    throw InputError(InputLocation{file, header_line, ""}, "the file has a header but no data rows");
  const std::size_t rows = lines.size() - 1;
  series.time.reserve(rows);
  series.line.reserve(rows);
  series.h_device_nT.resize(3, static_cast<Eigen::Index>(rows));
  for (std::size_t k = 0; k < rows; ++k) {
    const auto [number, row] = lines[k + 1];
    const std::vector<std::string_view> fields = split_fields(row);
    if (fields.size() != names.size())
      throw InputError(InputLocation{file, number, ""},
                       fmt::format("the row has {} fields, the header has {}", fields.size(), names.size()));
    const std::string_view time_text = fields[static_cast<std::size_t>(index[0])];
    UtcInstant t;
    try {
      t = UtcInstant::parse(time_text);
    } catch (const InputError& e) {
      throw InputError(InputLocation{file, number, "time"},
                       fmt::format("cannot read the time {}: {}", quoted_text(time_text), e.description()));
    }
    if (!series.time.empty()) {
      const UtcInstant previous = series.time.back();
      if (t == previous)
        throw InputError(InputLocation{file, number, "time"},
                         fmt::format("duplicate time {} (also on line {})", readable(t), series.line.back()));
      if (t < previous)
        throw InputError(InputLocation{file, number, "time"},
                         fmt::format("time {} is earlier than {} on line {}: times must increase", readable(t),
                                     readable(previous), series.line.back()));
    }
    for (int i = 0; i < 3; ++i) {
      const auto column = static_cast<std::size_t>(index[static_cast<std::size_t>(i) + 1]);
      series.h_device_nT(i, static_cast<Eigen::Index>(k)) =
          parse_number(fields[column], InputLocation{file, number, std::string(kRequired[static_cast<std::size_t>(i) + 1])});
    }
    series.time.push_back(t);
    series.line.push_back(number);
  }
  return series;
}

MeasurementSeries read_measurements_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InputError(InputLocation{path, 0, ""},
                     fmt::format("cannot open the measurements file: {}", std::strerror(errno)));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(InputLocation{path, 0, ""}, "cannot read the measurements file");
  return parse_measurements_csv(buffer.str(), path);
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
    out += fmt::format("{},{:.{}f},{:.{}f},{:.{}f}\n", series.time[k].iso8601(time_decimals), series.h_device_nT(0, col),
                       decimals, series.h_device_nT(1, col), decimals, series.h_device_nT(2, col), decimals);
  }
  return out;
}

void write_measurements_csv(const std::string& path, const MeasurementSeries& series, int decimals) {
  write_file_atomically(path, format_measurements_csv(series, decimals));
}

}  // namespace magrec
