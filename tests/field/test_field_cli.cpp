// `magrec field` end to end: runs the built program (MAGREC_CLI_PATH) and checks the printed
// X, Y, Z (nT) against published reference values, F/H/D/I against the same values by hand
// arithmetic, and the exit code and message for bad input.
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <sstream>
#include <string>

#include <sys/wait.h>

#include <gtest/gtest.h>

namespace {

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

CliRun run_cli(const std::string& args) {
  const std::string command = std::string("\"") + MAGREC_CLI_PATH + "\" " + args + " 2>&1";
  CliRun result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 512> buffer{};
  while (fgets(buffer.data(), static_cast<int>(buffer.size()), pipe) != nullptr) result.output += buffer.data();
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

// "X (north)   3734.078 nT" -> {"X", 3734.078}
std::map<std::string, double> values(const std::string& output) {
  std::map<std::string, double> out;
  std::istringstream lines(output);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream f(line);
    std::string key, label;
    double v = 0.0;
    if (f >> key >> label >> v && key.size() == 1 && label.front() == '(') out[key] = v;
  }
  return out;
}

void expect_point(const std::string& args, double x, double y, double z, double tolerance) {
  const CliRun r = run_cli(args);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto v = values(r.output);
  ASSERT_EQ(v.size(), 7u) << r.output;
  EXPECT_NEAR(v.at("X"), x, tolerance) << r.output;
  EXPECT_NEAR(v.at("Y"), y, tolerance) << r.output;
  EXPECT_NEAR(v.at("Z"), z, tolerance) << r.output;
  const double h = std::hypot(x, y);
  EXPECT_NEAR(v.at("F"), std::sqrt(h * h + z * z), 2.0 * tolerance);
  EXPECT_NEAR(v.at("H"), h, 2.0 * tolerance);
  const double deg = 180.0 / std::numbers::pi;
  EXPECT_NEAR(v.at("D"), std::atan2(y, x) * deg, 1e-3);
  EXPECT_NEAR(v.at("I"), std::atan2(z, h) * deg, 1e-3);
}

TEST(FieldCli, GeocentricPyIgrfVector) {
  // pyIGRF tests_igrf14.py: 2020.0, colatitude 15 deg, lon 90 deg, r 6700 km -> X, Y, Z.
  expect_point("field --time 2020-01-01T00:00:00Z --lat 75 --lon 90 --geocentric --radius 6700", 3734.07, 1294.17,
               50833.13, 0.02);
  expect_point("field --decimal-year 2030 --lat 45 --lon -5 --geocentric --radius 6375", 22959.82, 224.80, 40764.14,
               0.02);
}

TEST(FieldCli, GeodeticNoaaIgrf13WithCoefficientsOption) {
  // NOAA NCEI calculator (IGRF-13), 2020-01-01, 30 N 120 E, 5 km above WGS-84 (0.1 nT given).
  const std::string igrf13 = std::string(MAGREC_TEST_DATA_DIR) + "/field/igrf13coeffs.txt";
  expect_point("field --time 2020-01-01 --lat 30 --lon 120 --alt 5 --coefficients \"" + igrf13 + "\"", 33758.4, -3316.2,
               34620.9, 0.06);
}

TEST(FieldCli, BadInputExitsWithCode2AndAMessage) {
  struct Case {
    const char* args;
    const char* message;
  };
  for (const Case& c :
       {Case{"field --time 1899-12-31T00:00:00Z --lat 0 --lon 0 --alt 0",
             "1899-12-31T00:00:00.000Z is outside the years of the field model, 1900.0-2030.0 (decimal year 1899.997)"},
        Case{"field --time 2030-02-01 --lat 0 --lon 0 --alt 0", "outside the years of the field model"},
        Case{"field --time 2020-13-01 --lat 0 --lon 0 --alt 0", "--time"},
        Case{"field --time 2020-01-01 --lat 91 --lon 0 --alt 0", "--lat"},
        Case{"field --time 2020-01-01 --lat 10 --lon 0", "--alt"},
        Case{"field --time 2020-01-01 --lat 10 --lon 0 --alt 400 --geocentric", "--radius"},
        Case{"field --time 2020-01-01 --lat 10 --lon 0 --radius 7000", "--geocentric"},
        Case{"field --lat 10 --lon 0 --alt 1", "--time"},
        Case{"field --time 2020-01-01 --lat 10 --lon 0 --alt 1 --coefficients /nonexistent/igrf.txt",
             "/nonexistent/igrf.txt: cannot open"}}) {
    const CliRun r = run_cli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
  }
}

}  // namespace
