// Simulated missions (simulate/mission.hpp) and the joint fit on them: the plan is deterministic
// and session k does not depend on how many follow; the element sets moved to each session keep
// the orbit SGP4 propagates (the plane within 0.005° per day of the move); bad [mission] tables
// are refused; the manifest written with the sessions reads back (io/batch_manifest.hpp, magrec
// batch's reader); and on missions of K = 5,
// 10 and 20 similar sessions the joint fit's shared parameters stay within 3σ of the truth while
// their σ falls as 1/√K, as the sum of the sessions' own information predicts. The bundled
// example (examples/mission/) is what `magrec simulate --mission` writes from its case.
// Units: UTC, s, rad, rad/s, nT (D), seed units for p.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "common/cli_runner.hpp"
#include "magrec/core/angle_units.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/joint_fit.hpp"
#include "magrec/frames/rotations.hpp"
#include "magrec/io/batch_manifest.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/io/simulation_files.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/simulate/mission.hpp"

namespace magrec {
// Helpers under a name of their own (a unity build compiles several test files together).
namespace mission_test {

const std::string kSource = std::string(MAGREC_SOURCE_DATA_DIR) + "/..";

// Similar sessions of the example satellite: 20 min at 10 s (121 samples), 100 nT, the same
// body-frame rate direction and |ω| within 5 %, random attitudes, biases 300 nT apart.
std::string similar_mission_toml() {
  return "[satellite]\ntle_file = \"" + kSource +
         "/examples/mission/satellite-synthetic.tle\"\n"
         "[session]\nt1 = \"2013-05-16T20:25:29Z\"\nspan_min = 20.0\nsteps_s = [10.0]\nseed = 42\n"
         "[truth]\nlambda = 1.226\nmu = 0.306\ngamma = 0.024\nalpha = 0.160\nbeta = -0.191\n"
         "p1 = 4.0e-5\np2 = -2.5e-5\np3 = 6.0e-5\n"
         "omega_rad_s = [0.020, -0.035, 0.050]\nquaternion = [0.502519, 0.301511, -0.703526, 0.402015]\n"
         "[noise]\nsigma_nT = 100.0\nbias_nT = [1.0e4, -6.0e3, 3.0e3]\n"
         "[mission]\nsessions = 20\ninterval_days = 1.5\njitter_h = 6.0\nomega_scatter = 0.05\n"
         "random_omega_direction = false\nrandom_attitude = true\nbias_scatter_nT = 300.0\ntle_age_h = 8.0\nseed = 5\n";
}

TEST(Mission, PlanIsDeterministicAndSessionsDoNotDependOnTheCount) {
  const MissionCase mission = parse_mission_case(similar_mission_toml(), "similar.toml");
  const std::vector<MissionSessionPlan> three = plan_mission(mission, 3);
  const std::vector<MissionSessionPlan> five = plan_mission(mission, 5);
  ASSERT_EQ(three.size(), 3u);
  ASSERT_EQ(five.size(), 5u);
  EXPECT_EQ(five[0].id, "s01");
  EXPECT_EQ(five[4].id, "s05");
  for (std::size_t k = 0; k < 3; ++k) {
    const SessionCase& a = three[k].session_case;
    const SessionCase& b = five[k].session_case;
    EXPECT_EQ(a.t1, b.t1);
    EXPECT_TRUE(a.initial.omega_body_rad_s == b.initial.omega_body_rad_s);
    EXPECT_TRUE(a.initial.q_body_to_teme == b.initial.q_body_to_teme);
    EXPECT_TRUE(a.bias_nT == b.bias_nT);
    EXPECT_EQ(three[k].tle.line1, five[k].tle.line1);
    EXPECT_EQ(three[k].tle.line2, five[k].tle.line2);
  }
  // Session 1 is the case itself; the constants are the case's in every session.
  EXPECT_EQ(five[0].session_case.t1, mission.base.t1);
  EXPECT_TRUE(five[0].session_case.initial.omega_body_rad_s == mission.base.initial.omega_body_rad_s);
  const double rate = mission.base.initial.omega_body_rad_s.norm();
  for (std::size_t k = 1; k < 5; ++k) {
    const SessionCase& c = five[k].session_case;
    EXPECT_EQ(c.truth.lambda, mission.base.truth.lambda);
    EXPECT_EQ(c.truth.beta_rad, mission.base.truth.beta_rad);
    EXPECT_EQ(c.sigma_nT, mission.base.sigma_nT);
    EXPECT_TRUE(c.truth.p_seed == mission.base.truth.p_seed);  // dipole_scatter = 0
    // The start: k · 1.5 days ± 6 h, whole seconds after the first.
    const double offset_s = c.t1.seconds_since(mission.base.t1);
    EXPECT_LE(std::abs(offset_s - static_cast<double>(k) * 1.5 * 86400.0), 6.0 * 3600.0);
    EXPECT_EQ(offset_s, std::round(offset_s));
    // The same body-frame direction, |ω| within 4σ of 5 %.
    EXPECT_NEAR(c.initial.omega_body_rad_s.normalized().dot(mission.base.initial.omega_body_rad_s / rate), 1.0, 1e-12);
    EXPECT_LT(std::abs(c.initial.omega_body_rad_s.norm() / rate - 1.0), 0.2);
    EXPECT_NEAR(c.initial.q_body_to_teme.norm(), 1.0, 1e-12);
    EXPECT_GT((c.initial.q_body_to_teme - mission.base.initial.q_body_to_teme).norm(), 1e-3);
    // The element set's epoch 8 h before the start (to the 8 decimals of a day: 0.9 ms).
    EXPECT_NEAR(c.t1.seconds_since(five[k].tle.epoch), 8.0 * 3600.0, 1e-3);
    EXPECT_TRUE(five[k].tle.checksums_ok);
  }
}

// The moved element set against SGP4 itself: the orbit plane SGP4 propagates from the case's set
// over up to 30 days and the plane of the moved set at its epoch agree (the node's J2 rate is some
// 5°/day here, so a wrong rate or sign would be degrees off); so do the semi-major axis and the
// eccentricity, which the move keeps. The position along the orbit is not compared: SGP4's mean
// motion differs from the TLE's (Kozai) one at the 1e-3 level, which over hundreds of revolutions
// moves the satellite along its orbit; the simulation uses the moved set consistently.
TEST(Mission, MovedElementSetsKeepTheOrbitSgp4Propagates) {
  const std::vector<Tle> sets = read_tle_file(kSource + "/examples/mission/satellite-synthetic.tle");
  const Tle& original = sets.front();
  const Sgp4 from_original(original);
  for (double days : {0.0, 1.0, 7.0, 30.0}) {
    const UtcInstant epoch = original.epoch.plus_seconds(days * 86400.0);
    const Tle moved = shift_tle_epoch(original, epoch);
    EXPECT_NEAR(moved.epoch.seconds_since(epoch), 0.0, 1e-3);
    const Sgp4 from_moved(moved);
    const auto a = from_original.propagate(epoch);
    const auto b = from_moved.propagate(epoch);
    const Eigen::Vector3d n_a = a.r_km.cross(a.v_km_s).normalized();
    const Eigen::Vector3d n_b = b.r_km.cross(b.v_km_s).normalized();
    // The move uses J2's first-order secular rates; SGP4 adds second-order (J2², J4) terms, some
    // 1e-3 of the node's 5°/day: up to 0.005°/day apart (measured 0.002°/day).
    EXPECT_LT(std::acos(std::min(1.0, n_a.dot(n_b))) * kDegPerRad, 1e-6 + 0.005 * days) << days << " days";
    EXPECT_NEAR(a.r_km.norm(), b.r_km.norm(), days == 0.0 ? 1e-6 : 30.0) << days << " days";
    if (days == 0.0) {
      EXPECT_EQ(moved.line1, original.line1.substr(0, 69));
      EXPECT_EQ(moved.line2, original.line2.substr(0, 69));
    }
  }
}

TEST(Mission, RefusesBadMissionTables) {
  const std::string base = similar_mission_toml();
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string s = base;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  EXPECT_THROW(parse_mission_case(with("sessions = 20", "sessions = 0"), "m.toml"), InputError);
  EXPECT_THROW(parse_mission_case(with("seed = 5", "seed = 5\ncolour = 1"), "m.toml"), InputError);
  EXPECT_THROW(parse_mission_case(with("interval_days = 1.5", "interval_days = 0.01"), "m.toml"), InputError);
  EXPECT_THROW(parse_mission_case(with("random_attitude = true", "random_attitude = 1"), "m.toml"), InputError);
  // A plain session case refuses the [mission] table: a mission is never simulated as one session.
  EXPECT_THROW(parse_session_case(base, "m.toml"), InputError);
  try {
    parse_mission_case(with("omega_scatter = 0.05", "omega_scatter = -1"), "m.toml");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "mission.omega_scatter");
    EXPECT_GT(e.where().line, 0);
  }
}

// Written with the sessions, read back by magrec batch's reader: ids, files, windows.
TEST(Mission, ManifestReadsBack) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "magrec_mission_manifest_test";
  std::filesystem::remove_all(dir);
  const MissionCase mission = parse_mission_case(similar_mission_toml(), "similar.toml");
  const std::vector<SimulatedMissionSession> sims = simulate_mission(mission, 2);
  const std::string path = write_simulated_mission(dir.string(), mission, sims);
  const BatchManifest m = read_batch_manifest(path);
  ASSERT_EQ(m.sessions.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const BatchManifestEntry& s = m.sessions[k];
    EXPECT_EQ(s.id, sims[k].plan.id);
    EXPECT_TRUE(std::filesystem::exists(s.measurements_path)) << s.measurements_path;
    EXPECT_TRUE(std::filesystem::exists(s.tle_path)) << s.tle_path;
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(s.measurements_path).parent_path() / "truth.json"));
    ASSERT_TRUE(s.from && s.to);
    EXPECT_EQ(*s.from, sims[k].data.time.front());
    EXPECT_EQ(*s.to, sims[k].data.time.back());
  }
  // The session's files are those `magrec simulate` writes for its case.
  const std::vector<Tle> tle = read_tle_file(m.sessions[1].tle_path);
  EXPECT_EQ(tle.front().line1, sims[1].plan.tle.line1);
  std::filesystem::remove_all(dir);
}

