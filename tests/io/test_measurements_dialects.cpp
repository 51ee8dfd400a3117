// Tests of the telemetry dialects of the measurements reader (measurements_csv.hpp): separators,
// header aliases and unit suffixes, the column map, --units, ISO basic / year-day / Unix times,
// CR-only line ends, dropped duplicates, --skip-bad-rows, extra columns, and the real SUCHAI-3
// file read with options only. Expected values are written by hand from the calendar (day 136
// of 2013 is 16 May; Unix 1693838903 is the dataset's own `utc` column 2023-09-04T14:48:23Z) and
// the unit definitions (1 mG = 100 nT, 1 G = 1e5 nT, 1 uT = 1e3 nT, 1 T = 1e9 nT).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "magrec/core/error.hpp"
#include "magrec/io/measurements_csv.hpp"

namespace magrec {
namespace {

// A function, not a namespace-scope constant: from_calendar uses the library's leap-second table,
// whose static initialisation is not ordered before this file's.
UtcInstant t0() { return UtcInstant::from_calendar(2013, 5, 16, 20, 25, 29.0); }

// The error text of parsing `text`, or "" when it parses.
std::string error_of(const std::string& text, const MeasurementsReadOptions& options = {}) {
  try {
    (void)parse_measurements_csv(text, "d.csv", options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void expect_two_rows(const MeasurementSeries& s, double scale_to_nT) {
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.time[0], t0());
  EXPECT_EQ(s.time[1], t0().plus_seconds(1.0));
  EXPECT_DOUBLE_EQ(s.h_device_nT(0, 0), 1.5 * scale_to_nT);
  EXPECT_DOUBLE_EQ(s.h_device_nT(1, 0), -2.0 * scale_to_nT);
  EXPECT_DOUBLE_EQ(s.h_device_nT(2, 0), 3.0 * scale_to_nT);
  EXPECT_DOUBLE_EQ(s.h_device_nT(0, 1), 4.0 * scale_to_nT);
  EXPECT_DOUBLE_EQ(s.h_device_nT(1, 1), 5.0 * scale_to_nT);
  EXPECT_DOUBLE_EQ(s.h_device_nT(2, 1), -6.25 * scale_to_nT);
}

TEST(MeasurementsDialects, SeparatorsAndLineEnds) {
  const std::vector<std::pair<const char*, std::string>> files = {
      {"semicolon", "time;h1;h2;h3\n2013-05-16T20:25:29Z;1.5;-2;3\n2013-05-16T20:25:30Z;4;5;-6.25\n"},
      {"semicolon, decimal comma", "time;h1;h2;h3\n2013-05-16T20:25:29Z;1,5;-2;3\n2013-05-16T20:25:30Z;4;5;-6,25\n"},
      {"tab", "time\th1\th2\th3\n2013-05-16T20:25:29Z\t1.5\t-2\t3\n2013-05-16T20:25:30Z\t4\t5\t-6.25\n"},
      {"blanks", "  time   h1 h2\th3\n2013-05-16T20:25:29Z  1.5 -2   3\n 2013-05-16T20:25:30Z 4 5 -6.25  \n"},
      {"CR only", "time,h1,h2,h3\r2013-05-16T20:25:29Z,1.5,-2,3\r2013-05-16T20:25:30Z,4,5,-6.25\r"},
      {"CRLF, no final end", "time,h1,h2,h3\r\n2013-05-16T20:25:29Z,1.5,-2,3\r\n2013-05-16T20:25:30Z,4,5,-6.25"},
  };
  for (const auto& [label, text] : files) {
    SCOPED_TRACE(label);
    const MeasurementSeries s = parse_measurements_csv(text, "d.csv");
    expect_two_rows(s, 1.0);
    EXPECT_EQ(s.line, (std::vector<int>{2, 3}));
  }
}

TEST(MeasurementsDialects, AliasesUnitSuffixesAndUnitsOption) {
  const std::string rows = "2013-05-16T20:25:29Z,1.5,-2,3\n2013-05-16T20:25:30Z,4,5,-6.25\n";
  expect_two_rows(parse_measurements_csv("time,Bx,By,Bz\n" + rows, "d.csv"), 1.0);
  expect_two_rows(parse_measurements_csv("TIME,H1,H2,H3\n" + rows, "d.csv"), 1.0);
  expect_two_rows(parse_measurements_csv("UTC,mag_x,mag_y,mag_z\n" + rows, "d.csv"), 1.0);
  expect_two_rows(parse_measurements_csv("time,h1 [nT],h2 [nT],h3 [nT]\n" + rows, "d.csv"), 1.0);
  expect_two_rows(parse_measurements_csv("time,h1 [uT],h2 [uT],h3 [uT]\n" + rows, "d.csv"), 1e3);
  expect_two_rows(parse_measurements_csv("time,Bx (mG),By (mG),Bz (mG)\n" + rows, "d.csv"), 100.0);
  expect_two_rows(parse_measurements_csv("time h1 [G] h2 [G] h3 [G]\n2013-05-16T20:25:29Z 1.5 -2 3\n"
                                         "2013-05-16T20:25:30Z 4 5 -6.25\n",
                                         "d.csv"),
                  1e5);
  MeasurementsReadOptions tesla;
  tesla.unit = "T";
  expect_two_rows(parse_measurements_csv("time,h1,h2,h3\n" + rows, "d.csv", tesla), 1e9);
  MeasurementsReadOptions milligauss;
  milligauss.unit = "mG";
  expect_two_rows(parse_measurements_csv("time,h1 [mG],h2,h3\n" + rows, "d.csv", milligauss), 100.0);
  // A header unit that disagrees with --units, an unknown unit, two columns for one role.
  const std::string conflict = error_of("time,h1 [nT],h2,h3\n" + rows, milligauss);
  EXPECT_NE(conflict.find("d.csv:1"), std::string::npos) << conflict;
  EXPECT_NE(conflict.find("--units says 'mG'"), std::string::npos) << conflict;
  const std::string unknown = error_of("time,h1 [counts],h2,h3\n" + rows);
  EXPECT_NE(unknown.find("unknown field unit 'counts'"), std::string::npos) << unknown;
  MeasurementsReadOptions bad_unit;
  bad_unit.unit = "gauss";
  EXPECT_NE(error_of("time,h1,h2,h3\n" + rows, bad_unit).find("unknown field unit 'gauss'"), std::string::npos);
  const std::string twice = error_of("time,utc,h1,h2,h3\n" + rows);
  EXPECT_NE(twice.find("could both be time"), std::string::npos) << twice;
  EXPECT_NE(twice.find("--columns time=NAME"), std::string::npos) << twice;
}

TEST(MeasurementsDialects, ColumnMapAndItsErrors) {
  MeasurementsReadOptions o;
  o.columns = parse_column_map("time=Epoch, h1=X, h2=Y ,h3=z");
  const MeasurementSeries s = parse_measurements_csv(
      "z,flag,Y,X,epoch\n3,0,-2,1.5,2013-05-16T20:25:29Z\n-6.25,1,5,4,2013-05-16T20:25:30Z\n", "d.csv", o);
  expect_two_rows(s, 1.0);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("'flag' (2) is not used"), std::string::npos) << s.warnings[0];
  o.columns = parse_column_map("time=utc");
  const std::string missing = error_of("a,b,c\n1,2,3\n", o);
  EXPECT_NE(missing.find("--columns maps time to 'utc', but the header has columns a,b,c"), std::string::npos)
      << missing;
  const std::string no_time = error_of("a,h1,h2,h3\n1,2,3,4\n");
  EXPECT_NE(no_time.find("header has columns a,h1,h2,h3"), std::string::npos) << no_time;
  EXPECT_NE(no_time.find("no time column: use --columns time=NAME"), std::string::npos) << no_time;
  const auto map_error = [](const std::string& text) {
    try {
      (void)parse_column_map(text);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(map_error("time=a,time=b").find("given twice"), std::string::npos);
  EXPECT_NE(map_error("h4=a").find("unknown role 'h4'"), std::string::npos);
  EXPECT_NE(map_error("h1").find("is not ROLE=NAME"), std::string::npos);
  EXPECT_NE(map_error("h1=").find("no column name"), std::string::npos);
  EXPECT_NE(map_error(" , ").find("empty column map"), std::string::npos);
}

TEST(MeasurementsDialects, TimeFormats) {
  const UtcInstant t = UtcInstant::from_calendar(2013, 5, 16, 20, 25, 29.0);
  EXPECT_EQ(parse_measurement_time("20130516T202529Z", TimeFormat::kIso), t);
  EXPECT_EQ(parse_measurement_time("20130516T202529.25", TimeFormat::kIso), t.plus_seconds(0.25));
  EXPECT_EQ(parse_measurement_time("20130516T2025Z", TimeFormat::kIso), t.plus_seconds(-29.0));
  EXPECT_EQ(parse_measurement_time("20130516", TimeFormat::kIso), UtcInstant::from_calendar(2013, 5, 16, 0, 0, 0.0));
  EXPECT_EQ(parse_measurement_time("2013-136T20:25:29Z", TimeFormat::kIso), t);
  EXPECT_EQ(parse_measurement_time("2012-366T00:00:00.5Z", TimeFormat::kIso),
            UtcInstant::from_calendar(2012, 12, 31, 0, 0, 0.5));
  EXPECT_EQ(parse_measurement_time("2013-05-16T20:25:29Z", TimeFormat::kIso), t);
  // Unix seconds: 1693838903 is 2023-09-04T14:48:23Z (the SUCHAI-3 file's own utc column);
  // 0 is 1970-01-01; fractions are exact to the nanosecond.
  EXPECT_EQ(parse_measurement_time("1693838903", TimeFormat::kUnix),
            UtcInstant::from_calendar(2023, 9, 4, 14, 48, 23.0));
  EXPECT_EQ(parse_measurement_time("0", TimeFormat::kUnix), UtcInstant::from_calendar(1970, 1, 1, 0, 0, 0.0));
  EXPECT_EQ(parse_measurement_time("1693838903.000000001", TimeFormat::kUnix).ns_since_2000() -
                UtcInstant::from_calendar(2023, 9, 4, 14, 48, 23.0).ns_since_2000(),
            1);
  EXPECT_EQ(parse_measurement_time("-1.5", TimeFormat::kUnix), UtcInstant::from_calendar(1969, 12, 31, 23, 59, 58.5));
  const auto time_error = [](const std::string& text, TimeFormat f) {
    try {
      (void)parse_measurement_time(text, f);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(time_error("1693838903", TimeFormat::kIso).find("use --time-format unix"), std::string::npos);
  EXPECT_NE(time_error("2013-366T00:00:00Z", TimeFormat::kIso).find("not a leap year"), std::string::npos);
  EXPECT_NE(time_error("2013-000T00:00:00Z", TimeFormat::kIso).find("day of year 0"), std::string::npos);
  EXPECT_NE(time_error("1e9", TimeFormat::kUnix).find("not Unix seconds"), std::string::npos);
  EXPECT_NE(time_error("99999999999999", TimeFormat::kUnix).find("outside the years"), std::string::npos);
  EXPECT_NE(time_error("20130516T2", TimeFormat::kIso).find("basic"), std::string::npos);
  EXPECT_EQ(parse_time_format("UNIX"), TimeFormat::kUnix);
  EXPECT_THROW((void)parse_time_format("gps"), InputError);
}

TEST(MeasurementsDialects, DuplicatesAreDroppedConflictsRefused) {
  const std::string a = "2013-05-16T20:25:29Z,1.5,-2,3\n", b = "2013-05-16T20:25:30Z,4,5,-6.25\n";
  // A repeated row, and a replayed block (rows out of order but identical to earlier ones).
  const MeasurementSeries s = parse_measurements_csv("time,h1,h2,h3\n" + a + a + b + a + b, "d.csv");
  expect_two_rows(s, 1.0);
  EXPECT_EQ(s.duplicates_dropped, 3u);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("dropped 3 duplicated rows"), std::string::npos) << s.warnings[0];
  EXPECT_NE(s.warnings[0].find("lines 3, 5, 6"), std::string::npos) << s.warnings[0];
  const std::string conflict = error_of("time,h1,h2,h3\n" + a + b + "2013-05-16T20:25:29Z,1.5,-2,3.1\n");
  EXPECT_NE(conflict.find("d.csv:4: time: duplicate time"), std::string::npos) << conflict;
  EXPECT_NE(conflict.find("different values"), std::string::npos) << conflict;
}

TEST(MeasurementsDialects, SkipBadRowsCountsAndNamesLines) {
  std::string text = "time,h1,h2,h3\n";
  for (int k = 0; k < 20; ++k) {
    const std::string t = t0().plus_seconds(k).iso8601(0);
    if (k == 3) text += t + ",1,2\n";             // short row
    else if (k == 7) text += t + ",1,x,3\n";      // bad number
    else if (k == 11) text += "garbage,1,2,3\n";  // bad time
    else text += t + ",1,2,3\n";
  }
  EXPECT_NE(error_of(text).find("d.csv:5"), std::string::npos);  // strict by default
  MeasurementsReadOptions o;
  o.skip_bad_rows = true;
  const MeasurementSeries s = parse_measurements_csv(text, "d.csv", o);
  EXPECT_EQ(s.size(), 17u);
  EXPECT_EQ(s.bad_rows_dropped, 3u);
  EXPECT_EQ(s.bad_row_lines, (std::vector<int>{5, 9, 13}));
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("skipped 3 unreadable rows"), std::string::npos) << s.warnings[0];
  EXPECT_NE(s.warnings[0].find("lines 5, 9, 13"), std::string::npos) << s.warnings[0];
  EXPECT_NE(error_of("time,h1,h2,h3\nx,1,2,3\n", o).find("no readable rows"), std::string::npos);
}

TEST(MeasurementsDialects, ExtraColumnsAreReturnedByName) {
  MeasurementsReadOptions o;
  o.extra_columns = {"sun2", "Temp"};
  const MeasurementSeries s = parse_measurements_csv(
      "time,h1,h2,h3,temp,sun2\n2013-05-16T20:25:29Z,1.5,-2,3,20.5,331\n2013-05-16T20:25:30Z,4,5,-6.25,21,0\n", "d.csv",
      o);
  expect_two_rows(s, 1.0);
  EXPECT_TRUE(s.warnings.empty());
  ASSERT_EQ(s.extra.count("sun2"), 1u);
  EXPECT_EQ(s.extra.at("sun2"), (std::vector<double>{331.0, 0.0}));
  EXPECT_EQ(s.extra.at("Temp"), (std::vector<double>{20.5, 21.0}));
  o.extra_columns = {"sun9"};
  EXPECT_NE(error_of("time,h1,h2,h3\n2013-05-16T20:25:29Z,1,2,3\n", o).find("no column 'sun9'"), std::string::npos);
}

TEST(MeasurementsDialects, TooFewMeasurementsNamesTheFileOrTheInterval) {
  MeasurementSeries all = parse_measurements_csv("time,h1,h2,h3\n2013-05-16T20:25:29Z,1,2,3\n", "one.csv");
  const auto message = [](const MeasurementSeries& m, std::size_t kept, bool interval, int free) {
    try {
      check_enough_measurements(m, kept, interval, free);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(all, 1, true, 14).find("one.csv: the file holds"), std::string::npos);
  EXPECT_EQ(message(all, 1, true, 14).find("--from"), std::string::npos);
  std::string text = "time,h1,h2,h3\n";
  for (int k = 0; k < 10; ++k) text += t0().plus_seconds(k).iso8601(0) + ",1,2,3\n";
  all = parse_measurements_csv(text, "ten.csv");
  EXPECT_NE(message(all, 1, true, 14).find("--from/--to"), std::string::npos);
  EXPECT_NE(message(all, 4, false, 14).find("ten.csv: 4 measurements (3N = 12 residuals) are too few for 14"),
            std::string::npos)
      << message(all, 4, false, 14);
  EXPECT_EQ(message(all, 10, false, 14), "");
}

// The real SUCHAI-3 file (onboard CSV, mG, extra columns) loads with options only.
TEST(MeasurementsDialects, RealSuchai3FileLoadsWithOptionsOnly) {
  const std::string path =
      std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/suchai3-2023-09-04/suchai3_20230904_mag_gyro_1hz.csv";
  MeasurementsReadOptions o;
  o.columns = parse_column_map("time=utc,h1=mag_x,h2=mag_y,h3=mag_z");
  o.unit = "mG";
  o.extra_columns = {"timestamp", "acc_y", "sun2"};
  const MeasurementSeries s = read_measurements_csv(path, o);
  ASSERT_EQ(s.size(), 5326u);
  // First row: 2023-09-04T14:48:23Z,12046,1693838903,-10.357142,-55.721153,-1.565934,848.461548,...
  EXPECT_EQ(s.time.front(), UtcInstant::from_calendar(2023, 9, 4, 14, 48, 23.0));
  EXPECT_EQ(s.time.back(), UtcInstant::from_calendar(2023, 9, 4, 16, 18, 22.0));
  EXPECT_DOUBLE_EQ(s.h_device_nT(0, 0), 84846.1548);
  EXPECT_DOUBLE_EQ(s.h_device_nT(1, 0), -31384.6161);
  EXPECT_DOUBLE_EQ(s.h_device_nT(2, 0), -38923.0774);
  EXPECT_EQ(s.extra.at("timestamp").front(), 1693838903.0);
  EXPECT_EQ(s.extra.at("acc_y").front(), -55.721153);
  EXPECT_EQ(s.extra.at("sun2").front(), 331.0);
  EXPECT_EQ(s.duplicates_dropped, 0u);
  // The Unix column gives the same instants.
  MeasurementsReadOptions u = o;
  u.columns["time"] = "timestamp";
  u.time_format = TimeFormat::kUnix;
  u.extra_columns.clear();
  const MeasurementSeries su = read_measurements_csv(path, u);
  ASSERT_EQ(su.size(), s.size());
  EXPECT_EQ(su.time, s.time);
}

}  // namespace
}  // namespace magrec
