// Tests of `magrec propagate` run as a program (MAGREC_CLI_PATH): the CSV rows against Debian's
// python3-sgp4 (TEME r [km], v [km/s]) and against a Python GMST (IAU-82, sgp4.propagation.gstime)
// + iterative WGS-84 geodetic conversion (lat, lon [deg], alt [km]) run at test time; the grid,
// gravity/opsmode options, the SGP4 error exit, the epoch-age warning and bad options.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/cli_runner.hpp"
#include "common/python_runner.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kTle = std::string(MAGREC_TEST_DATA_DIR) + "/tle/aist-2013-05-16-synthetic.tle";
const std::string kLine1 = "1 39133U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9992";
const std::string kLine2 = "2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109";

using magrec::test::CliResult;
using magrec::test::slurp;

class PropagateCli : public magrec::test::CliTest {};

std::vector<std::vector<std::string>> csv_rows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::istringstream ls(line);
    std::string f;
    while (std::getline(ls, f, ',')) fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}

// Python: r, v from python3-sgp4 and lat, lon, alt from gstime + a Bowring-style iteration.
std::string reference_script(const std::vector<double>& tsince_min, const char* gravity, const char* opsmode) {
  std::string script =
      "import math, sys\n"
      "try:\n"
      "    from sgp4.model import Satrec\n"
      "    from sgp4.io import twoline2rv\n"
      "    from sgp4 import earth_gravity\n"
      "    from sgp4.propagation import gstime\n"
      "except ImportError:\n"
      "    print('MISSING'); sys.exit(0)\n"
      "s = Satrec()\n"
      "twoline2rv('" +
      kLine1 + "', '" + kLine2 + "', earth_gravity." + gravity + ", '" + opsmode +
      "', s)\n"
      "a = 6378.137; f = 1 / 298.257223563; e2 = f * (2 - f)\n"
      "for t in [";
  for (const double t : tsince_min) {
    std::array<char, 32> text{};
    std::snprintf(text.data(), text.size(), "%.17g,", t);
    script += text.data();
  }
  script +=
      "]:\n"
      "    err, r, v = s.sgp4_tsince(t)\n"
      "    assert err == 0\n"
      "    jd = s.jdsatepoch + getattr(s, 'jdsatepochF', 0.0) + t / 1440.0\n"
      "    th = gstime(jd)\n"
      "    x = math.cos(th) * r[0] + math.sin(th) * r[1]\n"
      "    y = -math.sin(th) * r[0] + math.cos(th) * r[1]\n"
      "    z = r[2]\n"
      "    p = math.hypot(x, y)\n"
      "    lat = math.atan2(z, p * (1 - e2))\n"
      "    for _ in range(30):\n"
      "        n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)\n"
      "        h = p / math.cos(lat) - n\n"
      "        lat = math.atan2(z, p * (1 - e2 * n / (n + h)))\n"
      "    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)\n"
      "    h = p / math.cos(lat) - n\n"
      "    print(*[repr(c) for c in r], *[repr(c) for c in v], repr(math.degrees(lat)),\n"
      "          repr(math.degrees(math.atan2(y, x))), repr(h))\n";
  return script;
}

