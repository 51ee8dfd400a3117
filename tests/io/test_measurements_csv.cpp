// Tests of the measurements CSV reader/writer (include/magrec/io/measurements_csv.hpp): a table of
// malformed inputs with their file:line:column errors; the reference noise-free session read and
// compared row by row with Python's csv/datetime parsing run at test time; column order, extra
// columns, comments, CRLF, BOM; byte-exact and ns-exact round trips; the atomic writer.
// Times are UTC, fields nT in the device frame D.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/python_runner.hpp"
#include "common/temp_files.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/measurements_csv.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

const std::string kReference = std::string(MAGREC_TEST_DATA_DIR) + "/io/measurements.csv";

using test::slurp;

// A fresh empty directory under the system temporary directory.
fs::path fresh_directory() { return test::fresh_directory("magrec_csv"); }

struct BadCase {
  const char* label;
  std::string text;
  int line;
  std::string field;
  std::vector<std::string> words;
};

TEST(MeasurementsCsv, MalformedInputsGiveTheirSpecificError) {
  const std::string header = "time,h1,h2,h3\n";
  const std::string row1 = "2013-05-16T12:30:00.000Z,1.0,2.0,3.0\n";
  const std::vector<BadCase> cases = {
      {"empty file", "", 0, "", {"empty file"}},
      {"comments only", "# nothing\n\n# still nothing\n", 0, "", {"no header line"}},
      {"header only", "# c\n" + header, 2, "", {"header but no data rows"}},
      {"header only, comments after", header + "# c\n\n", 1, "", {"no data rows"}},
      {"missing column", "time,h1,h3\n2013-05-16T12:30:00Z,1,3\n", 1, "h2", {"missing required column 'h2'"}},
      {"missing time", "t,h1,h2,h3\n2013-05-16T12:30:00Z,1,2,3\n", 1, "time", {"missing required column 'time'"}},
      {"misspelt time",
       "Tiem,h1,h2,h3\n2013-05-16T12:30:00Z,1,2,3\n",
       1,
       "time",
       {"missing required column 'time'", "header has columns Tiem,h1,h2,h3", "use --columns time=NAME"}},
      {"no header at all", row1 + row1, 1, "time", {"looks like data"}},
      {"duplicate column name", "time,h1,h2,h3,h1\n", 1, "h1", {"appears twice", "columns 2 and 5"}},
      {"empty column name", "time,h1,h2,h3,\n", 1, "column 5", {"empty column name"}},
      {"unparseable number", header + "2013-05-16T12:30:00Z,abc,2,3\n", 2, "h1", {"cannot read a number from 'abc'"}},
      {"two decimal points", header + "2013-05-16T12:30:00Z,1,2.2.2,3\n", 2, "h2", {"cannot read a number"}},
      {"hex number", header + "2013-05-16T12:30:00Z,1,2,0x10\n", 2, "h3", {"cannot read a number from '0x10'"}},
      {"sign twice", header + "2013-05-16T12:30:00Z,+-1,2,3\n", 2, "h1", {"cannot read a number"}},
      {"NaN", header + "2013-05-16T12:30:00Z,1,NaN,3\n", 2, "h2", {"'NaN' is not a finite number"}},
      {"nan lower case", header + "2013-05-16T12:30:00Z,nan,2,3\n", 2, "h1", {"not a finite number"}},
      {"infinity", header + "2013-05-16T12:30:00Z,1,2,-inf\n", 2, "h3", {"'-inf' is not a finite number"}},
      {"overflow", header + "2013-05-16T12:30:00Z,1e400,2,3\n", 2, "h1", {"'1e400' is out of the range"}},
      {"empty value", header + "2013-05-16T12:30:00Z,1,,3\n", 2, "h2", {"empty value"}},
      {"too few fields",
       header + row1 + "2013-05-16T12:30:05Z,1,2\n",
       3,
       "",
       {"the row has 3 fields, the header has 4"}},
      {"too many fields", header + "2013-05-16T12:30:00Z,1,2,3,4\n", 2, "", {"the row has 5 fields, the header has 4"}},
      {"duplicate time, other values",
       header + row1 + "# comment\n2013-05-16T12:30:00Z,1,2,4\n",
       4,
       "time",
       {"duplicate time 2013-05-16T12:30:00.000Z", "also on line 2", "different values"}},
      {"decreasing time",
       header + row1 + "2013-05-16T12:29:59.999Z,1,2,3\n",
       3,
       "time",
       {"2013-05-16T12:29:59.999Z is earlier than 2013-05-16T12:30:00.000Z on line 2", "times must increase"}},
      {"bad time",
       header + "2013-05-16T25:00:00Z,1,2,3\n",
       2,
       "time",
       {"cannot read the time '2013-05-16T25:00:00Z'", "hour"}},
      {"leap second", header + "2016-12-31T23:59:60Z,1,2,3\n", 2, "time", {"cannot read the time"}},
      {"empty time", header + ",1,2,3\n", 2, "time", {"cannot read the time ''"}},
      {"not a time", header + "yesterday,1,2,3\n", 2, "time", {"cannot read the time 'yesterday'"}},
  };
  ASSERT_GE(cases.size(), 12u);
  for (const BadCase& bad : cases) {
    SCOPED_TRACE(bad.label);
    try {
      (void)parse_measurements_csv(bad.text, "m.csv");
      ADD_FAILURE() << "no error for " << bad.label;
    } catch (const InputError& e) {
      if (std::getenv("MAGREC_PRINT_CSV_ERRORS") != nullptr) std::printf("%-28s | %s\n", bad.label, e.what());
      EXPECT_EQ(e.where().file, "m.csv");
      EXPECT_EQ(e.where().line, bad.line) << e.what();
      EXPECT_EQ(e.where().field, bad.field) << e.what();
      for (const std::string& w : bad.words)
        EXPECT_NE(e.description().find(w), std::string::npos) << "'" << w << "' not in: " << e.what();
      if (bad.line > 0) {
        EXPECT_EQ(std::string(e.what()).rfind("m.csv:" + std::to_string(bad.line) + ": ", 0), 0u) << e.what();
      }
    }
  }
}

