// UtcInstant against independent facts: published Julian dates, calendar round trips,
// leap-year rules, and parser rejections.
#include <numbers>

#include <gtest/gtest.h>

#include "magrec/core/error.hpp"
#include "magrec/time/sidereal.hpp"
#include "magrec/time/utc_instant.hpp"

using magrec::InputError;
using magrec::UtcInstant;

TEST(UtcInstant, JulianDateOfKnownEpochs) {
  // J2000.0 (as a UTC label) = JD 2451545.0; 1957-10-04T19:28:34 (Sputnik) = JD 2436116.31150.
  auto j2000 = UtcInstant::parse("2000-01-01T12:00:00Z").julian_date();
  EXPECT_DOUBLE_EQ(j2000.whole, 2451544.5);
  EXPECT_DOUBLE_EQ(j2000.fraction, 0.5);
  auto sputnik = UtcInstant::parse("1957-10-04T19:28:34Z").julian_date();
  EXPECT_NEAR(sputnik.value(), 2436116.3115, 1e-5);
  // Vallado Example 3-4: 1996-10-26 14:20:00 UTC -> JD 2450383.09722222.
  EXPECT_NEAR(UtcInstant::parse("1996-10-26T14:20:00Z").julian_date().value(), 2450383.09722222, 1e-8);
}

TEST(UtcInstant, RoundTripIsoAndNanoseconds) {
  auto t = UtcInstant::parse("2013-05-16T20:25:29.123456789Z");
  EXPECT_EQ(t.iso8601(9), "2013-05-16T20:25:29.123456789Z");
  EXPECT_EQ(t.iso8601(3), "2013-05-16T20:25:29.123Z");
  EXPECT_EQ(UtcInstant::parse("2013-05-16T23:59:59.9996Z").iso8601(3), "2013-05-17T00:00:00.000Z");
  EXPECT_EQ(UtcInstant::parse("2013-05-16 20:25:29").iso8601(0), "2013-05-16T20:25:29Z");
  EXPECT_EQ(UtcInstant::parse("1969-12-31T23:59:59.5Z").iso8601(1), "1969-12-31T23:59:59.5Z");
  auto u = t.plus_seconds(86400.0 * 365 + 0.5);
  EXPECT_DOUBLE_EQ(u.seconds_since(t), 86400.0 * 365 + 0.5);
  EXPECT_EQ(UtcInstant::from_julian_date(t.julian_date()).ns_since_2000() / 1000, t.ns_since_2000() / 1000);
}

TEST(UtcInstant, YearDayAndLeapYears) {
  EXPECT_EQ(UtcInstant::from_year_day(2013, 136, magrec::kNanosecondsPerDay / 2).iso8601(0), "2013-05-16T12:00:00Z");
  EXPECT_EQ(UtcInstant::from_year_day(2000, 366, 0).iso8601(0), "2000-12-31T00:00:00Z");
  EXPECT_THROW(UtcInstant::from_year_day(1900, 366, 0), InputError);  // 1900 is not a leap year
  EXPECT_THROW(UtcInstant::from_year_day(2013, 0, 0), InputError);
  EXPECT_NO_THROW(UtcInstant::parse("2024-02-29T00:00:00Z"));
  EXPECT_THROW(UtcInstant::parse("2023-02-29T00:00:00Z"), InputError);
}

TEST(UtcInstant, DecimalYear) {
  EXPECT_DOUBLE_EQ(UtcInstant::parse("2020-01-01T00:00:00Z").decimal_year(), 2020.0);
  EXPECT_DOUBLE_EQ(UtcInstant::parse("2021-07-02T12:00:00Z").decimal_year(), 2021.0 + 182.5 / 365.0);
  EXPECT_DOUBLE_EQ(UtcInstant::parse("2020-07-02T00:00:00Z").decimal_year(), 2020.0 + 183.0 / 366.0);
}

TEST(UtcInstant, RejectsMalformedText) {
  for (const char* bad :
       {"", "2013-5-16T00:00:00Z", "2013-05-16T25:00:00Z", "2013-05-16T00:60:00Z", "2013-05-16T23:59:60Z",
        "2013-05-16T00:00:00+03:00", "2013-05-16T00:00:00Zjunk", "2013-13-01", "abcd-05-16", "2013-05-16T00:00:00.Z"}) {
    EXPECT_THROW(UtcInstant::parse(bad), InputError) << bad;
  }
}

TEST(Sidereal, GmstAgainstVallado) {
  // Vallado, Fundamentals of Astrodynamics, Example 3-5: 1992-08-20 12:14:00 UT1 -> GMST 152.578787886 deg.
  const double gmst = magrec::gmst_iau82_rad(UtcInstant::parse("1992-08-20T12:14:00Z"));
  EXPECT_NEAR(gmst * 180.0 / std::numbers::pi, 152.578787886, 1e-6);
}
