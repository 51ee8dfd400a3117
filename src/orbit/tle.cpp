// Two-line element set parser: splits a text into sets, decodes every column field of the standard
// TLE layout (1-based columns as published by NORAD/Space-Track), verifies checksums and ranges,
// and picks the set nearest a time. Units stay those of the format (deg, rev/day, 1/Earth radii).
#include "magrec/orbit/tle.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/text.hpp"

namespace magrec {
namespace {

constexpr std::size_t kElementLineLength = 69;

bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_blank(char c) { return c == ' ' || c == '\t'; }

std::string_view trim_right(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// One element line being decoded: knows where it is, so every error names file, line and field.
class ElementLine {
 public:
  ElementLine(std::string_view text, int tle_line, std::string_view source, int file_line)
      : text_(text), tle_line_(tle_line), source_(source), file_line_(file_line) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw InputError(InputLocation{std::string(source_), file_line_, field}, what);
  }

  // Columns [first, last], 1-based inclusive, as in the published layout.
  std::string_view columns(int first, int last) const {
    return text_.substr(static_cast<std::size_t>(first - 1), static_cast<std::size_t>(last - first + 1));
  }

  static std::string field_name(int first, int last, std::string_view quantity) {
    if (first == last) return fmt::format("column {} ({})", first, quantity);
    return fmt::format("columns {}-{} ({})", first, last, quantity);
  }

  void expect_blank(int column) const {
    const char c = text_[static_cast<std::size_t>(column - 1)];
    if (c != ' ')
      fail(field_name(column, column, "separator"),
           fmt::format("expected a blank between fields, found {}", quoted_text(std::string_view(&c, 1))));
  }

  // An unsigned integer right-aligned in its columns (leading blanks allowed); all blank gives
  // `blank_value` when `blank_allowed`.
  long integer(int first, int last, std::string_view quantity, bool blank_allowed) const {
    const std::string field = field_name(first, last, quantity);
    const std::string_view s = columns(first, last);
    std::size_t i = 0;
    while (i < s.size() && s[i] == ' ') ++i;
    if (i == s.size()) {
      if (blank_allowed) return 0;
      fail(field, "the field is blank, a number is required");
    }
    long value = 0;
    for (; i < s.size(); ++i) {
      if (!is_digit(s[i])) fail(field, fmt::format("expected digits (right-aligned), found {}", quoted_text(s)));
      value = value * 10 + (s[i] - '0');
    }
    return value;
  }

  // A decimal number with an explicit point, e.g. " 64.8700", "-.00000084", " .00000023".
  // Optional sign ('+', '-'), leading blanks allowed, no exponent.
  double decimal(int first, int last, std::string_view quantity) const {
    const std::string field = field_name(first, last, quantity);
    const std::string_view raw = columns(first, last);
    const std::string_view s = trim(raw);
    if (s.empty()) fail(field, "the field is blank, a number is required");
    std::size_t i = 0;
    bool negative = false;
    if (s[0] == '+' || s[0] == '-') {
      negative = s[0] == '-';
      ++i;
    }
    std::string normalized = "0";
    int digits = 0;
    bool point = false;
    for (; i < s.size(); ++i) {
      if (is_digit(s[i])) {
        ++digits;
        normalized += s[i];
      } else if (s[i] == '.' && !point) {
        point = true;
        normalized += '.';
      } else {
        fail(field,
             fmt::format("expected a decimal number (optional sign, digits, one '.'), found {}", quoted_text(raw)));
      }
    }
    if (digits == 0) fail(field, fmt::format("expected a decimal number, found {}", quoted_text(raw)));
    double value = 0.0;
    const auto result = std::from_chars(normalized.data(), normalized.data() + normalized.size(), value);
    if (result.ec != std::errc() || result.ptr != normalized.data() + normalized.size())
      fail(field, fmt::format("cannot read a number from {}", quoted_text(raw)));
    return negative ? -value : value;
  }

  // The implied-decimal exponential form of n-double-dot and B*: "SMMMMMsE", meaning
  // S0.MMMMM x 10^(sE): " 50000-4" = 0.5e-4, "-11606-4" = -0.11606e-4, " 00000+0" = 0.
  double implied_exponent(int first, int last, std::string_view quantity) const {
    const std::string field = field_name(first, last, quantity);
    const std::string_view s = columns(first, last);  // 8 characters
    const char sign = s[0];
    if (sign != ' ' && sign != '+' && sign != '-')
      fail(field, fmt::format("expected a blank, '+' or '-' as the sign in column {}, found {}", first,
                              quoted_text(s.substr(0, 1))));
    long mantissa = 0;
    for (std::size_t i = 1; i <= 5; ++i) {
      if (!is_digit(s[i]))
        fail(field, fmt::format("expected five mantissa digits in columns {}-{} (implied leading decimal point, "
                                "e.g. ' 12345-4' = 0.12345e-4), found {}",
                                first + 1, first + 5, quoted_text(s)));
      mantissa = mantissa * 10 + (s[i] - '0');
    }
    const char exp_sign = s[6];
    if (exp_sign != '+' && exp_sign != '-' && exp_sign != ' ')
      fail(field, fmt::format("expected '+' or '-' as the exponent sign in column {}, found {}", first + 6,
                              quoted_text(s.substr(6, 1))));
    if (!is_digit(s[7]))
      fail(field,
           fmt::format("expected an exponent digit in column {}, found {}", first + 7, quoted_text(s.substr(7, 1))));
    const int exponent = (exp_sign == '-' ? -1 : 1) * (s[7] - '0');
    const double value = static_cast<double>(mantissa) * 1e-5 * std::pow(10.0, exponent);
    return sign == '-' ? -value : value;
  }

  void check_line_number() const {
    const char c = text_.empty() ? ' ' : text_[0];
    if (c != static_cast<char>('0' + tle_line_))
      fail(field_name(1, 1, "line number"),
           fmt::format("expected line number {}, found {}", tle_line_, quoted_text(std::string_view(&c, 1))));
  }

  void check_length() const {
    if (text_.size() < kElementLineLength) {
      if (text_.size() == kElementLineLength - 1)
        fail(field_name(1, 69, "line length"),
             fmt::format("short line: 68 characters (trailing blanks ignored); the checksum in column 69 is missing"));
      fail(field_name(1, 69, "line length"),
           fmt::format("short line: {} characters (trailing blanks ignored), a TLE line has 69", text_.size()));
    }
  }

  // Columns after 69: must be empty (trailing whitespace is already removed) or, on line 2, the
  // start/stop/step minutes of Vallado's verification file.
  std::optional<TleTestRange> extra_columns() const {
    if (text_.size() <= kElementLineLength) return std::nullopt;
    const std::string field = fmt::format("columns 70-{} (after the element set)", text_.size());
    const std::string_view extra = text_.substr(kElementLineLength);
    if (tle_line_ == 1 || !is_blank(extra[0]))
      fail(field,
           fmt::format("line is {} characters long; only whitespace{} may follow column 69, found {}", text_.size(),
                       tle_line_ == 2 ? " or the verification start/stop/step minutes" : "", quoted_text(trim(extra))));
    double values[3] = {0, 0, 0};
    int count = 0;
    std::string_view rest = trim(extra);
    while (!rest.empty()) {
      std::size_t end = 0;
      while (end < rest.size() && !is_blank(rest[end])) ++end;
      const std::string_view token = rest.substr(0, end);
      double v = 0.0;
      const auto result = std::from_chars(token.data(), token.data() + token.size(), v);
      if (count >= 3 || result.ec != std::errc() || result.ptr != token.data() + token.size() || !std::isfinite(v))
        fail(field, fmt::format("only whitespace or three numbers (verification start, stop, step in minutes) may "
                                "follow column 69, found {}",
                                quoted_text(trim(extra))));
      values[count++] = v;
      rest = trim(rest.substr(end));
    }
    if (count != 3)
      fail(field, fmt::format("expected three numbers (verification start, stop, step in minutes) after column 69, "
                              "found {}",
                              count));
    return TleTestRange{values[0], values[1], values[2]};
  }

  // Returns true when the checksum matches; throws when it does not and `verify`.
  bool check_checksum(bool verify) const {
    const std::string field = field_name(69, 69, "checksum");
    const char c = text_[68];
    if (!is_digit(c))
      fail(field, fmt::format("the checksum must be a digit, found {}", quoted_text(std::string_view(&c, 1))));
    const int expected = tle_checksum(text_);
    const int found = c - '0';
    if (expected != found && verify) fail(field, fmt::format("bad checksum: expected {}, found {}", expected, found));
    return expected == found;
  }

  long catalog_number() const {
    const std::string_view s = columns(3, 7);
    try {
      return decode_catalog_number(s);
    } catch (const InputError& e) {
      fail(field_name(3, 7, "catalogue number"), e.description());
    }
  }

  std::string_view text() const { return text_; }

 private:
  std::string_view text_;
  int tle_line_;
  std::string_view source_;
  int file_line_;
};

void check_range(const ElementLine& line, int first, int last, std::string_view quantity, double value, double lo,
                 double hi, bool hi_inclusive, std::string_view unit) {
  if (value < lo || value > hi || (!hi_inclusive && value == hi))
    line.fail(
        ElementLine::field_name(first, last, quantity),
        fmt::format("{} {}{} is out of range [{}, {}{}", quantity, value, unit, lo, hi, hi_inclusive ? "]" : ")"));
}

// Epoch columns 19-32: two-digit year and day of year with fraction, decoded exactly to ns.
void parse_epoch(const ElementLine& line, Tle& tle) {
  const std::string year_field = ElementLine::field_name(19, 20, "epoch year");
  const std::string_view yy = line.columns(19, 20);
  if (!is_digit(yy[0]) || !is_digit(yy[1]))
    line.fail(year_field, fmt::format("expected a two-digit year, found {}", quoted_text(yy)));
  const int two_digit_year = (yy[0] - '0') * 10 + (yy[1] - '0');
  tle.epoch_year = two_digit_year >= 57 ? 1900 + two_digit_year : 2000 + two_digit_year;

  const std::string day_field = ElementLine::field_name(21, 32, "epoch day of year");
  const std::string_view raw = line.columns(21, 32);
  const std::string_view s = trim(raw);
  const std::size_t point = s.find('.');
  const std::string_view whole = s.substr(0, point);
  const std::string_view fraction = point == std::string_view::npos ? std::string_view{} : s.substr(point + 1);
  // At most 3 digits of day (also keeps the integer below from overflowing on "13136050000000").
  bool ok = !whole.empty() && whole.size() <= 3 && !s.empty() && trim_right(raw).size() == raw.size();
  for (const char c : whole) ok = ok && is_digit(c);
  for (const char c : fraction) ok = ok && is_digit(c);
  if (!ok)
    line.fail(day_field, fmt::format("expected a day of year such as '136.50000000', found {}", quoted_text(raw)));
  int day = 0;
  for (const char c : whole) day = day * 10 + (c - '0');
  // fraction digits f with k <= 11 digits: ns = f * 86400e9 / 10^k, exact in integers since
  // 86400e9 is divisible by 10^k for k <= 13.
  std::int64_t ns_per_unit = kNanosecondsPerDay;
  std::int64_t f = 0;
  for (const char c : fraction) {
    ns_per_unit /= 10;
    f = f * 10 + (c - '0');
  }
  const std::int64_t ns_of_day = f * ns_per_unit;
  if (day < 1 || day > days_in_year(tle.epoch_year))
    line.fail(day_field, fmt::format("day of year {} does not exist in {}{}", day, tle.epoch_year,
                                     day == 366 ? " (not a leap year)" : " (days are 1..365, or 366 in leap years)"));
  try {
    tle.epoch = UtcInstant::from_year_day(tle.epoch_year, day, ns_of_day);
  } catch (const InputError& e) {
    line.fail(day_field, e.description());
  }
  std::string normalized(s);
  if (normalized.back() == '.') normalized += '0';
  std::from_chars(normalized.data(), normalized.data() + normalized.size(), tle.epoch_day);
}

void parse_line1(const ElementLine& line, Tle& tle, bool verify) {
  line.check_line_number();
  line.check_length();
  line.extra_columns();
  for (const int column : {2, 9, 18, 33, 44, 53, 62, 64}) line.expect_blank(column);
  tle.checksums_ok = line.check_checksum(verify) && tle.checksums_ok;
  tle.catalog_number = std::string(trim(line.columns(3, 7)));
  tle.satnum = line.catalog_number();
  const char classification = line.columns(8, 8)[0];
  if (classification == ' ') {
    tle.classification = 'U';
  } else if (classification == 'U' || classification == 'C' || classification == 'S') {
    tle.classification = classification;
  } else {
    line.fail(ElementLine::field_name(8, 8, "classification"),
              fmt::format("expected U, C or S, found {}", quoted_text(line.columns(8, 8))));
  }
  const std::string_view designator = line.columns(10, 17);
  for (const char c : designator)
    if (c < 0x20 || c >= 0x7f)
      line.fail(ElementLine::field_name(10, 17, "international designator"),
                fmt::format("unprintable character in {}", quoted_text(designator)));
  tle.international_designator = std::string(trim(designator));
  parse_epoch(line, tle);
  tle.ndot_rev_per_day2 = line.decimal(34, 43, "first derivative of mean motion");
  tle.nddot_rev_per_day3 = line.implied_exponent(45, 52, "second derivative of mean motion");
  tle.bstar_per_earth_radius = line.implied_exponent(54, 61, "B* drag term");
  const char ephemeris = line.columns(63, 63)[0];
  if (ephemeris == ' ') tle.ephemeris_type = 0;
  else if (is_digit(ephemeris)) tle.ephemeris_type = ephemeris - '0';
  else
    line.fail(ElementLine::field_name(63, 63, "ephemeris type"),
              fmt::format("expected a digit or a blank, found {}", quoted_text(line.columns(63, 63))));
  tle.element_set_number = static_cast<int>(line.integer(65, 68, "element set number", true));
}

void parse_line2(const ElementLine& line, Tle& tle, bool verify) {
  line.check_line_number();
  line.check_length();
  tle.test_range = line.extra_columns();
  for (const int column : {2, 8, 17, 26, 34, 43, 52}) line.expect_blank(column);
  tle.checksums_ok = line.check_checksum(verify) && tle.checksums_ok;
  const long satnum2 = line.catalog_number();
  if (satnum2 != tle.satnum)
    line.fail(ElementLine::field_name(3, 7, "catalogue number"),
              fmt::format("catalogue number {} on line 2 does not match {} on line 1",
                          quoted_text(trim(line.columns(3, 7))), quoted_text(tle.catalog_number)));

  tle.inclination_deg = line.decimal(9, 16, "inclination");
  check_range(line, 9, 16, "inclination", tle.inclination_deg, 0.0, 180.0, true, " deg");
  tle.raan_deg = line.decimal(18, 25, "right ascension of the ascending node");
  check_range(line, 18, 25, "right ascension of the ascending node", tle.raan_deg, 0.0, 360.0, true, " deg");

  const std::string ecc_field = ElementLine::field_name(27, 33, "eccentricity");
  const std::string_view ecc = line.columns(27, 33);
  long ecc_digits = 0;
  for (const char c : ecc) {
    if (!is_digit(c))
      line.fail(ecc_field, fmt::format("expected seven digits with an implied leading decimal point "
                                       "(e.g. '0009000' = 0.0009), found {}",
                                       quoted_text(ecc)));
    ecc_digits = ecc_digits * 10 + (c - '0');
  }
  tle.eccentricity = static_cast<double>(ecc_digits) * 1e-7;
  check_range(line, 27, 33, "eccentricity", tle.eccentricity, 0.0, 1.0, false, "");

  tle.arg_perigee_deg = line.decimal(35, 42, "argument of perigee");
  check_range(line, 35, 42, "argument of perigee", tle.arg_perigee_deg, 0.0, 360.0, true, " deg");
  tle.mean_anomaly_deg = line.decimal(44, 51, "mean anomaly");
  check_range(line, 44, 51, "mean anomaly", tle.mean_anomaly_deg, 0.0, 360.0, true, " deg");
  tle.mean_motion_rev_per_day = line.decimal(53, 63, "mean motion");
  if (!(tle.mean_motion_rev_per_day > 0.0))
    line.fail(ElementLine::field_name(53, 63, "mean motion"),
              fmt::format("mean motion {} rev/day must be positive", tle.mean_motion_rev_per_day));
  tle.revolution_number = line.integer(64, 68, "revolution number", true);
}

// Splits a text into lines, dropping a UTF-8 BOM and the '\r' of CRLF endings.
std::vector<std::string_view> split_lines(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<std::string_view> lines;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

bool is_skippable(std::string_view line) {
  const std::string_view t = trim(line);
  return t.empty() || t.front() == '#';
}

bool starts_element_line(std::string_view line, char number) {
  return line.size() >= 2 && line[0] == number && line[1] == ' ';
}

// A line that is shaped like an element line (digit, blank, long) but is neither line 1 nor 2.
bool looks_like_element_line(std::string_view line) {
  return trim_right(line).size() >= 60 && is_digit(line[0]) && line[0] != '0' && line[1] == ' ';
}

}  // namespace

int tle_checksum(std::string_view line) {
  int sum = 0;
  for (std::size_t i = 0; i < line.size() && i < 68; ++i) {
    if (is_digit(line[i])) sum += line[i] - '0';
    else if (line[i] == '-') sum += 1;
  }
  return sum % 10;
}

long decode_catalog_number(std::string_view field) {
  if (field.size() != 5)
    throw InputError(fmt::format("a catalogue number has 5 columns, found {}", quoted_text(field)));
  static constexpr std::string_view kAlpha5Letters = "ABCDEFGHJKLMNPQRSTUVWXYZ";  // no I, no O
  std::size_t i = 0;
  long value = 0;
  const char first = field[0];
  if (first >= 'A' && first <= 'Z') {
    const std::size_t index = kAlpha5Letters.find(first);
    if (index == std::string_view::npos)
      throw InputError(
          fmt::format("Alpha-5 catalogue numbers do not use the letter {} (I and O are excluded), found {}", first,
                      quoted_text(field)));
    value = static_cast<long>(10 + index);
    i = 1;
  } else {
    while (i < field.size() && field[i] == ' ') ++i;
    if (i == field.size()) throw InputError("the catalogue number is blank");
  }
  for (; i < field.size(); ++i) {
    if (!is_digit(field[i]))
      throw InputError(
          fmt::format("expected five digits or an Alpha-5 number such as 'A0001', found {}", quoted_text(field)));
    value = value * 10 + (field[i] - '0');
  }
  return value;
}

Tle parse_tle(std::string_view line1, std::string_view line2, std::string_view source, int first_line_number,
              std::string_view name, const TleParseOptions& options) {
  if (!line1.empty() && line1.back() == '\n') line1.remove_suffix(1);
  if (!line2.empty() && line2.back() == '\n') line2.remove_suffix(1);
  line1 = trim_right(line1);
  line2 = trim_right(line2);
  Tle tle;
  tle.source = std::string(source);
  tle.line_number = first_line_number;
  tle.name = std::string(trim(name));
  tle.line1 = std::string(line1);
  tle.line2 = std::string(line2);
  parse_line1(ElementLine(line1, 1, source, first_line_number), tle, options.verify_checksums);
  parse_line2(ElementLine(line2, 2, source, first_line_number + 1), tle, options.verify_checksums);
  return tle;
}

std::vector<Tle> parse_tle_text(std::string_view text, std::string_view source, const TleParseOptions& options) {
  const std::vector<std::string_view> lines = split_lines(text);
  const std::string source_name(source);
  auto fail = [&](int line, const std::string& field, const std::string& what) -> void {
    throw InputError(InputLocation{source_name, line, field}, what);
  };
  std::vector<Tle> sets;
  std::size_t i = 0;
  const std::size_t n = lines.size();
  while (i < n) {
    if (is_skippable(lines[i])) {
      ++i;
      continue;
    }
    std::string_view name;
    int name_line = 0;
    const auto line_no = [](std::size_t index) { return static_cast<int>(index + 1); };
    if (starts_element_line(lines[i], '2'))
      fail(line_no(i), "column 1 (line number)", "found line 2 without a preceding line 1");
    if (!starts_element_line(lines[i], '1')) {
      if (looks_like_element_line(lines[i]))
        fail(line_no(i), "column 1 (line number)",
             fmt::format("expected line number 1, found {}", quoted_text(lines[i].substr(0, 1))));
      // A title line.
      name = trim(lines[i]);
      if (name.size() >= 2 && name[0] == '0' && name[1] == ' ') name = trim(name.substr(2));
      else if (name == "0") name = {};
      name_line = line_no(i);
      ++i;
      if (i >= n)
        fail(
            name_line, "",
            fmt::format("the file ends after the title line {}; element lines 1 and 2 are missing", quoted_text(name)));
      if (!starts_element_line(lines[i], '1')) {
        if (starts_element_line(lines[i], '2') || looks_like_element_line(lines[i]))
          fail(line_no(i), "column 1 (line number)",
               fmt::format("expected line number 1 after the title line {}, found {}", quoted_text(name),
                           quoted_text(lines[i].substr(0, 1))));
        fail(line_no(i), "",
             fmt::format("expected element line 1 after the title line {} (line {}), found {}", quoted_text(name),
                         name_line, quoted_text(trim(lines[i]).substr(0, 40))));
      }
    }
    const std::size_t l1 = i;
    if (l1 + 1 >= n || trim(lines[l1 + 1]).empty())
      fail(line_no(std::min(l1 + 1, n - 1)), "",
           fmt::format("missing line 2 after line 1 (line {}) of catalogue number {}", line_no(l1),
                       lines[l1].size() >= 7 ? quoted_text(trim(lines[l1].substr(2, 5))) : std::string("?")));
    if (!starts_element_line(lines[l1 + 1], '2'))
      fail(line_no(l1 + 1), "column 1 (line number)",
           fmt::format("expected line number 2 after line 1 (line {}), found {}", line_no(l1),
                       quoted_text(lines[l1 + 1].substr(0, 1))));
    sets.push_back(parse_tle(lines[l1], lines[l1 + 1], source, line_no(l1), name, options));
    i = l1 + 2;
  }
  if (sets.empty()) {
    if (lines.empty() || std::all_of(lines.begin(), lines.end(), [](std::string_view l) { return trim(l).empty(); }))
      throw InputError(InputLocation{source_name, 0, ""}, "empty input: no two-line element set found");
    throw InputError(InputLocation{source_name, 0, ""}, "no two-line element set found (only comment lines)");
  }
  return sets;
}

std::vector<Tle> read_tle_file(const std::string& path, const TleParseOptions& options) {
  return parse_tle_text(read_file_text(path, "TLE file"), path, options);
}

std::vector<Tle> select_tle_object(const std::vector<Tle>& sets, const TleSelector& selector, std::string_view source) {
  const std::string src(source);
  // The objects of the file in order of first appearance: catalogue number, name, count.
  struct Object {
    long number;
    std::string name;
    std::size_t count;
  };
  std::vector<Object> objects;
  for (const Tle& s : sets) {
    auto it = std::find_if(objects.begin(), objects.end(), [&](const Object& o) { return o.number == s.satnum; });
    if (it == objects.end()) objects.push_back({s.satnum, s.name, 1});
    else ++it->count;
  }
  const auto list = [&] {
    std::string text;
    for (std::size_t k = 0; k < objects.size() && k < 12; ++k)
      text += fmt::format("{}{}{}{} ({} set{})", k ? "; " : "", objects[k].number, objects[k].name.empty() ? "" : " ",
                          objects[k].name, objects[k].count, objects[k].count == 1 ? "" : "s");
    if (objects.size() > 12) text += fmt::format("; ... ({} objects)", objects.size());
    return text;
  };
  const std::string wanted = to_lower(trim(selector.name));
  std::vector<Tle> chosen;
  for (const Tle& s : sets) {
    if (selector.norad && s.satnum != *selector.norad) continue;
    if (!wanted.empty() && to_lower(trim(s.name)).find(wanted) == std::string::npos) continue;
    chosen.push_back(s);
  }
  const bool selecting = selector.norad.has_value() || !wanted.empty();
  if (chosen.empty()) {
    const std::string what = selector.norad ? fmt::format("catalogue number {}", *selector.norad) : std::string();
    const std::string named = wanted.empty() ? std::string() : fmt::format("name {}", quoted_text(selector.name));
    throw InputError(InputLocation{src, 0, selector.norad ? "--norad" : "--name"},
                     fmt::format("no element set with {}{}{}; the file holds: {}", what,
                                 !what.empty() && !named.empty() ? " and " : "", named, list()));
  }
  const long first = chosen.front().satnum;
  const bool one_object = std::all_of(chosen.begin(), chosen.end(), [&](const Tle& s) { return s.satnum == first; });
  if (!one_object)
    throw InputError(
        InputLocation{src, 0, selecting ? "--name" : ""},
        fmt::format("the file holds element sets of {} objects: {}; choose one with --norad N or --name TEXT",
                    objects.size(), list()));
  return chosen;
}

void check_tle_epoch_near(const Tle& tle, const UtcInstant& t, double max_days) {
  const double age_days = std::abs(t.seconds_since(tle.epoch)) / 86400.0;
  if (age_days > max_days)
    throw InputError(InputLocation{tle.source, tle.line_number, "epoch"},
                     fmt::format("the nearest element set (epoch {}) is {:.1f} days from the session ({}); SGP4 is not "
                                 "meaningful that far (get elements within a few days)",
                                 tle.epoch.iso8601(3), age_days, t.iso8601(0)));
}

const Tle& nearest_tle(const std::vector<Tle>& sets, const UtcInstant& t) {
  if (sets.empty()) throw InputError("no TLE set to choose from");
  const Tle* best = &sets.front();
  auto distance_ns = [&](const Tle& s) {
    const std::int64_t d = s.epoch.ns_since_2000() - t.ns_since_2000();
    return d < 0 ? -d : d;
  };
  for (const Tle& s : sets) {
    const std::int64_t d = distance_ns(s);
    const std::int64_t best_d = distance_ns(*best);
    if (d < best_d || (d == best_d && s.epoch > best->epoch)) best = &s;
  }
  return *best;
}

}  // namespace magrec
