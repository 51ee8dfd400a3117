// report.json: exactly the keys of docs/design.md §4.3, values and units, null sigmas for fixed
// parameters; the `--initial` reader on a truth.json made by an independent implementation, on a
// report (round trip), and its errors with file, line and field. Units: rad, rad/s, seed, nT.
#include <gtest/gtest.h>

#include <cmath>

#include <fstream>
#include <set>

#include "magrec/core/error.hpp"
#include "magrec/io/report_json.hpp"
#include "magrec/version.hpp"
#include "toy_models.hpp"

namespace magrec {
namespace {

FitResult small_fit() {
  const test::LinearToyModel model(50, 17);
  RotationalState s;
  s.omega_body_rad_s = Eigen::Vector3d(0.01, 0.02, -0.03);
  s.q_body_to_teme = Eigen::Vector4d(0.5, 0.5, -0.5, 0.5);
  ModelParameters p;
  p.lambda = 1.226;
  p.mu = 0.306;
  const Eigen::Matrix3Xd h = test::simulate(model, s, p, Eigen::Vector3d(100, 200, 300), 10.0, 1);
  FitOptions options;
  options.fixed = FixedParameters::parse("attitude,gamma=0.01,p3");
  return fit(model, h, InitialGuess{s, p}, options);
}

TEST(ReportJson, HasExactlyTheDesignKeys) {
  const FitResult r = small_fit();
  Tle tle;
  tle.name = "AIST";
  tle.catalog_number = "39133";
  tle.epoch = r.t1;
  tle.line1 = "1 ...";
  tle.line2 = "2 ...";
  ReportContext context;
  context.tle = &tle;
  context.extra_warnings = {"TLE is old"};
  const nlohmann::json j = report_to_json(r, context);
  std::set<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.insert(k);
  EXPECT_EQ(keys, (std::set<std::string>{"magrec_version",
                                         "N",
                                         "t1",
                                         "tN",
                                         "sigma_nT",
                                         "phi_nT2",
                                         "degrees_of_freedom",
                                         "bias_nT",
                                         "converged",
                                         "iterations",
                                         "parameters",
                                         "initial_state",
                                         "fixed",
                                         "undetermined",
                                         "parameter_order",
                                         "covariance",
                                         "correlation",
                                         "calibration",
                                         "tle",
                                         "warnings"}));
  EXPECT_DOUBLE_EQ(j["phi_nT2"].get<double>(), r.phi_nT2);
  EXPECT_DOUBLE_EQ(j["degrees_of_freedom"].get<double>(), r.degrees_of_freedom);
  EXPECT_NEAR(j["sigma_nT"].get<double>(), std::sqrt(r.phi_nT2 / r.degrees_of_freedom), 1e-9 * r.sigma_nT);
  // The version of the program that wrote the report: project(VERSION) through magrec/version.hpp.
  EXPECT_EQ(j["magrec_version"], std::string(magrec::kVersionString));
  EXPECT_EQ(j["magrec_version"], std::to_string(magrec::kVersionMajor) + "." + std::to_string(magrec::kVersionMinor) +
                                     "." + std::to_string(magrec::kVersionPatch));
  // The calibration block of a fit without one: S = I, not estimated; the bias's σ.
  EXPECT_EQ(j["calibration"]["mode"], "none");
  EXPECT_EQ(j["calibration"]["matrix"][1][1], 1.0);
  EXPECT_TRUE(j["calibration"]["matrix_sigma"][0][0].is_null());
  EXPECT_TRUE(j["calibration"]["bias_drift_nT_s"].is_null());
  EXPECT_EQ(j["calibration"]["terms"], (std::vector<std::string>{"bias1", "bias2", "bias3"}));
  EXPECT_DOUBLE_EQ(j["calibration"]["bias_sigma_nT"][2].get<double>(), r.bias_sigma_nT[2]);
  EXPECT_EQ(j["calibration"]["correlation_with_parameters"][0].size(), static_cast<std::size_t>(r.num_free));
  std::set<std::string> params;
  for (const auto& [k, v] : j["parameters"].items()) {
    params.insert(k);
    std::set<std::string> fields;
    for (const auto& [f, x] : v.items()) fields.insert(f);
    EXPECT_EQ(fields, (std::set<std::string>{"value", "sigma", "unit"})) << k;
  }
  EXPECT_EQ(params, (std::set<std::string>{"lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"}));
  std::set<std::string> state;
  for (const auto& [k, v] : j["initial_state"].items()) state.insert(k);
  EXPECT_EQ(state, (std::set<std::string>{"t1", "omega_rad_s", "quaternion", "omega_sigma_rad_s"}));

  EXPECT_EQ(j["N"], 50);
  EXPECT_EQ(j["t1"], "2000-01-01T00:00:00.000Z");
  EXPECT_EQ(j["tN"], "2000-01-01T00:08:10.000Z");
  EXPECT_TRUE(j["parameters"]["gamma"]["sigma"].is_null());
  EXPECT_EQ(j["parameters"]["gamma"]["value"], 0.01);
  EXPECT_EQ(j["parameters"]["gamma"]["unit"], "rad");
  EXPECT_TRUE(j["parameters"]["p3"]["sigma"].is_null());
  EXPECT_EQ(j["parameters"]["p1"]["unit"], "0.1 g^-1/2 cm^1/2 s^-1");
  EXPECT_DOUBLE_EQ(j["parameters"]["lambda"]["sigma"].get<double>(), r.sigma[kLambda]);
  EXPECT_EQ(j["parameters"]["mu"]["unit"], "1");
  EXPECT_EQ(j["initial_state"]["quaternion"].size(), 4u);
  EXPECT_DOUBLE_EQ(j["initial_state"]["omega_sigma_rad_s"][1].get<double>(), r.sigma[kOmega2]);
  EXPECT_EQ(j["parameter_order"].size(), static_cast<std::size_t>(r.num_free));
  EXPECT_EQ(j["parameter_order"][0], "omega1");
  EXPECT_EQ(j["covariance"].size(), static_cast<std::size_t>(r.num_free));
  EXPECT_EQ(j["covariance"][0].size(), static_cast<std::size_t>(r.num_free));
  EXPECT_DOUBLE_EQ(j["correlation"][2][2].get<double>(), 1.0);
  EXPECT_EQ(j["tle"]["name"], "AIST");
  EXPECT_NEAR(j["tle"]["age_days"].get<double>(), 245.0 / 86400.0, 1e-12);
  EXPECT_EQ(j["warnings"].back(), "TLE is old");
  EXPECT_EQ(j["bias_nT"].size(), 3u);
  EXPECT_EQ(j["converged"], true);
}

TEST(ReportJson, ReportRoundTripsThroughTheInitialReader) {
  const FitResult r = small_fit();
  const std::string text = report_to_json(r).dump(1);
  const InitialValues v = parse_initial_json(text, "report.json");
  EXPECT_TRUE(v.has_initial_state);
  ASSERT_TRUE(v.t1.has_value());
  EXPECT_EQ(*v.t1, r.t1);
  EXPECT_EQ(v.guess.parameters.lambda, r.parameters.lambda);
  EXPECT_EQ(v.guess.parameters.gamma_rad, 0.01);
  EXPECT_EQ(v.guess.parameters.p_seed[1], r.parameters.p_seed[1]);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(v.guess.state.omega_body_rad_s[i], r.initial_state.omega_body_rad_s[i]);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(v.guess.state.q_body_to_teme[i], r.initial_state.q_body_to_teme[i], 1e-16);
}

TEST(ReportJson, ReadsAnIndependentTruthFile) {
  const std::string path = std::string(MAGREC_TEST_DATA_DIR) + "/estimate/truth-noisefree.json";
  const InitialValues v = read_initial_json(path);
  EXPECT_TRUE(v.has_initial_state);
  EXPECT_EQ(v.guess.parameters.lambda, 1.15);
  EXPECT_EQ(v.guess.parameters.mu, 0.25);
  EXPECT_EQ(v.guess.parameters.gamma_rad, 0.03);
  EXPECT_EQ(v.guess.parameters.alpha_rad, -0.08);
  EXPECT_EQ(v.guess.parameters.beta_rad, 0.12);
  EXPECT_EQ(v.guess.parameters.p_seed[0], 0.00012);
  EXPECT_EQ(v.guess.parameters.p_seed[2], -0.0001);
  EXPECT_EQ(v.guess.state.omega_body_rad_s[1], 0.025);
  EXPECT_NEAR(v.guess.state.q_body_to_teme[3], 0.5810468272831242, 1e-15);
  ASSERT_TRUE(v.t1.has_value());
  EXPECT_EQ(v.t1->iso8601(3), "2013-05-16T12:30:00.000Z");
  for (int j = kP1; j < kNumFitParameters; ++j)
    EXPECT_EQ(v.given[static_cast<std::size_t>(j)], j != kEpsilon && j != kEpsilonRate)
        << fit_parameter_names()[static_cast<std::size_t>(j)];
  EXPECT_EQ(v.guess.parameters.torque_axis, 0);  // a file without a constant torque
}

TEST(ReportJson, ValueObjectsAndPartialFiles) {
  const InitialValues v = parse_initial_json(R"({"parameters": {"lambda": {"value": 1.3}, "mu": 0.1}})");
  EXPECT_FALSE(v.has_initial_state);
  EXPECT_EQ(v.guess.parameters.lambda, 1.3);
  EXPECT_EQ(v.guess.parameters.mu, 0.1);
  EXPECT_TRUE(v.given[kLambda]);
  EXPECT_FALSE(v.given[kGamma]);
}

void expect_input_error(const std::string& text, int line, const std::string& field) {
  try {
    parse_initial_json(text, "init.json");
    ADD_FAILURE() << "no error for " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, "init.json");
    EXPECT_EQ(e.where().line, line) << e.what();
    EXPECT_EQ(e.where().field, field) << e.what();
  }
}

TEST(ReportJson, BadInitialFilesNameLineAndField) {
  expect_input_error("{\n \"parameters\": {\n  \"lambda\": \"x\"\n }\n}", 3, "lambda");
  expect_input_error("{\n \"parameters\": {\n  \"nu\": 1\n }\n}", 3, "parameters.nu");
  expect_input_error("{\n \"initial_state\": {\n  \"omega_rad_s\": [1, 2],\n  \"quaternion\": [1,0,0,0]\n }\n}", 3,
                     "initial_state.omega_rad_s");
  expect_input_error("{\n \"initial_state\": {\n  \"omega_rad_s\": [1, 2, 3],\n  \"quaternion\": [0,0,0,0]\n }\n}", 4,
                     "initial_state.quaternion");
  expect_input_error("{\n \"parameters\": {\n  \"lambda\": 1,\n }\n}", 4, "");
  expect_input_error("[1, 2]", 1, "");
  EXPECT_THROW(read_initial_json("/nonexistent/init.json"), InputError);
}

}  // namespace
}  // namespace magrec
