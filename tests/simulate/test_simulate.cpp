// The simulator against the independent reference session (shared/reference/session-noisefree:
// a separate Python implementation of the model), the statistics of the noise it adds, its
// determinism, and the validation of CASE.toml.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "magrec/core/error.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/simulate_session.hpp"

using namespace magrec;

namespace {

const std::string kData = std::string(MAGREC_TEST_DATA_DIR) + "/simulate-noisefree";

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// A CASE.toml equivalent to the reference session's truth.json.
std::string reference_case_toml(const nlohmann::json& truth) {
  const auto& p = truth["parameters"];
  const auto& s = truth["initial_state"];
  std::ostringstream t;
  t << "[satellite]\ntle_file = \"" << kData << "/satellite.tle\"\n"
    << "[session]\nt1 = \"" << s["t1"].get<std::string>() << "\"\nspan_min = 20.0\nsteps_s = [5.0]\n"
    << "[truth]\n";
  // JSON's shortest round-trip form of each number is valid TOML.
  for (const char* k : {"lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"})
    t << k << " = " << p[k].dump() << "\n";
  t << "omega_rad_s = " << s["omega_rad_s"].dump() << "\nquaternion = " << s["quaternion"].dump() << "\n";
  return t.str();
}

struct Built {
  SessionCase c;
  std::unique_ptr<MeasurementModel> model;
};

Built build(const SessionCase& c) {
  const std::vector<Tle> sets = parse_tle_text(c.tle_text, c.tle_source);
  const std::vector<double> times = session_sample_times(c);
  auto env = std::make_shared<SessionEnvironment>(Sgp4(sets.front()), IgrfModel::igrf14(), c.t1, times.back());
  return {c, std::make_unique<MeasurementModel>(env, times)};
}

}  // namespace

TEST(Simulate, ReproducesIndependentNoiseFreeSession) {
  const nlohmann::json truth = read_json(kData + "/truth.json");
  const SessionCase c = parse_session_case(reference_case_toml(truth), "reference.toml");
  const Built b = build(c);
  const SimulatedSession s = simulate_session(c, *b.model);
  const MeasurementSeries ref = read_measurements_csv(kData + "/measurements.csv");
  ASSERT_EQ(s.time.size(), ref.size());
  double max_dh = 0.0;
  for (std::size_t n = 0; n < ref.size(); ++n) {
    ASSERT_EQ(s.time[n], ref.time[n]) << n;
    for (int k = 0; k < 3; ++k)
      max_dh = std::max(max_dh, std::abs(s.h_device_nT(k, static_cast<Eigen::Index>(n)) -
                                         ref.h_device_nT(k, static_cast<Eigen::Index>(n))));
  }
  // The reference CSV is rounded to 0.001 nT; the issue asks for ≤ 0.02 nT.
  EXPECT_LE(max_dh, 0.02);
  std::printf("max |h - h_ref| = %.4f nT over %zu samples\n", max_dh, ref.size());

  const auto& states = truth["states"];
  double max_dq = 0.0, max_dw = 0.0;
  for (std::size_t n = 0; n < s.states.size(); ++n) {
    for (int k = 0; k < 4; ++k)
      max_dq = std::max(max_dq, std::abs(s.states[n].q_body_to_teme[k] - states["quaternion"][n][k].get<double>()));
    for (int k = 0; k < 3; ++k)
      max_dw = std::max(max_dw, std::abs(s.states[n].omega_body_rad_s[k] - states["omega_rad_s"][n][k].get<double>()));
  }
  // A quaternion component error of ε is an attitude error of ≤ 2ε rad.
  EXPECT_LE(2 * max_dq, 1e-9);
  EXPECT_LE(max_dw, 1e-9);
  std::printf("max attitude error %.2e rad, max omega error %.2e rad/s\n", 2 * max_dq, max_dw);
}