TEST(MeasurementsCsv, UnreadableFile) {
  try {
    (void)read_measurements_csv("/nonexistent/m.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, "/nonexistent/m.csv");
    EXPECT_NE(e.description().find("cannot open"), std::string::npos);
  }
}

// Every row of the reference session against Python's own csv + datetime parsing.
TEST(MeasurementsCsv, ReferenceSessionMatchesPython) {
  const MeasurementSeries s = read_measurements_csv(kReference);
  const std::string script =
      "import csv, datetime\n"
      "utc = datetime.timezone.utc\n"
      "t0 = datetime.datetime(2000, 1, 1, tzinfo=utc)\n"
      "with open('" +
      kReference +
      "', newline='') as f:\n"
      "    for row in csv.DictReader(f):\n"
      "        t = datetime.datetime.fromisoformat(row['time'].replace('Z', '+00:00'))\n"
      "        us = (t - t0) // datetime.timedelta(microseconds=1)\n"
      "        print(us, repr(float(row['h1'])), repr(float(row['h2'])), repr(float(row['h3'])))\n";
  const std::vector<double> v = test::parse_numbers(test::run_python(script));
  ASSERT_EQ(v.size() % 4, 0u);
  ASSERT_EQ(s.size(), v.size() / 4);
  ASSERT_EQ(s.size(), 241u);
  EXPECT_EQ(s.h_device_nT.cols(), 241);
  EXPECT_TRUE(s.warnings.empty());
  for (std::size_t k = 0; k < s.size(); ++k) {
    const auto col = static_cast<Eigen::Index>(k);
    EXPECT_EQ(s.time[k].ns_since_2000(), static_cast<std::int64_t>(v[4 * k]) * 1000) << k;
    EXPECT_EQ(s.h_device_nT(0, col), v[4 * k + 1]) << k;  // both are the correctly rounded double
    EXPECT_EQ(s.h_device_nT(1, col), v[4 * k + 2]) << k;
    EXPECT_EQ(s.h_device_nT(2, col), v[4 * k + 3]) << k;
    EXPECT_EQ(s.line[k], static_cast<int>(k) + 2);
  }
  EXPECT_EQ(s.source, kReference);
}

TEST(MeasurementsCsv, ColumnOrderExtraColumnsCommentsCrlfBomQuotes) {
  const std::string text =
      "\xEF\xBB\xBF# session 1\r\n"
      "  # another comment\r\n"
      "h3, temp_C ,time,h1,h2\r\n"
      "\r\n"
      "3.5,20.1,2013-05-16T12:30:00Z,1.5,-2.5e3\r\n"
      "# mid comment\r\n"
      "\"6\",21,\"2013-05-16 12:30:00.5\",+4,-5\r\n"
      "-9.25 , 22 , 2013-05-16T12:30:01.000000001+00:00 , 7 , 8E-1";
  const MeasurementSeries s = parse_measurements_csv(text, "x.csv");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.line, (std::vector<int>{5, 7, 8}));
  const UtcInstant t0 = UtcInstant::from_calendar(2013, 5, 16, 12, 30, 0.0);
  EXPECT_EQ(s.time[0], t0);
  EXPECT_EQ(s.time[1].ns_since_2000() - t0.ns_since_2000(), 500'000'000);
  EXPECT_EQ(s.time[2].ns_since_2000() - t0.ns_since_2000(), 1'000'000'001);
  EXPECT_EQ(s.h_device_nT(0, 0), 1.5);
  EXPECT_EQ(s.h_device_nT(1, 0), -2500.0);
  EXPECT_EQ(s.h_device_nT(2, 0), 3.5);
  EXPECT_EQ(s.h_device_nT(0, 1), 4.0);
  EXPECT_EQ(s.h_device_nT(1, 1), -5.0);
  EXPECT_EQ(s.h_device_nT(2, 1), 6.0);
  EXPECT_EQ(s.h_device_nT(0, 2), 7.0);
  EXPECT_EQ(s.h_device_nT(1, 2), 0.8);
  EXPECT_EQ(s.h_device_nT(2, 2), -9.25);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("'temp_C'"), std::string::npos) << s.warnings[0];
  EXPECT_NE(s.warnings[0].find("x.csv:3"), std::string::npos) << s.warnings[0];
  EXPECT_NE(s.warnings[0].find("ignored"), std::string::npos) << s.warnings[0];
}

