// SGP4 interface properties: UTC-instant entry point, thread safety and call-order independence of
// the stateless deep-space integrator, error reporting. (Numerical agreement with published and
// independent references is in test_sgp4_verification.cpp and sgp4_vs_python_sgp4.py.)
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {
namespace {

const std::string kSgp4ApiDir = std::string(MAGREC_TEST_DATA_DIR) + "/orbit/";

const Tle& extra_set(const std::string& name) {
  static const std::vector<Tle> sets = read_tle_file(kSgp4ApiDir + "sgp4_extra.tle");
  for (const Tle& t : sets)
    if (t.name == name) return t;
  throw std::runtime_error("no set " + name);
}

void expect_bitwise_equal(const TemeState& a, const TemeState& b) {
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(a.r_km[c], b.r_km[c]);
    EXPECT_EQ(a.v_km_s[c], b.v_km_s[c]);
  }
}

TEST(Sgp4Api, UtcInstantEqualsMinutesSinceEpoch) {
  const Sgp4 sgp4(extra_set("ISS-LIKE 51.6 DEG LEO"));
  const UtcInstant t = sgp4.tle().epoch.plus_seconds(5400.25);
  const TemeState a = sgp4.propagate(t);
  const TemeState b = sgp4.propagate_minutes(5400.25 / 60.0);
  expect_bitwise_equal(a, b);
  EXPECT_FALSE(sgp4.deep_space());
}

TEST(Sgp4Api, DeepSpaceFlagFollowsThePeriod) {
  EXPECT_TRUE(Sgp4(extra_set("MOLNIYA-LIKE 12H RESONANT")).deep_space());
  EXPECT_TRUE(Sgp4(extra_set("GEO 24H RESONANT LOW INCL")).deep_space());
  EXPECT_FALSE(Sgp4(extra_set("SUN-SYNCHRONOUS 97.5 DEG")).deep_space());
}

// The resonance integrator is re-run from the epoch on every call: the result must not depend on
// which times were asked before (Vallado's stateful version restarts or continues depending on
// the previous call; both give the same numbers because the 720-min steps are fixed).
TEST(Sgp4Api, ResonantPropagationIsIndependentOfCallOrder) {
  for (const char* name : {"MOLNIYA-LIKE 12H RESONANT", "GEO 24H RESONANT 5 DEG"}) {
    const Sgp4 sgp4(extra_set(name));
    std::vector<double> times;
    for (int k = -30; k <= 30; ++k) times.push_back(k * 1234.5);
    std::vector<TemeState> ascending;
    for (double t : times) ascending.push_back(sgp4.propagate_minutes(t));
    std::vector<std::size_t> order(times.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), std::mt19937(42));
    for (std::size_t i : order) expect_bitwise_equal(sgp4.propagate_minutes(times[i]), ascending[i]);
  }
}

TEST(Sgp4Api, ConcurrentCallsGiveTheSerialResults) {
  const Sgp4 sgp4(extra_set("MOLNIYA-LIKE 12H RESONANT"));
  std::vector<double> times;
  for (int k = 0; k < 400; ++k) times.push_back(-20000.0 + 97.3 * k);
  std::vector<TemeState> serial;
  for (double t : times) serial.push_back(sgp4.propagate_minutes(t));
  std::vector<TemeState> parallel(times.size());
  auto work = [&](std::size_t first) {
    for (std::size_t i = first; i < times.size(); i += 2) parallel[i] = sgp4.propagate_minutes(times[i]);
  };
  std::thread a(work, 0), b(work, 1);
  a.join();
  b.join();
  for (std::size_t i = 0; i < times.size(); ++i) expect_bitwise_equal(parallel[i], serial[i]);
}

TEST(Sgp4Api, ZeroMeanMotionIsErrorTwoAtInitialisation) {
  Tle tle = extra_set("ISS-LIKE 51.6 DEG LEO");
  tle.mean_motion_rev_per_day = 0.0;
  try {
    Sgp4 sgp4(tle);
    FAIL() << "expected Sgp4Error";
  } catch (const Sgp4Error& e) {
    EXPECT_EQ(e.code(), kSgp4NegativeMeanMotion);
    EXPECT_EQ(e.minutes_since_epoch(), 0.0);
  }
}

TEST(Sgp4Api, NonFiniteInputsAreInputErrors) {
  const Sgp4 sgp4(extra_set("GEO 24H RESONANT LOW INCL"));
  EXPECT_THROW(sgp4.propagate_minutes(std::numeric_limits<double>::quiet_NaN()), InputError);
  EXPECT_THROW(sgp4.propagate_minutes(std::numeric_limits<double>::infinity()), InputError);
  EXPECT_THROW(sgp4.propagate_minutes(2.0 * Sgp4::kMaxMinutesFromEpoch), InputError);
  Tle tle = extra_set("ISS-LIKE 51.6 DEG LEO");
  tle.eccentricity = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Sgp4 bad(tle), InputError);
}

TEST(Sgp4Api, DecayIsErrorSixWithTimeAndSatelliteInTheMessage) {
  // SGP4-VER.TLE's 28872 (MINOTAUR R/B) decays between 50 and 55 minutes.
  TleParseOptions options;
  options.verify_checksums = false;
  const std::vector<Tle> sets = read_tle_file(kSgp4ApiDir + "SGP4-VER.TLE", options);
  const auto it = std::find_if(sets.begin(), sets.end(), [](const Tle& t) { return t.satnum == 28872; });
  ASSERT_NE(it, sets.end());
  const Sgp4 sgp4(*it);
  EXPECT_NO_THROW(sgp4.propagate_minutes(50.0));
  try {
    sgp4.propagate_minutes(55.0);
    FAIL() << "expected Sgp4Error";
  } catch (const Sgp4Error& e) {
    EXPECT_EQ(e.code(), kSgp4Decayed);
    EXPECT_EQ(e.minutes_since_epoch(), 55.0);
    const std::string what = e.what();
    EXPECT_NE(what.find("28872"), std::string::npos) << what;
    EXPECT_NE(what.find("55.0"), std::string::npos) << what;
    EXPECT_NE(what.find("decayed"), std::string::npos) << what;
  }
  // An Sgp4Error is a NumericalError (the CLI maps it to its exit code).
  EXPECT_THROW(sgp4.propagate_minutes(60.0), NumericalError);
}

}  // namespace
}  // namespace magrec
