// Calendar arithmetic, ISO-8601 parsing/formatting, Julian dates and decimal years for UtcInstant.
// Proleptic Gregorian calendar; days are counted with the classic era-based civil-day algorithm.
#include "magrec/time/utc_instant.hpp"

#include <cctype>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/core/text.hpp"

namespace magrec {
namespace {

constexpr std::int64_t kNsPerSecond = 1'000'000'000LL;
constexpr double kJulianDateOf2000 = 2451544.5;  // 2000-01-01T00:00:00

// Days since 1970-01-01 of a proleptic Gregorian date.
std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

void civil_from_days(std::int64_t z, int& year, int& month, int& day) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  day = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  month = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  year = static_cast<int>(static_cast<std::int64_t>(yoe) + era * 400 + (month <= 2));
}

const std::int64_t kDays1970To2000 = days_from_civil(2000, 1, 1);

int days_in_month(int year, int month) {
  static constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return month == 2 && is_leap_year(year) ? 29 : kDays[month - 1];
}

std::int64_t midnight_ns(int year, int month, int day) {
  return (days_from_civil(year, static_cast<unsigned>(month), static_cast<unsigned>(day)) - kDays1970To2000) *
         kNanosecondsPerDay;
}

// Narrow reader for the ISO-8601 parser: fixed-width unsigned integers and literal characters.
class Cursor {
 public:
  explicit Cursor(std::string_view s) : s_(s) {}
  bool done() const { return pos_ >= s_.size(); }
  char peek() const { return done() ? '\0' : s_[pos_]; }
  bool accept(char c) {
    if (peek() != c) return false;
    ++pos_;
    return true;
  }
  int digits(int width, const char* what) {
    int value = 0;
    for (int i = 0; i < width; ++i) {
      if (done() || !std::isdigit(static_cast<unsigned char>(s_[pos_])))
        throw InputError(fmt::format("expected {} digits for the {} at character {}", width, what, pos_ + 1));
      value = value * 10 + (s_[pos_++] - '0');
    }
    return value;
  }
  // Fraction digits after a decimal point, rounded to nanoseconds.
  std::int64_t fraction_ns() {
    std::int64_t ns = 0;
    int n = 0;
    bool round_up = false;
    if (done() || !std::isdigit(static_cast<unsigned char>(peek())))
      throw InputError(fmt::format("expected digits after the decimal point at character {}", pos_ + 1));
    while (!done() && std::isdigit(static_cast<unsigned char>(peek()))) {
      const int d = s_[pos_++] - '0';
      if (n < 9) ns = ns * 10 + d;
      else if (n == 9) round_up = d >= 5;
      ++n;
    }
    for (int i = n; i < 9; ++i) ns *= 10;
    return ns + (round_up ? 1 : 0);
  }
  std::size_t position() const { return pos_; }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;
};

// Whole days since 2000-01-01 (floor) and the nanoseconds into that day, for any sign of ns.
std::pair<std::int64_t, std::int64_t> split_days(std::int64_t ns) {
  std::int64_t day_index = ns / kNanosecondsPerDay;
  std::int64_t ns_of_day = ns % kNanosecondsPerDay;
  if (ns_of_day < 0) {
    ns_of_day += kNanosecondsPerDay;
    --day_index;
  }
  return {day_index, ns_of_day};
}

}  // namespace

bool is_leap_year(int year) { return (year % 4 == 0 && year % 100 != 0) || year % 400 == 0; }
int days_in_year(int year) { return is_leap_year(year) ? 366 : 365; }

UtcInstant UtcInstant::from_calendar(int year, int month, int day, int hour, int minute, double second) {
  if (year < 1708 || year > 2291) throw InputError(fmt::format("year {} is outside 1708..2291", year));
  if (month < 1 || month > 12) throw InputError(fmt::format("month {} is not in 1..12", month));
  if (day < 1 || day > days_in_month(year, month))
    throw InputError(fmt::format("day {} does not exist in {:04d}-{:02d}", day, year, month));
  if (hour < 0 || hour > 23) throw InputError(fmt::format("hour {} is not in 0..23", hour));
  if (minute < 0 || minute > 59) throw InputError(fmt::format("minute {} is not in 0..59", minute));
  if (!(second >= 0.0 && second < 60.0))
    throw InputError(fmt::format("second {} is not in [0, 60) (leap seconds are not representable)", second));
  const auto sec_ns = static_cast<std::int64_t>(std::llround(second * 1e9));
  return UtcInstant(midnight_ns(year, month, day) + (hour * 3600LL + minute * 60LL) * kNsPerSecond + sec_ns);
}

UtcInstant UtcInstant::from_year_day(int year, int day_of_year, std::int64_t ns_of_day) {
  if (year < 1708 || year > 2291) throw InputError(fmt::format("year {} is outside 1708..2291", year));
  if (day_of_year < 1 || day_of_year > days_in_year(year))
    throw InputError(fmt::format("day of year {} does not exist in {}{}", day_of_year, year,
                                 day_of_year == 366 ? " (not a leap year)" : ""));
  if (ns_of_day < 0 || ns_of_day >= kNanosecondsPerDay) throw InputError("time of day is outside [0, 1) day");
  return UtcInstant(midnight_ns(year, 1, 1) + (day_of_year - 1) * kNanosecondsPerDay + ns_of_day);
}

UtcInstant UtcInstant::from_julian_date(const JulianDate& jd) {
  const double days = (jd.whole - kJulianDateOf2000) + jd.fraction;
  const double whole_days = std::floor(days);
  const auto ns_of_day = static_cast<std::int64_t>(std::llround((days - whole_days) * 86400e9));
  return UtcInstant(static_cast<std::int64_t>(whole_days) * kNanosecondsPerDay + ns_of_day);
}