// Reading the Python-written reference and writing it again reproduces the file byte for byte.
TEST(MeasurementsCsv, RoundTripReproducesTheReferenceFile) {
  const fs::path dir = fresh_directory();
  const std::string out = (dir / "m.csv").string();
  const MeasurementSeries s = read_measurements_csv(kReference);
  write_measurements_csv(out, s);
  EXPECT_EQ(slurp(out), slurp(kReference));
  // Overwrite in place (atomic rename over an existing file); no temporary file is left behind.
  write_measurements_csv(out, s, 6);
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(entry.path().filename(), "m.csv");
  }
  EXPECT_EQ(files, 1);
  const MeasurementSeries back = read_measurements_csv(out);
  ASSERT_EQ(back.size(), s.size());
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_EQ(back.time[k], s.time[k]);
    for (int i = 0; i < 3; ++i)
      EXPECT_EQ(back.h_device_nT(i, static_cast<Eigen::Index>(k)), s.h_device_nT(i, static_cast<Eigen::Index>(k)));
  }
  fs::remove_all(dir);
}

TEST(MeasurementsCsv, SubMillisecondTimesRoundTripExactly) {
  MeasurementSeries s;
  const UtcInstant t0 = UtcInstant::from_calendar(2013, 5, 16, 12, 30, 0.0);
  s.time = {t0, UtcInstant::from_ns_since_2000(t0.ns_since_2000() + 1'000),  // +1 us
            UtcInstant::from_ns_since_2000(t0.ns_since_2000() + 2'000'000)};
  s.h_device_nT.resize(3, 3);
  s.h_device_nT << 1, 2, 3, 4, 5, 6, 7, 8, 9.126;
  std::string text = format_measurements_csv(s, 3);
  EXPECT_NE(text.find("2013-05-16T12:30:00.000001Z,2.000,5.000,8.000\n"), std::string::npos) << text;
  MeasurementSeries back = parse_measurements_csv(text);
  EXPECT_EQ(back.time, s.time);
  s.time[1] = UtcInstant::from_ns_since_2000(t0.ns_since_2000() + 7);  // +7 ns
  text = format_measurements_csv(s, 2);
  EXPECT_NE(text.find("2013-05-16T12:30:00.000000007Z,2.00,5.00,8.00\n"), std::string::npos) << text;
  EXPECT_NE(text.find(",9.13\n"), std::string::npos) << text;
  back = parse_measurements_csv(text);
  EXPECT_EQ(back.time, s.time);
}

TEST(MeasurementsCsv, WriterRejectsBadSeriesAndUnwritablePaths) {
  MeasurementSeries s;
  const UtcInstant t0 = UtcInstant::from_calendar(2013, 5, 16, 12, 30, 0.0);
  s.time = {t0, t0};
  s.h_device_nT = Eigen::Matrix3Xd::Zero(3, 2);
  EXPECT_THROW(format_measurements_csv(s), InputError);  // not increasing
  s.time[1] = t0.plus_seconds(1);
  s.h_device_nT(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(format_measurements_csv(s), InputError);
  s.h_device_nT(1, 1) = 0;
  s.h_device_nT.resize(3, 1);
  EXPECT_THROW(format_measurements_csv(s), InputError);  // sizes disagree
  s.h_device_nT = Eigen::Matrix3Xd::Zero(3, 2);
  try {
    write_measurements_csv("/nonexistent/dir/m.csv", s);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, "/nonexistent/dir/m.csv");
    EXPECT_NE(e.description().find("cannot"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace magrec
