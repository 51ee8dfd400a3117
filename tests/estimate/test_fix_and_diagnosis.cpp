// Tests of the --fix checks (parameters.hpp: check_fixed_values, require_fixed_values, duplicate
// names, the physical ranges and the search's (λ, μ) starting points given a fixed one) and of the
// correlation diagnosis (correlation_diagnosis.hpp: one sentence per cause, undetermined
// parameters with their reason, the fixed names). The physical ranges are worked by hand from
// I1 = λ, I2 = 1 + λμ, I3 = 1 and the triangle inequalities.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "magrec/core/error.hpp"
#include "magrec/estimate/correlation_diagnosis.hpp"
#include "magrec/estimate/parameters.hpp"

namespace magrec {
namespace {

std::string fix_error(const std::string& text) {
  try {
    check_fixed_values(FixedParameters::parse(text), "--fix");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(FixValidation, ImpossibleValuesAreRefusedNotClamped) {
  EXPECT_NE(fix_error("lambda=-1").find("--fix: lambda: lambda = -1 is not a physical inertia ratio"),
            std::string::npos);
  EXPECT_NE(fix_error("mu=2").find("--fix: mu: mu = 2 is not a physical"), std::string::npos);
  EXPECT_NE(fix_error("lambda=1e9").find("lambda = 1e+09"), std::string::npos) << fix_error("lambda=1e9");
  // λ = 3, μ = 0: I = (3, 1, 1), 3 > 1 + 1.
  const std::string pair = fix_error("lambda=3,mu=0");
  EXPECT_NE(pair.find("lambda = 3, mu = 0 are not physical"), std::string::npos) << pair;
  EXPECT_NE(pair.find("mu must lie in 0.3333 .. 1"), std::string::npos) << pair;
  EXPECT_NE(fix_error("inertia=2").find("mu = 2 is not a physical"), std::string::npos);  // λ = μ = 2
  EXPECT_EQ(fix_error("lambda=3.5"), "");
  EXPECT_EQ(fix_error("lambda=1.226,mu=0.306,alpha=0"), "");
  EXPECT_EQ(fix_error("mu=-1"), "");
}

TEST(FixValidation, ANameGivenTwiceIsRefused) {
  EXPECT_THROW((void)FixedParameters::parse("lambda=3.5,lambda=2"), InputError);
  try {
    (void)FixedParameters::parse("inertia=0.5, mu=0.2");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'mu' is given twice (also through 'inertia')"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW((void)FixedParameters::parse("lambda=3.5,mu=0.5,omega"));
}

TEST(FixValidation, BareNamesNeedAnInitialFile) {
  EXPECT_NO_THROW(require_fixed_values(FixedParameters::parse("lambda=3.5"), "--fix"));
  try {
    require_fixed_values(FixedParameters::parse("lambda,mu=0.5,omega"), "--fix");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--fix: lambda, omega: fixed without a value"), std::string::npos) << e.what();
  }
}

TEST(FixValidation, PhysicalRangesAndSearchGrid) {
  // λ = 3.5: λ(1 − μ) ≤ 2 gives μ ≥ 1 − 2/3.5 = 0.428571...
  auto [lo, hi] = physical_mu_range(3.5);
  EXPECT_NEAR(lo, 1.0 - 2.0 / 3.5, 1e-15);
  EXPECT_EQ(hi, 1.0);
  // λ = 0.5: 1 + λμ > 0 allows all μ ≥ −1; λ(1 − μ) ≤ 2 always.
  std::tie(lo, hi) = physical_mu_range(0.5);
  EXPECT_EQ(lo, -1.0);
  // μ = −0.5: λ ≤ 2/1.5 = 1.333 and λ < 1/0.5 = 2.
  std::tie(lo, hi) = physical_lambda_range(-0.5);
  EXPECT_EQ(lo, 0.0);
  EXPECT_NEAR(hi, 2.0 / 1.5, 1e-15);
  std::tie(lo, hi) = physical_lambda_range(1.0);
  EXPECT_EQ(hi, std::numeric_limits<double>::infinity());

  const std::vector<std::pair<double, double>> base = {{1.5, 0.2}, {1.0, 0.0}};
  EXPECT_EQ(lambda_mu_grid_given_fixed(std::nullopt, std::nullopt, base), base);
  EXPECT_EQ(lambda_mu_grid_given_fixed(2.0, 0.5, base), (std::vector<std::pair<double, double>>{{2.0, 0.5}}));
  const auto with_lambda = lambda_mu_grid_given_fixed(3.5, std::nullopt, base);
  ASSERT_EQ(with_lambda.size(), 5u);
  for (const auto& [l, m] : with_lambda) {
    EXPECT_EQ(l, 3.5);
    EXPECT_TRUE(inertia_ratios_physical(l, m)) << l << " " << m;
  }
  const auto with_mu = lambda_mu_grid_given_fixed(std::nullopt, -0.5, base);
  ASSERT_EQ(with_mu.size(), 5u);
  for (const auto& [l, m] : with_mu) {
    EXPECT_EQ(m, -0.5);
    EXPECT_TRUE(inertia_ratios_physical(l, m)) << l << " " << m;
  }
}

// A result with the free parameters `order`, a correlation matrix and some sigmas NaN.
FitResult result_with(const std::vector<std::string>& order, const Eigen::MatrixXd& correlation,
                      const std::vector<std::string>& undetermined = {}) {
  FitResult r;
  r.free.fill(false);
  r.sigma.fill(std::numeric_limits<double>::quiet_NaN());
  for (const std::string& n : order) {
    const int k = fit_parameter_index(n);
    r.free_indices.push_back(k);
    r.parameter_order.push_back(n);
    r.free[static_cast<std::size_t>(k)] = true;
    r.sigma[static_cast<std::size_t>(k)] =
        std::find(undetermined.begin(), undetermined.end(), n) == undetermined.end() ? 0.1 : std::nan("");
  }
  r.correlation = correlation;
  return r;
}

TEST(CorrelationDiagnosis, OneSentencePerCause) {
  const std::vector<std::string> order = {"omega1", "omega2", "lambda", "mu", "beta"};
  Eigen::MatrixXd c = Eigen::MatrixXd::Identity(5, 5);
  const auto set = [&](int a, int b, double r) { c(a, b) = c(b, a) = r; };
  set(2, 3, 0.999);   // lambda-mu
  set(0, 2, -0.995);  // omega1-lambda
  set(1, 3, 0.993);   // omega2-mu
  set(4, 0, 0.998);   // beta-omega1
  set(0, 1, 0.5);     // below the threshold
  const CorrelationDiagnosis d = diagnose_correlations(result_with(order, c), 0.99);
  ASSERT_EQ(d.sentences.size(), 2u);
  EXPECT_EQ(d.sentences[0].rfind(
                "the span is too short to determine the inertia: fix lambda, mu or give a longer session", 0),
            0u)
      << d.sentences[0];
  EXPECT_NE(d.sentences[0].find("up to 0.9990 among omega1, omega2, lambda, mu"), std::string::npos) << d.sentences[0];
  EXPECT_EQ(d.sentences[1].rfind("the rotation about the symmetry axis is not determined: fix beta", 0), 0u)
      << d.sentences[1];
  EXPECT_TRUE(d.undetermined.empty());
}

TEST(CorrelationDiagnosis, UndeterminedParametersGetTheirReason) {
  const std::vector<std::string> order = {"omega1", "p1", "gamma"};
  Eigen::MatrixXd c = Eigen::MatrixXd::Identity(3, 3);
  c(1, 1) = c(2, 2) = std::nan("");
  const CorrelationDiagnosis d = diagnose_correlations(result_with(order, c, {"p1", "gamma"}), 0.99);
  ASSERT_EQ(d.undetermined.size(), 2u);
  EXPECT_EQ(d.undetermined[0].name, "gamma");
  EXPECT_NE(d.undetermined[0].reason.find("fix gamma"), std::string::npos) << d.undetermined[0].reason;
  EXPECT_EQ(d.undetermined[1].name, "p1");
  EXPECT_NE(d.undetermined[1].reason.find("torque parameters"), std::string::npos) << d.undetermined[1].reason;
  EXPECT_EQ(d.sentences.size(), 2u);
}

TEST(CorrelationDiagnosis, FixedNames) {
  FitResult r = result_with({"omega1", "omega2", "omega3", "lambda"}, Eigen::MatrixXd::Identity(4, 4));
  r.free[0] = r.free[1] = r.free[2] = true;  // attitude free
  const std::vector<std::string> fixed = fixed_parameter_names(r);
  EXPECT_EQ(fixed, (std::vector<std::string>{"p1", "p2", "p3", "mu", "gamma", "alpha", "beta"}));
  r.free[0] = false;
  EXPECT_EQ(fixed_parameter_names(r).front(), "attitude");
}

}  // namespace
}  // namespace magrec