// The marginal information of the shared parameters from one fit: the inverse of their covariance
// block, divided by that fit's σ² (the Jacobian's part alone).
Eigen::MatrixXd shared_information(const FitResult& r, const std::vector<int>& shared) {
  const auto n = static_cast<Eigen::Index>(shared.size());
  Eigen::MatrixXd block(n, n);
  for (Eigen::Index a = 0; a < n; ++a) {
    for (Eigen::Index b = 0; b < n; ++b) {
      const auto ia = std::find(r.free_indices.begin(), r.free_indices.end(), shared[static_cast<std::size_t>(a)]) -
                      r.free_indices.begin();
      const auto ib = std::find(r.free_indices.begin(), r.free_indices.end(), shared[static_cast<std::size_t>(b)]) -
                      r.free_indices.begin();
      block(a, b) = r.covariance(ia, ib);
    }
  }
  return block.inverse() * (r.sigma_nT * r.sigma_nT);
}

// K = 5, 10, 20 similar sessions (the first K of one mission), started off the truth. Two
// predictions, both from outside the joint fit:
//  - the truth: every shared estimate within 3σ of it;
//  - the information adds up: the joint covariance of the shared parameters is σ² (Σ_k I_k)⁻¹,
//    I_k the marginal information of session k's own single-session fit (Schur complement over
//    its own parameters). Checked to 3 % (the fits linearise at different points).
//  - hence σ_K/σ_5 = √(5/K) exactly when the sessions carry equal information. Here they differ by
//    their attitude and start (the single fits' 1/σ² vary between sessions with a coefficient of
//    variation c ≈ 0.4, measured below from the single fits). With the first 5 of the K sessions
//    in both, σ_K/σ_5 = √(5/K) √(mean of 5 / mean of K), whose relative departure from √(5/K) has
//    a standard deviation of about ½ c √(1/5 − 1/K); the tolerance is 3 of those (0.20 for K = 10,
//    0.25 for K = 20 at c = 0.43). A σ that did not fall would be 40–100 % off.
TEST(JointMission, SharedParametersStayWithinThreeSigmaAndSigmaFallsAsOneOverRootK) {
  const MissionCase mission = parse_mission_case(similar_mission_toml(), "similar.toml");
  const std::vector<SimulatedMissionSession> sims = simulate_mission(mission, 20);
  const ModelParameters& truth = mission.base.truth;
  const std::vector<int> shared = {kLambda, kMu, kGamma, kAlpha, kBeta};
  const std::array<double, 5> truth_shared = {truth.lambda, truth.mu, truth.gamma_rad, truth.alpha_rad, truth.beta_rad};

  std::vector<JointSession> sessions;
  std::vector<Eigen::MatrixXd> information;
  std::vector<std::array<double, 5>> single_sigma;
  for (const SimulatedMissionSession& s : sims) {
    const SessionCase& c = s.plan.session_case;
    auto model = std::make_shared<MeasurementForwardModel>(*s.model);
    InitialGuess start{c.initial, c.truth};
    start.state.q_body_to_teme = quaternion_multiply(
        c.initial.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.01, 0.02)));
    start.state.omega_body_rad_s *= 1.0003;
    start.parameters.lambda += 0.005;
    start.parameters.mu -= 0.005;
    start.parameters.gamma_rad = start.parameters.alpha_rad = start.parameters.beta_rad = 0.0;
    start.parameters.p_seed *= 0.8;
    sessions.push_back(JointSession{s.plan.id, model, s.data.h_device_nT, start, {}, {}});
    const FitResult single = fit(*model, s.data.h_device_nT, start);
    ASSERT_TRUE(single.converged) << s.plan.id << ": " << single.termination;
    information.push_back(shared_information(single, shared));
    std::array<double, 5> sig{};
    for (std::size_t a = 0; a < 5; ++a) sig[a] = single.sigma[static_cast<std::size_t>(shared[a])];
    single_sigma.push_back(sig);
  }
  // The spread of the sessions' information (coefficient of variation of 1/σ²), for the tolerance.
  std::array<double, 5> variation{};
  for (std::size_t a = 0; a < 5; ++a) {
    double mean = 0.0, mean2 = 0.0;
    for (const auto& s : single_sigma) {
      mean += 1.0 / (s[a] * s[a]) / 20.0;
      mean2 += 1.0 / std::pow(s[a], 4) / 20.0;
    }
    variation[a] = std::sqrt(mean2 - mean * mean) / mean;
    std::cout << fit_parameter_names()[static_cast<std::size_t>(shared[a])]
              << ": coefficient of variation of the sessions' 1/sigma^2 " << variation[a] << "\n";
  }

  std::map<int, JointFitResult> joint;
  for (int k : {5, 10, 20}) {
    const std::vector<JointSession> first(sessions.begin(), sessions.begin() + k);
    JointFitResult r = joint_fit(first, JointFitOptions{});
    ASSERT_TRUE(r.converged) << "K = " << k << ": " << r.termination;
    ASSERT_EQ(r.shared_indices, shared);
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(5, 5);
    for (int s = 0; s < k; ++s) sum += information[static_cast<std::size_t>(s)];
    const Eigen::MatrixXd predicted = sum.inverse() * (r.sigma_nT * r.sigma_nT);
    std::cout << "K = " << k << ": sigma " << r.sigma_nT << " nT, " << r.iterations << " iterations\n";
    for (std::size_t a = 0; a < 5; ++a) {
      const auto ai = static_cast<Eigen::Index>(a);
      const double z = (r.shared_value[ai] - truth_shared[a]) / r.shared_sigma[ai];
      EXPECT_LT(std::abs(z), 3.0) << r.shared_names[a] << ", K = " << k;
      EXPECT_NEAR(r.shared_sigma[ai] / std::sqrt(predicted(ai, ai)), 1.0, 0.03) << r.shared_names[a] << ", K = " << k;
      std::cout << "  " << r.shared_names[a] << " " << r.shared_value[ai] << " +- " << r.shared_sigma[ai] << " (z " << z
                << ", predicted sigma " << std::sqrt(predicted(ai, ai)) << ")\n";
    }
    joint.emplace(k, std::move(r));
  }
  for (int k : {10, 20}) {
    for (std::size_t a = 0; a < 5; ++a) {
      const auto ai = static_cast<Eigen::Index>(a);
      const double ratio = joint.at(k).shared_sigma[ai] / joint.at(5).shared_sigma[ai];
      const double expected = std::sqrt(5.0 / k);
      const double tolerance = 3.0 * 0.5 * variation[a] * std::sqrt(1.0 / 5.0 - 1.0 / k);
      EXPECT_NEAR(ratio / expected, 1.0, tolerance) << joint.at(k).shared_names[a] << ", K = " << k;
      std::cout << "sigma_" << k << "/sigma_5 of " << joint.at(k).shared_names[a] << " " << ratio << " (sqrt(5/K) "
                << expected << ", ratio/sqrt(5/K) - 1 = " << ratio / expected - 1.0 << ", tolerance " << tolerance
                << ")\n";
    }
  }
}

