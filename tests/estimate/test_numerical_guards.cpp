// Numerical guards of the fit (issue 7): a trial step whose model evaluation diverges (a
// NumericalError, or non-finite values) is rejected and the fit goes on; λ, μ never reach the
// model outside the physical domain, even when the data pull them there; nothing non-finite
// reaches report.json. The models are the constant-rate kinematic model wrapped by test doubles
// that fail on demand or depend on λ, μ linearly. Units: nT (D), rad, rad/s, s since t1.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "magrec/core/error.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/kinematic_model.hpp"
#include "magrec/io/report_json.hpp"
#include "toy_models.hpp"

namespace magrec {
namespace {

// kHugeJacobian: a finite model whose Jacobian has one entry of 1e200 (a trial point with an absurd
// dipole): the residual is finite, the QR of the reduced rows overflows.
enum class Failure { kThrow, kNaN, kHugeJacobian };

// Fails the listed evaluations (1-based call numbers) in the chosen way, otherwise the wrapped model.
class FailingModel final : public ForwardModel {
 public:
  FailingModel(const ForwardModel& inner, std::vector<int> failing_calls, Failure how)
      : inner_(inner), failing_(std::move(failing_calls)), how_(how) {}
  UtcInstant t1() const override { return inner_.t1(); }
  const std::vector<double>& times_s() const override { return inner_.times_s(); }
  void predict(const RotationalState& s, const ModelParameters& p, Eigen::Matrix3Xd& h,
               Eigen::MatrixXd* jac) const override {
    int call = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      call = ++calls_;
    }
    inner_.predict(s, p, h, jac);
    if (std::find(failing_.begin(), failing_.end(), call) == failing_.end()) return;
    ++failures_;
    if (how_ == Failure::kThrow) throw NumericalError("test double: the integration diverged");
    if (how_ == Failure::kHugeJacobian) {
      if (jac != nullptr) (*jac)(3 * (h.cols() / 2) + 1, kOmega1) = 1e200;
      return;
    }
    h(1, h.cols() / 2) = std::numeric_limits<double>::quiet_NaN();
  }
  int failures() const { return failures_; }

