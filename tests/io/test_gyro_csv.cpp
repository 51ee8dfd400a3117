// Tests of the gyro reader (io/gyro_csv.hpp) and FIT.toml's [gyro] table: units from the header or
// the option (1 deg/s = π/180 rad/s by definition), the column map, Unix times, the real SUCHAI-3
// file (gyro = acc_x..acc_z in deg/s, per its README), and bad inputs refused with the file, the
// line and what is wrong. Expected values are written by hand from the files' text.
#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>
#include <string>

#include "magrec/core/error.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/gyro_csv.hpp"

namespace magrec {
namespace {

constexpr double kGyroDeg = std::numbers::pi / 180.0;

std::string gyro_error_of(const std::string& text, const GyroReadOptions& options = {}) {
  try {
    (void)parse_gyro_csv(text, "g.csv", options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(GyroCsv, UnitFromTheHeaderOrTheOption) {
  const std::string text =
      "time,w1 [deg/s],w2 [deg/s],w3 [deg/s]\n"
      "2023-09-04T14:48:23Z,-10.5,56.0,1.25\n"
      "2023-09-04T14:48:24.5Z,0,-90,180\n";
  const GyroSeries s = parse_gyro_csv(text, "g.csv", {});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.time[0], UtcInstant::from_calendar(2023, 9, 4, 14, 48, 23.0));
  EXPECT_EQ(s.time[1], UtcInstant::from_calendar(2023, 9, 4, 14, 48, 24.5));
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(0, 0), -10.5 * kGyroDeg);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(1, 0), 56.0 * kGyroDeg);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(2, 0), 1.25 * kGyroDeg);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(1, 1), -std::numbers::pi / 2.0);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(2, 1), std::numbers::pi);
  EXPECT_EQ(s.line, (std::vector<int>{2, 3}));

  // Aliases and --gyro-units rad/s: the values as written.
  GyroReadOptions o;
  o.unit = "rad/s";
  const GyroSeries r = parse_gyro_csv("utc;gyro_x;gyro_y;gyro_z\n2023-09-04T14:48:23Z;0,25;-1,5;2\n", "g.csv", o);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r.omega_device_rad_s(0, 0), 0.25);  // decimal comma with ';'
  EXPECT_EQ(r.omega_device_rad_s(1, 0), -1.5);
  EXPECT_EQ(r.omega_device_rad_s(2, 0), 2.0);
  EXPECT_EQ(rate_unit_to_rad_s("deg/s"), kGyroDeg);
  EXPECT_EQ(rate_unit_to_rad_s("RAD/S"), 1.0);
  EXPECT_FALSE(rate_unit_to_rad_s("rpm"));
}

TEST(GyroCsv, ColumnMapAndTimeFormatFollowingTheMeasurements) {
  const std::string text =
      "stamp,a,b,c,mag_x\n"
      "1693838903,1,2,3,9\n"
      "1693838904.25,4,5,6,9\n";
  GyroReadOptions o;
  o.columns = parse_gyro_column_map("time=stamp,w1=c,w2=a,w3=b");
  o.unit = "deg/s";
  // No time format of its own: the measurements' (here Unix seconds).
  const GyroSeries s = parse_gyro_csv(text, "g.csv", o, TimeFormat::kUnix);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.time[0], UtcInstant::from_calendar(2023, 9, 4, 14, 48, 23.0));
  EXPECT_EQ(s.time[1], UtcInstant::from_calendar(2023, 9, 4, 14, 48, 24.25));
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(0, 1), 6.0 * kGyroDeg);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(1, 1), 4.0 * kGyroDeg);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(2, 1), 5.0 * kGyroDeg);
  EXPECT_TRUE(s.warnings.empty());  // the magnetometer's columns beside it are not the gyro's business
  // Its own time format wins.
  o.time_format = TimeFormat::kIso;
  EXPECT_NE(gyro_error_of(text, o).find("g.csv:2: stamp: cannot read the time"), std::string::npos)
      << gyro_error_of(text, o);
}