// The bundled example is what the program writes from its case (byte for byte), so its files,
// truth included, come from the code in this tree.
class MissionCli : public test::CliTest {};

TEST_F(MissionCli, BundledExampleIsWhatSimulateWrites) {
  const std::string example = kSource + "/examples/mission";
  const test::CliResult r = run("--quiet simulate --mission " + example + "/case.toml --out " + path("m").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(path("m"))) {
    if (!entry.is_regular_file()) continue;
    const std::filesystem::path rel = std::filesystem::relative(entry.path(), path("m"));
    EXPECT_EQ(test::slurp(entry.path()), test::slurp(std::filesystem::path(example) / rel)) << rel;
  }
  const test::CliResult both = run("simulate --mission " + example + "/case.toml --config " + example +
                                   "/case.toml --out " + path("x").string());
  EXPECT_EQ(both.exit_code, 2);
  const test::CliResult ten =
      run("--quiet simulate --mission " + example + "/case.toml --sessions 7 --out " + path("k").string());
  ASSERT_EQ(ten.exit_code, 0) << ten.err;
  EXPECT_EQ(read_batch_manifest(path("k/manifest.toml").string()).sessions.size(), 7u);
  // magrec batch takes the example's manifest as it is (its reader refuses unknown keys).
  EXPECT_EQ(read_batch_manifest(example + "/manifest.toml").sessions.size(), 5u);
}

}  // namespace mission_test
}  // namespace magrec
