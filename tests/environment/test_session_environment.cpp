// SessionEnvironment's interpolation against direct SGP4 + IGRF evaluation (issue 3: ≤ 1 m and
// ≤ 0.01 nT per component), at random instants and at the interval ends, for a LEO session of
// 12 h (the Aist-like orbit) and a low, fast orbit where the field changes fastest.
#include <random>

#include <gtest/gtest.h>

#include "magrec/environment/session_environment.hpp"
#include "magrec/orbit/tle.hpp"

using namespace magrec;

namespace {

void check_interpolation(const Tle& tle, const UtcInstant& t1, double span_s, double* max_dr_m, double* max_dh_nT) {
  const SessionEnvironment env(Sgp4(tle), IgrfModel::igrf14(), t1, span_s);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> uniform(0.0, span_s);
  std::vector<double> times = {0.0, 1e-3, span_s - 1e-3, span_s};
  for (int i = 0; i < 3000; ++i) times.push_back(uniform(rng));
  *max_dr_m = 0.0;
  *max_dh_nT = 0.0;
  for (double t : times) {
    Eigen::Vector3d r, h;
    env.evaluate(t, r, h);
    const EnvironmentSample direct = env.evaluate_direct(t);
    for (int k = 0; k < 3; ++k) {
      *max_dr_m = std::max(*max_dr_m, std::abs(r[k] - direct.r_teme_km[k]) * 1e3);
      *max_dh_nT = std::max(*max_dh_nT, std::abs(h[k] - direct.h_teme_nT[k]));
    }
  }
}

}  // namespace

TEST(SessionEnvironment, InterpolationMatchesDirectEvaluationAistOrbit) {
  const std::vector<Tle> sets = read_tle_file(std::string(MAGREC_TEST_DATA_DIR) + "/environment/aist-synthetic.tle");
  double dr = 0, dh = 0;
  check_interpolation(sets.front(), UtcInstant::parse("2013-05-16T20:25:29Z"), 12 * 3600.0, &dr, &dh);
  EXPECT_LE(dr, 1.0);
  EXPECT_LE(dh, 0.01);
  RecordProperty("max_dr_m", std::to_string(dr));
  RecordProperty("max_dh_nT", std::to_string(dh));
  std::printf("Aist-like 12 h: max |dr| = %.3g m, max |dh| = %.3g nT per component\n", dr, dh);
}

TEST(SessionEnvironment, InterpolationMatchesDirectEvaluationLowOrbit) {
  // A 300-km, 97-deg orbit: the fastest-varying field a LEO satellite sees.
  const Tle tle = parse_tle("1 99999U 24001A   24100.50000000  .00010000  00000-0  10000-3 0  9999",
                            "2 99999  97.0000  10.0000 0001000  90.0000 270.0000 16.00000000    11");
  double dr = 0, dh = 0;
  check_interpolation(tle, UtcInstant::parse("2024-04-09T13:00:00Z"), 6 * 3600.0, &dr, &dh);
  EXPECT_LE(dr, 1.0);
  EXPECT_LE(dh, 0.01);
  std::printf("300-km polar 6 h: max |dr| = %.3g m, max |dh| = %.3g nT per component\n", dr, dh);
}

// At the nodes the interpolant is the node value (the SGP4 + IGRF evaluation) exactly, whichever
// side it is approached from: x at the node and 1e-12 node steps before it, where the other
// interval's weights apply. Over the whole grid, the margin's intervals (whose 8 nodes are not
// centred on them) included, and far below the 1-m / 0.01-nT bound of the tests above, which a
// wrongly placed node window would pass inside the session.
TEST(SessionEnvironment, InterpolantTakesTheNodeValuesFromBothSides) {
  const std::vector<Tle> sets = read_tle_file(std::string(MAGREC_TEST_DATA_DIR) + "/environment/aist-synthetic.tle");
  const SessionEnvironment env(Sgp4(sets.front()), IgrfModel::igrf14(), UtcInstant::parse("2013-05-16T20:25:29Z"),
                               3600.0);
  const double step = env.node_step_s();
  double max_dr_m = 0.0, max_dh_nT = 0.0;
  int nodes = 0;
  for (double t_node = -3.0 * step; t_node <= 3600.0 + 3.0 * step + 1e-9; t_node += step, ++nodes) {
    const EnvironmentSample direct = env.evaluate_direct(t_node);
    for (double t : {t_node, t_node - 1e-12 * step}) {
      if (t < -3.0 * step) continue;
      Eigen::Vector3d r, h;
      env.evaluate(t, r, h);
      for (int k = 0; k < 3; ++k) {
        max_dr_m = std::max(max_dr_m, std::abs(r[k] - direct.r_teme_km[k]) * 1e3);
        max_dh_nT = std::max(max_dh_nT, std::abs(h[k] - direct.h_teme_nT[k]));
      }
    }
  }
  EXPECT_EQ(nodes, 3600 / 20 + 1 + 6);
  EXPECT_LE(max_dr_m, 1e-6);  // the 2e-11-s offset moves r by 1.5e-7 m, h by 1e-9 nT
  EXPECT_LE(max_dh_nT, 1e-6);
  std::printf("at the nodes: max |dr| = %.3g m, max |dh| = %.3g nT per component\n", max_dr_m, max_dh_nT);
}

TEST(SessionEnvironment, RejectsBadSpanAndOutsideEvaluation) {
  const std::vector<Tle> sets = read_tle_file(std::string(MAGREC_TEST_DATA_DIR) + "/environment/aist-synthetic.tle");
  const UtcInstant t1 = UtcInstant::parse("2013-05-16T20:25:29Z");
  EXPECT_THROW(SessionEnvironment(Sgp4(sets.front()), IgrfModel::igrf14(), t1, 0.0), InputError);
  EXPECT_THROW(SessionEnvironment(Sgp4(sets.front()), IgrfModel::igrf14(), t1, -5.0), InputError);
  const SessionEnvironment env(Sgp4(sets.front()), IgrfModel::igrf14(), t1, 600.0);
  Eigen::Vector3d r, h;
  EXPECT_THROW(env.evaluate(1e6, r, h), NumericalError);
  EXPECT_NO_THROW(env.evaluate(600.0 + env.node_step_s(), r, h));
}
