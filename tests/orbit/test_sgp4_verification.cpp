// SGP4/SDP4 against the published verification set of Vallado et al. 2006 (AIAA 2006-6753):
// all 33 element sets of SGP4-VER.TLE propagated over their start/stop/step ranges and compared
// with every printed line of tcppver.out (opsmode 'i') and tcppvera.out (opsmode 'a'), WGS-72.
// Positions TEME km, velocities km/s; tolerances 1e-6 km and 1e-8 km/s per component.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {
namespace {

const std::string kVerificationDir = std::string(MAGREC_TEST_DATA_DIR) + "/orbit/";

constexpr double kPositionTolerance_km = 1e-6;
constexpr double kVelocityTolerance_km_s = 1e-8;

// One printed line of a tcppver file: minutes since epoch, r (km), v (km/s).
struct ReferenceLine {
  double minutes = 0.0;
  double r_km[3] = {0, 0, 0};
  double v_km_s[3] = {0, 0, 0};
};

// One satellite block: "<satnum> xx" followed by its lines.
struct ReferenceBlock {
  long satnum = 0;
  std::vector<ReferenceLine> lines;
};

std::vector<ReferenceBlock> read_reference(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot open " << path;
  std::vector<ReferenceBlock> blocks;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("xx") != std::string::npos) {
      ReferenceBlock block;
      block.satnum = std::stol(line);
      blocks.push_back(block);
      continue;
    }
    std::istringstream fields(line);
    ReferenceLine ref;
    if (!(fields >> ref.minutes >> ref.r_km[0] >> ref.r_km[1] >> ref.r_km[2] >> ref.v_km_s[0] >> ref.v_km_s[1] >>
          ref.v_km_s[2]))
      continue;
    EXPECT_FALSE(blocks.empty());
    if (!blocks.empty()) blocks.back().lines.push_back(ref);
  }
  return blocks;
}

// The times at which Vallado's test driver (testcpp) evaluates a set: the epoch, then from
// `start` in steps of `step`, the last one clipped to `stop`.
std::vector<double> driver_times(const TleTestRange& range) {
  std::vector<double> times{0.0};
  double t = range.start_min;
  if (std::fabs(t) > 1.0e-8) t -= range.step_min;
  while (t < range.stop_min) {
    t += range.step_min;
    if (t > range.stop_min) t = range.stop_min;
    times.push_back(t);
  }
  return times;
}

struct Maxima {
  double dr_km = 0.0, dv_km_s = 0.0;
  int lines = 0;
};

// Error codes in the order the error cases occur in SGP4-VER.TLE (satellites 22312, 28350,
// 28872, 29141, 33333, 33334 at initialisation, 20413 second set), as listed by python-sgp4's
// test-suite (sgp4/tests.py, test_satrec_against_tcppver_*) and the comments in SGP4-VER.TLE.
const std::vector<int> kExpectedErrorCodes = {1, 1, 6, 6, 4, 3, 6};

void check_against(const std::string& reference_file, OpsMode mode) {
  TleParseOptions options;
  options.verify_checksums = false;  // the made-up error cases 33333..33335 have bad checksums
  const std::vector<Tle> sets = read_tle_file(kVerificationDir + "SGP4-VER.TLE", options);
  const std::vector<ReferenceBlock> blocks = read_reference(kVerificationDir + reference_file);
  ASSERT_EQ(sets.size(), 33u);
  ASSERT_EQ(blocks.size(), sets.size());

  Maxima max;
  std::vector<int> error_codes;
  for (std::size_t k = 0; k < sets.size(); ++k) {
    const Tle& tle = sets[k];
    const ReferenceBlock& block = blocks[k];
    SCOPED_TRACE("satellite " + std::to_string(tle.satnum) + " (" + reference_file + ")");
    ASSERT_EQ(tle.satnum, block.satnum);
    ASSERT_TRUE(tle.test_range.has_value());
    ASSERT_FALSE(block.lines.empty());

    std::optional<Sgp4> sgp4;
    try {
      sgp4.emplace(tle, GravityModel::kWgs72, mode);
    } catch (const Sgp4Error& e) {
      // testcpp prints one stale line and nothing else for a set that fails at initialisation.
      EXPECT_EQ(block.lines.size(), 1u) << "initialisation failed: " << e.what();
      EXPECT_EQ(e.minutes_since_epoch(), 0.0);
      error_codes.push_back(e.code());
      continue;
    }

    const std::vector<double> times = driver_times(*tle.test_range);
    ASSERT_LE(block.lines.size(), times.size());
    for (std::size_t i = 0; i < block.lines.size(); ++i) {
      const ReferenceLine& ref = block.lines[i];
      ASSERT_NEAR(ref.minutes, times[i], 1e-6) << "line " << i;
      TemeState s;
      ASSERT_NO_THROW(s = sgp4->propagate_minutes(times[i])) << "t = " << times[i];
      for (int c = 0; c < 3; ++c) {
        const double dr = std::fabs(s.r_km[c] - ref.r_km[c]);
        const double dv = std::fabs(s.v_km_s[c] - ref.v_km_s[c]);
        EXPECT_LE(dr, kPositionTolerance_km) << "t = " << times[i] << " r[" << c << "]";
        EXPECT_LE(dv, kVelocityTolerance_km_s) << "t = " << times[i] << " v[" << c << "]";
        max.dr_km = std::max(max.dr_km, dr);
        max.dv_km_s = std::max(max.dv_km_s, dv);
      }
      ++max.lines;
    }
    if (block.lines.size() < times.size()) {
      // The reference stops early: the next time must fail with an SGP4 error.
      const double t_fail = times[block.lines.size()];
      try {
        sgp4->propagate_minutes(t_fail);
        ADD_FAILURE() << "expected an SGP4 error at t = " << t_fail;
      } catch (const Sgp4Error& e) {
        EXPECT_EQ(e.minutes_since_epoch(), t_fail);
        error_codes.push_back(e.code());
      }
    }
  }
  EXPECT_EQ(error_codes, kExpectedErrorCodes);
  std::cout << reference_file << ": " << max.lines << " lines, max |dr| = " << max.dr_km
            << " km, max |dv| = " << max.dv_km_s << " km/s\n";
}

TEST(Sgp4Verification, ImprovedModeMatchesTcppver) { check_against("tcppver.out", OpsMode::kImproved); }

TEST(Sgp4Verification, AfspcModeMatchesTcppvera) { check_against("tcppvera.out", OpsMode::kAfspc); }

}  // namespace
}  // namespace magrec
