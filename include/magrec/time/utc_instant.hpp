// UtcInstant: a moment in UTC with 1 ns resolution, and its calendar, Julian-date and
// decimal-year forms.
//
// The scale is UTC counted in uniform 86 400-s days (as SGP4, TLE epochs and telemetry time tags
// count it): a leap second itself (23:59:60) cannot be represented and is rejected by the parser.
// Storage is a signed 64-bit count of nanoseconds since 2000-01-01T00:00:00Z, which covers the
// years 1708-2292 exactly.
#pragma once

#include <compare>
#include <cstdint>
#include <string>
#include <string_view>

namespace magrec {

// A Julian date split in two doubles so that no precision is lost: `whole` is an integer plus 0.5
// (the preceding midnight), `fraction` in [0, 1) is the part of the day since that midnight.
struct JulianDate {
  double whole = 0.0;
  double fraction = 0.0;
  double value() const { return whole + fraction; }
};

// Broken-down UTC time.
struct CalendarTime {
  int year = 2000, month = 1, day = 1, hour = 0, minute = 0;
  double second = 0.0;  // [0, 60)
};

class UtcInstant {
 public:
  constexpr UtcInstant() = default;

  static constexpr UtcInstant from_ns_since_2000(std::int64_t ns) { return UtcInstant(ns); }
  // Throws InputError when a field is out of range (month 13, day 31 in April, second 60, ...).
  static UtcInstant from_calendar(int year, int month, int day, int hour, int minute, double second);
  // Day of year as in TLE epochs: day 1 is 1 January, so day 1.5 is 1 January 12:00.
  // `ns_of_day` is added to midnight of `day_of_year`; day 366 is valid in leap years only.
  static UtcInstant from_year_day(int year, int day_of_year, std::int64_t ns_of_day);
  static UtcInstant from_julian_date(const JulianDate& jd);
  // ISO-8601 UTC: `YYYY-MM-DDTHH:MM:SS[.fraction][Z|+00:00]`, `T` or a space between date and
  // time, or a date alone (midnight). The fraction may have any number of digits and is rounded
  // to the nearest nanosecond. Throws InputError (no location) with the reason.
  static UtcInstant parse(std::string_view text);

  std::int64_t ns_since_2000() const { return ns_; }
  CalendarTime calendar() const;
  JulianDate julian_date() const;
  // year + (seconds since 1 January 00:00 of that year) / (seconds in that year).
  double decimal_year() const;
  // `2013-05-16T20:25:29.000Z` with `decimals` digits of second fraction (0..9).
  std::string iso8601(int decimals = 3) const;

  // Shift by a number of seconds, rounded to the nearest nanosecond.
  UtcInstant plus_seconds(double seconds) const;
  // Seconds from `earlier` to this instant (exact to double rounding of the ns difference).
  double seconds_since(const UtcInstant& earlier) const;

  friend auto operator<=>(const UtcInstant&, const UtcInstant&) = default;

 private:
  explicit constexpr UtcInstant(std::int64_t ns) : ns_(ns) {}
  std::int64_t ns_ = 0;
};

inline constexpr std::int64_t kNanosecondsPerDay = 86'400'000'000'000LL;

// UtcInstant::parse for a command-line option: InputError with field `option` (e.g. "--from")
// and the format expected.
UtcInstant parse_utc_option(std::string_view text, std::string_view option);

bool is_leap_year(int year);
int days_in_year(int year);

}  // namespace magrec