void compare_with_python(const std::string& csv, const std::vector<double>& tsince_min, const char* gravity,
                         const char* opsmode) {
  const std::string output = magrec::test::run_python(reference_script(tsince_min, gravity, opsmode));
  if (output.find("MISSING") != std::string::npos) GTEST_SKIP() << "python3-sgp4 is not installed";
  const std::vector<double> ref = magrec::test::parse_numbers(output);
  ASSERT_EQ(ref.size(), tsince_min.size() * 9) << output;
  const auto rows = csv_rows(csv);
  ASSERT_EQ(rows.size(), tsince_min.size() + 1);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"time", "x", "y", "z", "vx", "vy", "vz", "lat", "lon", "alt", "bx", "by",
                                               "bz", "bn", "be", "bd"}));
  double max_dr = 0, max_dv = 0, max_dangle = 0, max_dalt = 0;
  for (std::size_t k = 0; k < tsince_min.size(); ++k) {
    const auto& row = rows[k + 1];
    ASSERT_EQ(row.size(), 16u);
    const double* p = &ref[9 * k];
    // The field in TEME and in north/east/down is one vector in two frames: equal norms, and
    // "down" is close to minus the radial component (geodetic and geocentric verticals differ
    // by < 0.2 deg).
    const Eigen::Vector3d b_teme(std::stod(row[10]), std::stod(row[11]), std::stod(row[12]));
    const Eigen::Vector3d b_ned(std::stod(row[13]), std::stod(row[14]), std::stod(row[15]));
    const Eigen::Vector3d r(std::stod(row[1]), std::stod(row[2]), std::stod(row[3]));
    EXPECT_NEAR(b_teme.norm(), b_ned.norm(), 0.01) << "row " << k;
    EXPECT_NEAR(-b_teme.dot(r.normalized()), b_ned[2], 0.004 * b_teme.norm()) << "row " << k;
    EXPECT_GT(b_teme.norm(), 15000.0);
    EXPECT_LT(b_teme.norm(), 65000.0);
    for (int i = 0; i < 3; ++i) {
      const double dr = std::abs(std::stod(row[1 + static_cast<std::size_t>(i)]) - p[i]);
      const double dv = std::abs(std::stod(row[4 + static_cast<std::size_t>(i)]) - p[3 + i]);
      EXPECT_LE(dr, 2e-6) << "row " << k << " r" << i;  // printed to 1e-6 km
      EXPECT_LE(dv, 2e-9) << "row " << k << " v" << i;  // printed to 1e-9 km/s
      max_dr = std::max(max_dr, dr);
      max_dv = std::max(max_dv, dv);
    }
    const double dlat = std::abs(std::stod(row[7]) - p[6]);
    double dlon = std::abs(std::stod(row[8]) - p[7]);
    dlon = std::min(dlon, 360.0 - dlon);
    const double dalt = std::abs(std::stod(row[9]) - p[8]);
    EXPECT_LE(dlat, 2e-6) << "row " << k;  // printed to 1e-6 deg
    EXPECT_LE(dlon, 2e-6) << "row " << k;
    EXPECT_LE(dalt, 2e-6) << "row " << k;  // printed to 1e-6 km
    max_dangle = std::max({max_dangle, dlat, dlon});
    max_dalt = std::max(max_dalt, dalt);
  }
  std::printf("[ %s/%s ] max |dr| %.2e km, |dv| %.2e km/s, |dlat|,|dlon| %.2e deg, |dalt| %.2e km\n", gravity, opsmode,
              max_dr, max_dv, max_dangle, max_dalt);
}

TEST_F(PropagateCli, MatchesPythonSgp4AndGeodetic) {
  // From 30 min before the epoch to 95 min after, 10-min steps: the stop is off the grid, so the
  // last row is at +90 min.
  const CliResult r =
      run("propagate --tle " + kTle + " --start 2013-05-16T11:30:00Z --stop 2013-05-16T13:35:00Z --step 600");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<double> t;
  for (int k = 0; k <= 12; ++k) t.push_back(-30.0 + 10.0 * k);
  const auto rows = csv_rows(r.out);
  ASSERT_EQ(rows.size(), 14u);
  EXPECT_EQ(rows[1][0], "2013-05-16T11:30:00.000Z");
  EXPECT_EQ(rows[13][0], "2013-05-16T13:30:00.000Z");
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  compare_with_python(r.out, t, "wgs72", "i");
}