TEST(Simulate, NoiseHasRequestedSigmaAndBias) {
  const nlohmann::json truth = read_json(kData + "/truth.json");
  std::string toml = reference_case_toml(truth);
  toml.replace(toml.find("span_min = 20.0"), 15, "span_min = 200.0");
  toml.replace(toml.find("steps_s = [5.0]"), 15, "steps_s = [1.0, 2.0]\nseed = 11");
  toml += "[noise]\nsigma_nT = 300.0\nbias_nT = [1500.0, -2500.0, 100000.0]\n";
  const SessionCase c = parse_session_case(toml, "noise.toml");
  const Built b = build(c);
  const SimulatedSession s = simulate_session(c, *b.model);
  const auto n = static_cast<double>(s.t_s.size());
  ASSERT_GT(n, 5000);
  for (int k = 0; k < 3; ++k) {
    const Eigen::VectorXd e = (s.h_device_nT.row(k) - s.h_model_device_nT.row(k)).transpose();
    const double mean = e.sum() / n;
    const double sd = std::sqrt((e.array() - mean).square().sum() / (n - 1));
    // Standard errors: σ/√n for the mean, σ/√(2n) for the standard deviation; allow 4 of them.
    EXPECT_NEAR(mean, c.bias_nT[k], 4 * 300.0 / std::sqrt(n)) << k;
    EXPECT_NEAR(sd, 300.0, 4 * 300.0 / std::sqrt(2 * n)) << k;
  }
  // Steps are 1 s or 2 s, in 10-minute segments.
  for (std::size_t i = 1; i < s.t_s.size(); ++i) {
    const double d = s.t_s[i] - s.t_s[i - 1];
    EXPECT_TRUE(std::abs(d - 1.0) < 1e-9 || std::abs(d - 2.0) < 1e-9 || d < 2.0) << i << " " << d;
  }
}

// A sensor calibration and a bias drift: readings S A h° + Δ + Δ' t + noise, with S applied to the
// noise-free model and the drift growing from t1.
TEST(Simulate, SensorCalibrationAndBiasDrift) {
  const nlohmann::json truth = read_json(kData + "/truth.json");
  std::string toml = reference_case_toml(truth);
  toml += "[noise]\nsigma_nT = 0.0\nbias_nT = [100.0, 0.0, -50.0]\nbias_drift_nT_s = [0.5, -1.0, 0.0]\n";
  toml += "[sensor]\ncalibration = [[1.08, 0.04, -0.1], [0.04, 0.94, 0.02], [-0.1, 0.02, 1.14]]\n";
  const SessionCase c = parse_session_case(toml, "sensor.toml");
  EXPECT_EQ(c.calibration(2, 0), -0.1);
  EXPECT_EQ(c.bias_drift_nT_s[1], -1.0);
  const Built b = build(c);
  const SimulatedSession s = simulate_session(c, *b.model);
  for (std::size_t n = 0; n < s.t_s.size(); n += 17) {
    const Eigen::Vector3d m = s.h_model_device_nT.col(static_cast<Eigen::Index>(n));
    const double t = s.t_s[n];
    const Eigen::Vector3d expected(1.08 * m[0] + 0.04 * m[1] - 0.1 * m[2] + 100.0 + 0.5 * t,
                                   0.04 * m[0] + 0.94 * m[1] + 0.02 * m[2] - 1.0 * t,
                                   -0.1 * m[0] + 0.02 * m[1] + 1.14 * m[2] - 50.0);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.h_device_nT(k, static_cast<Eigen::Index>(n)), expected[k], 1e-8) << n;
  }
  std::string bad =
      reference_case_toml(truth) + "[sensor]\ncalibration = [[1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n";
  EXPECT_THROW(parse_session_case(bad, "bad.toml"), InputError);
  bad = reference_case_toml(truth) + "[sensor]\ncalibration = [[10.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n";
  EXPECT_THROW(parse_session_case(bad, "bad.toml"), InputError);
}

