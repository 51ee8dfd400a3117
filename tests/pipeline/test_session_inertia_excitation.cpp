// The session pipeline's word on the inertia (estimate/inertia_excitation.hpp): report.json's
// diagnostics.omega_body_cone_deg and, for a steady spin with λ, μ free, a warning that they are
// weakly determined. Simulated sessions fitted from their truth: an Aist-like tumble (no warning)
// and a 56 deg/s spin about a distinct major axis (the warning; none with λ, μ held).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>

#include "common/aist_case_toml.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/io/simulation_files.hpp"
#include "magrec/pipeline/session.hpp"
#include "magrec/pipeline/session_fit.hpp"
#include "magrec/simulate/simulate_session.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

SessionCase excitation_case(const std::string& omega_rad_s, double lambda, double mu) {
  const std::string example = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16";
  test::AistCase c;
  c.sigma_nT = 100.0;
  c.step_s = 1.0;
  c.lambda = lambda;
  c.mu = mu;
  c.omega_rad_s = omega_rad_s;
  c.bias_nT = "[1200.0, -800.0, 450.0]";
  return parse_session_case(test::aist_case_toml(c), "excitation-case.toml", example);
}

class SessionInertiaExcitation : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("magrec_inertia_excitation_{}", ::getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The report of the case fitted from its truth, with `fix` held.
  nlohmann::json report_of(const SessionCase& c, const std::string& fix = "") {
    const SimulatedCase sim = simulate_case(c);
    write_simulated_session(dir_.string(), c, sim.tle, sim.session);
    SessionFitOptions options;
    options.initial_path = (dir_ / "truth.json").string();
    if (!fix.empty()) options.config.options.fixed = FixedParameters::parse(fix);
    const Session session =
        Session::from_files((dir_ / "measurements.csv").string(), (dir_ / "satellite.tle").string(), options.config);
    const SessionFit fit = fit_session(session, options);
    EXPECT_TRUE(fit.reconstruction.fit.converged);
    return session_report_json(session, fit, options);
  }
  static bool warns_of_inertia(const nlohmann::json& report) {
    for (const auto& w : report["warnings"])
      if (w.get<std::string>().find("inertia ratios are weakly determined") != std::string::npos) return true;
    return false;
  }
  fs::path dir_;
};

TEST_F(SessionInertiaExcitation, ASteadySpinIsSaidToLeaveTheInertiaWeaklyDetermined) {
  // 56 deg/s about x2, the major axis (I = 1.5, 2.2, 1), 0.2 deg/s across.
  const SessionCase spin = excitation_case("[0.0034907, 0.9773844, -0.0034907]", 1.5, 0.8);
  const nlohmann::json r = report_of(spin);
  const double cone = r["diagnostics"]["omega_body_cone_deg"].get<double>();
  EXPECT_LT(cone, 1.0);
  EXPECT_GT(cone, 0.05);
  EXPECT_TRUE(warns_of_inertia(r)) << r["warnings"].dump();
  EXPECT_EQ(r["diagnostics"]["verdict"], "good");  // a warning, not a verdict: the residuals are the noise's

  // The inertia held: nothing to say.
  EXPECT_FALSE(warns_of_inertia(report_of(spin, "lambda=1.5,mu=0.8")));
}

TEST_F(SessionInertiaExcitation, ATumbleIsNot) {
  const nlohmann::json r = report_of(excitation_case("[0.020, -0.035, 0.050]", 1.226, 0.306));
  EXPECT_GT(r["diagnostics"]["omega_body_cone_deg"].get<double>(), 5.0);
  EXPECT_FALSE(warns_of_inertia(r)) << r["warnings"].dump();
}

}  // namespace
}  // namespace magrec