TEST(GyroCsv, BadInputsNameTheFileAndWhatIsWrong) {
  const std::string no_w3 = "time,w1,w2\n2023-09-04T14:48:23Z,1,2\n";
  GyroReadOptions deg;
  deg.unit = "deg/s";
  std::string e = gyro_error_of(no_w3, deg);
  EXPECT_NE(e.find("g.csv:1: w3: missing required column 'w3'"), std::string::npos) << e;
  EXPECT_NE(e.find("--gyro-columns w3=NAME"), std::string::npos) << e;

  GyroReadOptions mapped = deg;
  mapped.columns = parse_gyro_column_map("w1=acc_x");
  e = gyro_error_of("time,w1,w2,w3\n2023-09-04T14:48:23Z,1,2,3\n", mapped);
  EXPECT_NE(e.find("g.csv:1: w1: --gyro-columns maps w1 to 'acc_x', but the header has columns time,w1,w2,w3"),
            std::string::npos)
      << e;

  // No unit anywhere: refused, not guessed.
  e = gyro_error_of("time,w1,w2,w3\n2023-09-04T14:48:23Z,1,2,3\n");
  EXPECT_NE(e.find("g.csv:1: w1: the unit of w1 is not in the header"), std::string::npos) << e;
  EXPECT_NE(e.find("--gyro-units (deg/s, rad/s)"), std::string::npos) << e;

  GyroReadOptions rpm;
  rpm.unit = "rpm";
  e = gyro_error_of("time,w1,w2,w3\n2023-09-04T14:48:23Z,1,2,3\n", rpm);
  EXPECT_NE(e.find("--gyro-units: unknown rate unit 'rpm' (deg/s, rad/s)"), std::string::npos) << e;
  e = gyro_error_of("time,w1 [rpm],w2,w3\n2023-09-04T14:48:23Z,1,2,3\n");
  EXPECT_NE(e.find("g.csv:1: w1 [rpm]: unknown rate unit 'rpm' in the header (deg/s, rad/s)"), std::string::npos) << e;
  e = gyro_error_of("time,w1 [rad/s],w2 [rad/s],w3 [rad/s]\n2023-09-04T14:48:23Z,1,2,3\n", deg);
  EXPECT_NE(e.find("the header says 'rad/s', --gyro-units says 'deg/s'"), std::string::npos) << e;

  e = gyro_error_of("time,w1,w2,w3\n2023-09-04T14:48:23Z,1,x,3\n", deg);
  EXPECT_NE(e.find("g.csv:2: w2: cannot read a number from 'x'"), std::string::npos) << e;

  EXPECT_THROW(parse_gyro_column_map("h1=mag_x"), InputError);
  try {
    (void)read_gyro_csv("/nonexistent/gyro.csv", deg);
    FAIL() << "no error";
  } catch (const InputError& x) {
    EXPECT_NE(std::string(x.what()).find("/nonexistent/gyro.csv"), std::string::npos) << x.what();
  }
}

// The real SUCHAI-3 file: the gyro is acc_x..acc_z in deg/s (README), beside the magnetometer.
TEST(GyroCsv, RealSuchai3FileReadsAsAGyroFile) {
  const std::string path = "/work/shared/realdata/suchai3/suchai3_20230904_mag_gyro_1hz.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not present";
  GyroReadOptions o;
  o.columns = parse_gyro_column_map("time=utc,w1=acc_x,w2=acc_y,w3=acc_z");
  o.unit = "deg/s";
  const GyroSeries s = read_gyro_csv(path, o);
  ASSERT_EQ(s.size(), 5326u);
  // First row: 2023-09-04T14:48:23Z,12046,1693838903,-10.357142,-55.721153,-1.565934,848.461548,...
  EXPECT_EQ(s.time.front(), UtcInstant::from_calendar(2023, 9, 4, 14, 48, 23.0));
  EXPECT_EQ(s.time.back(), UtcInstant::from_calendar(2023, 9, 4, 16, 18, 22.0));
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(0, 0), -10.357142 * kGyroDeg);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(1, 0), -55.721153 * kGyroDeg);
  EXPECT_DOUBLE_EQ(s.omega_device_rad_s(2, 0), -1.565934 * kGyroDeg);
  EXPECT_EQ(s.line.front(), 2);
  // The Unix column gives the same instants.
  GyroReadOptions u = o;
  u.columns["time"] = "timestamp";
  u.time_format = TimeFormat::kUnix;
  EXPECT_EQ(read_gyro_csv(path, u).time, s.time);
}

TEST(GyroCsv, FitTomlGyroTable) {
  const FitConfig c = parse_fit_config(
      "[input]\ntime_format = \"unix\"\n"
      "[gyro]\nfile = \"telemetry/s3.csv\"\ncolumns = { time = \"timestamp\", w1 = 'acc_x', w2 = \"acc_y\", w3 = "
      "\"acc_z\" }\n"
      "units = 'deg/s'\nskip_bad_rows = true\n",
      "/data/run/FIT.toml");
  EXPECT_EQ(c.gyro_file, "/data/run/telemetry/s3.csv");  // relative to the FIT.toml
  EXPECT_EQ(c.gyro.columns.at("w1"), "acc_x");
  EXPECT_EQ(c.gyro.columns.at("time"), "timestamp");
  EXPECT_EQ(c.gyro.unit, "deg/s");
  EXPECT_FALSE(c.gyro.time_format.has_value());  // follows [input]
  EXPECT_TRUE(c.gyro.skip_bad_rows);
  EXPECT_EQ(parse_fit_config("[gyro]\nfile = \"/abs/g.csv\"\ntime_format = \"iso\"\n", "F.toml").gyro.time_format,
            TimeFormat::kIso);
  const auto error = [](const std::string& toml) {
    try {
      (void)parse_fit_config(toml, "F.toml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("[gyro]\nfile = \"g.csv\"\nunits = 'rpm'\n").find("F.toml:3: gyro.units: must be deg/s or rad/s"),
            std::string::npos);
  EXPECT_NE(error("[gyro]\ncolumns = \"h1=x\"\n").find("F.toml:2: gyro.columns: unknown role 'h1'"), std::string::npos)
      << error("[gyro]\ncolumns = \"h1=x\"\n");
  EXPECT_NE(error("[gyro]\nbias = 1\n").find("F.toml:2: gyro.bias: unknown key"), std::string::npos);
}

}  // namespace
}  // namespace magrec