UtcInstant UtcInstant::parse(std::string_view text) {
  text = trim(text);
  if (text.empty()) throw InputError("empty time");
  Cursor c(text);
  const int year = c.digits(4, "year");
  if (!c.accept('-')) throw InputError("expected '-' after the year (format YYYY-MM-DDTHH:MM:SS.sssZ)");
  const int month = c.digits(2, "month");
  if (!c.accept('-')) throw InputError("expected '-' after the month (format YYYY-MM-DDTHH:MM:SS.sssZ)");
  const int day = c.digits(2, "day");
  int hour = 0, minute = 0, second = 0;
  std::int64_t frac_ns = 0;
  if (!c.done()) {
    if (!c.accept('T') && !c.accept('t') && !c.accept(' '))
      throw InputError(fmt::format("expected 'T' between date and time at character {}", c.position() + 1));
    hour = c.digits(2, "hour");
    if (!c.accept(':')) throw InputError("expected ':' after the hour");
    minute = c.digits(2, "minute");
    if (c.accept(':')) {
      second = c.digits(2, "second");
      if (c.accept('.') || c.accept(',')) frac_ns = c.fraction_ns();
    }
    if (c.accept('Z') || c.accept('z')) {
    } else if (c.peek() == '+' || c.peek() == '-') {
      const char sign = c.peek();
      c.accept(sign);
      const int oh = c.digits(2, "UTC offset hours");
      c.accept(':');
      const int om = c.digits(2, "UTC offset minutes");
      if (oh != 0 || om != 0)
        throw InputError(fmt::format("UTC offset {}{:02d}:{:02d} given; times must be UTC", sign, oh, om));
    }
  }
  if (!c.done()) throw InputError(fmt::format("unexpected character '{}' at position {}", c.peek(), c.position() + 1));
  if (second == 60) throw InputError("second 60 (a leap second) is not representable");
  const UtcInstant base = from_calendar(year, month, day, hour, minute, static_cast<double>(second));
  return UtcInstant(base.ns_ + frac_ns);
}

CalendarTime UtcInstant::calendar() const {
  const auto [day_index, ns_of_day] = split_days(ns_);
  CalendarTime out;
  civil_from_days(day_index + kDays1970To2000, out.year, out.month, out.day);
  const std::int64_t s = ns_of_day / kNsPerSecond;
  out.hour = static_cast<int>(s / 3600);
  out.minute = static_cast<int>((s / 60) % 60);
  out.second = static_cast<double>(s % 60) + static_cast<double>(ns_of_day % kNsPerSecond) * 1e-9;
  return out;
}

JulianDate UtcInstant::julian_date() const {
  const auto [day_index, ns_of_day] = split_days(ns_);
  return {kJulianDateOf2000 + static_cast<double>(day_index),
          static_cast<double>(ns_of_day) / static_cast<double>(kNanosecondsPerDay)};
}

double UtcInstant::decimal_year() const {
  const int year = calendar().year;
  const std::int64_t start = midnight_ns(year, 1, 1);
  return year + static_cast<double>(ns_ - start) / static_cast<double>(days_in_year(year) * kNanosecondsPerDay);
}

std::string UtcInstant::iso8601(int decimals) const {
  if (decimals < 0) decimals = 0;
  if (decimals > 9) decimals = 9;
  std::int64_t unit = 1;
  for (int i = decimals; i < 9; ++i) unit *= 10;
  // Round to the requested number of decimals first, so 59.9996 s never prints as "60.000".
  std::int64_t rounded = ns_ / unit * unit;
  std::int64_t rem = ns_ - rounded;
  if (rem < 0) {
    rem += unit;
    rounded -= unit;
  }
  if (2 * rem >= unit) rounded += unit;
  const UtcInstant r(rounded);
  const CalendarTime c = r.calendar();
  std::int64_t ns_of_day = rounded % kNanosecondsPerDay;
  if (ns_of_day < 0) ns_of_day += kNanosecondsPerDay;
  const std::int64_t frac = (ns_of_day % kNsPerSecond) / unit;
  std::string out = fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}", c.year, c.month, c.day, c.hour, c.minute,
                                static_cast<int>(c.second));
  if (decimals > 0) out += fmt::format(".{:0{}d}", frac, decimals);
  return out + "Z";
}

UtcInstant UtcInstant::plus_seconds(double seconds) const {
  if (!std::isfinite(seconds) || std::fabs(seconds) > 9.0e9) throw InputError("time shift is not finite or too large");
  return UtcInstant(ns_ + static_cast<std::int64_t>(std::llround(seconds * 1e9)));
}

double UtcInstant::seconds_since(const UtcInstant& earlier) const {
  const std::int64_t d = ns_ - earlier.ns_;
  // Split to keep full precision for long spans.
  const std::int64_t whole = d / kNsPerSecond;
  const std::int64_t rest = d % kNsPerSecond;
  return static_cast<double>(whole) + static_cast<double>(rest) * 1e-9;
}

UtcInstant parse_utc_option(std::string_view text, std::string_view option) {
  try {
    return UtcInstant::parse(text);
  } catch (const InputError& e) {
    throw InputError(InputLocation{"", 0, std::string(option)},
                     fmt::format("cannot read the time {}: {} (expected ISO-8601 UTC, e.g. 2013-05-16T20:30:00Z)",
                                 quoted_text(text), e.description()));
  }
}

}  // namespace magrec