TEST(Simulate, DeterministicForSeedGapsAndThinning) {
  const nlohmann::json truth = read_json(kData + "/truth.json");
  std::string toml = reference_case_toml(truth);
  toml.replace(toml.find("span_min = 20.0"), 15, "span_min = 60.0\nN = 500\ngaps = 2\nseed = 5");
  toml += "[noise]\nsigma_nT = 50.0\noutlier_fraction = 0.01\n";
  const SessionCase c = parse_session_case(toml, "gaps.toml");
  const std::vector<double> t1 = session_sample_times(c), t2 = session_sample_times(c);
  EXPECT_EQ(t1, t2);
  ASSERT_EQ(t1.size(), 500u);
  EXPECT_EQ(t1.front(), 0.0);
  EXPECT_NEAR(t1.back(), 3600.0, 5.0);
  double max_gap = 0;
  for (std::size_t i = 1; i < t1.size(); ++i) max_gap = std::max(max_gap, t1[i] - t1[i - 1]);
  EXPECT_GT(max_gap, 0.01 * 3600.0);  // a telemetry gap is there
  const Built b = build(c);
  const SimulatedSession s1 = simulate_session(c, *b.model), s2 = simulate_session(c, *b.model);
  EXPECT_EQ(s1.h_device_nT, s2.h_device_nT);
  EXPECT_EQ(std::count(s1.outlier.begin(), s1.outlier.end(), true), 5);
  SessionCase other = c;
  other.seed = 6;
  EXPECT_NE(session_sample_times(other), t1);

  // [noise] seed reseeds the noise alone: same times and model values, different noise; the
  // session seed stays the default (the example's files do not change).
  std::string reseeded_toml = toml;
  reseeded_toml.replace(reseeded_toml.find("[noise]\n"), 8, "[noise]\nseed = 99\n");
  const SessionCase reseeded = parse_session_case(reseeded_toml, "gaps.toml");
  ASSERT_EQ(reseeded.noise_seed, 99u);
  EXPECT_FALSE(c.noise_seed.has_value());
  ASSERT_EQ(session_sample_times(reseeded), t1);
  const SimulatedSession s3 = simulate_session(reseeded, *b.model);
  EXPECT_EQ(s3.h_model_device_nT, s1.h_model_device_nT);
  EXPECT_GT((s3.h_device_nT - s1.h_device_nT).cwiseAbs().maxCoeff(), 10.0);
  SessionCase same = c;
  same.noise_seed = c.seed;
  EXPECT_EQ(simulate_session(same, *b.model).h_device_nT, s1.h_device_nT);
}

TEST(Simulate, CaseValidationNamesTheKey) {
  const nlohmann::json truth = read_json(kData + "/truth.json");
  const std::string good = reference_case_toml(truth);
  EXPECT_NO_THROW(parse_session_case(good, "good.toml"));
  const auto expect_key = [&](std::string text, const std::string& from, const std::string& to,
                              const std::string& key) {
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    try {
      parse_session_case(text, "bad.toml");
      ADD_FAILURE() << "no error for " << to;
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().field, key) << e.what();
      EXPECT_EQ(e.where().file, "bad.toml");
    }
  };
  expect_key(good, "lambda = 1.15", "lambda = 3.5", "truth.lambda");  // I1 > I2 + I3
  expect_key(good, "lambda = 1.15", "lambda = -1.0", "truth.lambda");
  expect_key(good, "quaternion = [", "quaternion = [0, 0, 0, 0]\nxquaternion = [", "truth.quaternion");
  expect_key(good, "span_min = 20.0", "span_min = 0.0", "session.span_min");
  expect_key(good, "span_min = 20.0", "span_min = -3", "session.span_min");
  expect_key(good, "steps_s = [5.0]", "steps_s = []", "session.steps_s");
  expect_key(good, "steps_s = [5.0]", "steps_s = [5.0]\nspan_mni = 3", "session.span_mni");
  expect_key(good, "t1 = \"", "t1 = \"2013-02-30T00:00:00Z\"\nxt1 = \"", "session.t1");
  expect_key(good, "omega_rad_s = [", "omega_rad_s = 3\nxomega = [", "truth.omega_rad_s");
}