TEST_F(PropagateCli, GravityAndOpsmodeOptionsToFile) {
  const std::string out = (dir_ / "eph.csv").string();
  const CliResult r =
      run("propagate --tle " + kTle + " --start 2013-05-17T00:00:00Z --stop 2013-05-17T00:00:07.5Z --step 2.5" +
          " --gravity wgs84 --opsmode a --format csv --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  // Only the output file is left in the directory besides the captured streams.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"eph.csv", "stderr.txt", "stdout.txt"}));
  compare_with_python(slurp(out), {720.0, 720.0 + 2.5 / 60, 720.0 + 5.0 / 60, 720.0 + 7.5 / 60}, "wgs84", "a");
}

TEST_F(PropagateCli, DecayStopsWithSgp4ErrorCode) {
  // Vallado's MINOTAUR R/B case (SGP4-VER.TLE): decays (error 6) within 60 min of its epoch.
  const fs::path tle = dir_ / "minotaur.tle";
  std::ofstream(tle) << "1 28872U 05037B   05333.02012661  .25992681  00000-0  24476-3 0  1534\n"
                        "2 28872  96.4736 157.9986 0303955 244.0492 110.6523 16.46015938 10708\n";
  const CliResult r =
      run("propagate --tle " + tle.string() + " --start 2005-11-29T00:30:00Z --stop 2005-11-29T02:00:00Z --step 60");
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("SGP4 error code 6"), std::string::npos) << r.err;
  // The rows before the failure were written; python3-sgp4 agrees that the last printed time
  // propagates and the next grid time fails with code 6.
  const auto rows = csv_rows(r.out);
  ASSERT_GT(rows.size(), 2u);
  const std::size_t last = rows.size() - 2;  // index of the last data row from 0
  const std::string script =
      "import sys\n"
      "try:\n"
      "    from sgp4.api import Satrec\n"
      "except ImportError:\n"
      "    print('MISSING'); sys.exit(0)\n"
      "s = Satrec.twoline2rv('1 28872U 05037B   05333.02012661  .25992681  00000-0  24476-3 0  1534',\n"
      "                      '2 28872  96.4736 157.9986 0303955 244.0492 110.6523 16.46015938 10708')\n"
      "t0 = (30 * 60 - 0.02012661 * 86400) / 60.0  # start 00:30:00 in minutes since the epoch\n"
      "print(s.sgp4_tsince(t0 + " +
      std::to_string(last) + ")[0], s.sgp4_tsince(t0 + " + std::to_string(last + 1) + ")[0])\n";
  const std::string output = magrec::test::run_python(script);
  if (output.find("MISSING") != std::string::npos) GTEST_SKIP() << "python3-sgp4 is not installed";
  EXPECT_EQ(magrec::test::parse_numbers(output), (std::vector<double>{0, 6})) << output;
}

TEST_F(PropagateCli, WarnsWhenTheEpochIsOld) {
  const CliResult r =
      run("propagate --tle " + kTle + " --start 2013-05-20T12:00:00Z --stop 2013-05-20T12:01:00Z --step 60");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: the TLE epoch is 4.0 days"), std::string::npos) << r.err;
  EXPECT_EQ(csv_rows(r.out).size(), 3u);
}

TEST_F(PropagateCli, BadOptionsExitWithCode2) {
  const std::string base = "propagate --tle " + kTle + " ";
  struct Bad {
    std::string args;
    std::string words;
  };
  for (const Bad& b :
       {Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-16T11:00:00Z --step 60", "before start"},
        Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step 0", "positive"},
        Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step -5", "positive"},
        Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-26T13:00:00Z --step 0.01", "at most 10000000 rows"},
        Bad{"--start 2013-13-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step 60", "--start"},
        Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step 60 --gravity egm96", "egm96"},
        Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step 60 --opsmode x", "opsmode"},
        Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step 60 --format json", "json"},
        Bad{"--start 2013-05-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step 60 --out /nonexistent/x.csv",
            "/nonexistent/x.csv"}}) {
    const CliResult r = run(base + b.args);
    EXPECT_EQ(r.exit_code, 2) << b.args << "\n" << r.err;
    EXPECT_NE(r.err.find(b.words), std::string::npos) << b.args << "\n" << r.err;
  }
  const CliResult missing = run("propagate --tle " + (dir_ / "none.tle").string() +
                                " --start 2013-05-16T12:00:00Z --stop 2013-05-16T13:00:00Z --step 60");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("cannot open the TLE file"), std::string::npos) << missing.err;
}

}  // namespace