 private:
  const ForwardModel& inner_;
  std::vector<int> failing_;
  Failure how_;
  mutable std::mutex mutex_;
  mutable int calls_ = 0, failures_ = 0;
};

// The kinematic model plus (λ − 1) a(t) + μ b(t): the data can then pull λ, μ anywhere. Records
// the largest λ(1 − μ) and the extreme μ it was ever evaluated at.
class InertiaSensitiveModel final : public ForwardModel {
 public:
  explicit InertiaSensitiveModel(const ForwardModel& inner) : inner_(inner) {}
  UtcInstant t1() const override { return inner_.t1(); }
  const std::vector<double>& times_s() const override { return inner_.times_s(); }
  void predict(const RotationalState& s, const ModelParameters& p, Eigen::Matrix3Xd& h,
               Eigen::MatrixXd* jac) const override {
    inner_.predict(s, p, h, jac);
    const std::vector<double>& t = times_s();
    for (std::size_t k = 0; k < t.size(); ++k) {
      const Eigen::Vector3d a(800.0 * std::sin(t[k] / 90.0), 500.0 * std::cos(t[k] / 70.0), 300.0);
      const Eigen::Vector3d b(-400.0 * std::cos(t[k] / 50.0), 600.0, 700.0 * std::sin(t[k] / 110.0));
      const auto n = static_cast<Eigen::Index>(k);
      h.col(n) += (p.lambda - 1.0) * a + p.mu * b;
      if (jac != nullptr) {
        jac->block<3, 1>(3 * n, kLambda) = a;
        jac->block<3, 1>(3 * n, kMu) = b;
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    max_edge_ = std::max(max_edge_, p.lambda * (1.0 - p.mu));
    min_lambda_ = std::min(min_lambda_, p.lambda);
    max_abs_mu_ = std::max(max_abs_mu_, std::abs(p.mu));
  }
  double max_edge() const { return max_edge_; }
  double min_lambda() const { return min_lambda_; }
  double max_abs_mu() const { return max_abs_mu_; }

 private:
  const ForwardModel& inner_;
  mutable std::mutex mutex_;
  mutable double max_edge_ = 0.0, min_lambda_ = 1e300, max_abs_mu_ = 0.0;
};

KinematicModel toy_model() {
  std::vector<double> times(300);
  for (std::size_t k = 0; k < times.size(); ++k) times[k] = 4.0 * static_cast<double>(k);
  return KinematicModel(UtcInstant::parse("2013-05-16T20:25:29Z"), times, test::toy_field_samples(times));
}

InitialGuess truth() {
  InitialGuess g;
  g.state.omega_body_rad_s = Eigen::Vector3d(0.02, -0.035, 0.05);
  g.state.q_body_to_teme = Eigen::Vector4d(0.5, -0.3, 0.7, 0.2).normalized();
  g.parameters.gamma_rad = 0.024;
  g.parameters.alpha_rad = 0.16;
  g.parameters.beta_rad = -0.191;
  return g;
}

InitialGuess perturbed(const InitialGuess& t) {
  InitialGuess g = t;
  g.state.q_body_to_teme =
      quaternion_multiply(t.state.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.1, -0.08, 0.05)));
  g.state.omega_body_rad_s *= 1.001;
  return g;
}

TEST(NumericalGuards, DivergingTrialStepsAreRejectedAndTheFitGoesOn) {
  const KinematicModel kinematic = toy_model();
  const InitialGuess t = truth();
  const Eigen::Matrix3Xd h =
      test::simulate(kinematic, t.state, t.parameters, Eigen::Vector3d(1e5, -5e4, 2e4), 200.0, 9);
  FitOptions options;
  options.fixed = FixedParameters::parse("p,inertia,device");
  const FitResult clean = fit(kinematic, h, perturbed(t), options);
  ASSERT_TRUE(clean.converged) << clean.termination;
  for (Failure how : {Failure::kThrow, Failure::kNaN, Failure::kHugeJacobian}) {
    // Calls 2, 3, 5, 6: the first trial steps (call 1 is the start, which must evaluate).
    const FailingModel failing(kinematic, {2, 3, 5, 6}, how);
    // The cost function itself refuses the point: Ceres then rejects the step without its
    // "Error in evaluating the ResidualBlock" dump on stderr (seen on a real blind search).
    testing::internal::CaptureStderr();
    const FitResult r = fit(failing, h, perturbed(t), options);
    EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
    EXPECT_EQ(failing.failures(), 4);
    EXPECT_TRUE(r.converged) << r.termination;
    EXPECT_NEAR(r.phi_nT2, clean.phi_nT2, 1e-9 * clean.phi_nT2);
    EXPECT_TRUE(std::isfinite(r.sigma_nT));
    for (int j : r.free_indices) {
      EXPECT_TRUE(std::isfinite(r.value[static_cast<std::size_t>(j)])) << j;
      EXPECT_TRUE(std::isfinite(r.sigma[static_cast<std::size_t>(j)])) << j;
      EXPECT_NEAR(r.value[static_cast<std::size_t>(j)], clean.value[static_cast<std::size_t>(j)],
                  1e-3 * clean.sigma[static_cast<std::size_t>(j)])
          << j;
    }
  }
  // A start at which the model cannot be evaluated is a NumericalError, not a report of garbage.
  // Nothing of Ceres' own on stderr (its "Terminating: Residual and Jacobian evaluation failed").
  const FailingModel broken(kinematic, {1}, Failure::kThrow);
  testing::internal::CaptureStderr();
  EXPECT_THROW(fit(broken, h, perturbed(t), options), NumericalError);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(NumericalGuards, InertiaRatiosNeverLeaveThePhysicalDomain) {
  const KinematicModel kinematic = toy_model();
  const InertiaSensitiveModel model(kinematic);
  InitialGuess t = truth();
  // Data made at λ = 2.4, μ = 0: λ(1 − μ) = 2.4 > 2, moments I1 = 2.4 > I2 + I3 = 2, impossible.
  InitialGuess nonphysical = t;
  nonphysical.parameters.lambda = 2.4;
  const Eigen::Matrix3Xd h = test::simulate(InertiaSensitiveModel(kinematic), nonphysical.state, nonphysical.parameters,
                                            Eigen::Vector3d::Zero(), 50.0, 4);
  FitOptions options;
  options.fixed = FixedParameters::parse("p,device");
  InitialGuess start = t;
  start.parameters.lambda = 1.2;
  start.parameters.mu = 0.1;
  const FitResult r = fit(model, h, start, options);
  EXPECT_LE(model.max_edge(), 2.0 + 1e-12);
  EXPECT_GT(model.min_lambda(), 0.0);
  EXPECT_LE(model.max_abs_mu(), 1.0);
  const double lambda = r.value[kLambda], mu = r.value[kMu];
  EXPECT_TRUE(inertia_ratios_physical(lambda, mu)) << lambda << " " << mu;
  // The fit ends on the edge the data push against (the flat-plate limit I1 = I2 + I3).
  EXPECT_NEAR(lambda * (1.0 - mu), 2.0, 1e-3);

  // Whatever the statistics say there, report.json holds numbers or null, never NaN or Inf.
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "magrec_guards_report";
  std::filesystem::create_directories(dir);
  write_report_json((dir / "report.json").string(), r);
  std::ifstream in(dir / "report.json");
  std::stringstream text;
  text << in.rdbuf();
  std::filesystem::remove_all(dir);
  for (const char* bad : {"nan", "NaN", "inf", "Infinity"}) EXPECT_EQ(text.str().find(bad), std::string::npos) << bad;
  const nlohmann::json report = nlohmann::json::parse(text.str());
  EXPECT_TRUE(report["parameters"]["lambda"]["value"].is_number());
}

}  // namespace
}  // namespace magrec
