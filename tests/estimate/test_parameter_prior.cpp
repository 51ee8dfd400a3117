// Priors on fit parameters (parameter_prior.hpp): parsing and its refusals; the inertia prior's
// linearised covariance against a Monte-Carlo of the moments; and, on a simulated session of the
// example geometry, the posterior against the analytic combination of two Gaussians (the data's
// own estimate N(x_d, σ_d²) from a fit without the prior, and the prior N(m, σ_p²)):
//   x_post = (x_d/σ_d² + m/σ_p²) / (1/σ_d² + 1/σ_p²),  1/σ_post² = 1/σ_d² + 1/σ_p²,
// the agreement statistic z² = (x_d − m)² / (σ_d² + σ_p²), and a conflict when the prior is far.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "example_session.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/parameter_prior.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
namespace parameter_prior_test {

TEST(ParameterPrior, ParsesScalarsAndTheInertia) {
  const std::vector<ParameterPrior> p = parse_priors("lambda=5.6:0.3, mu=0.82:0.05,alpha=0.01:0.002");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].indices, std::vector<int>{kLambda});
  EXPECT_DOUBLE_EQ(p[0].mean[0], 5.6);
  EXPECT_DOUBLE_EQ(p[0].covariance(0, 0), 0.09);
  EXPECT_EQ(p[1].indices, std::vector<int>{kMu});
  EXPECT_EQ(p[2].indices, std::vector<int>{kAlpha});
  EXPECT_DOUBLE_EQ(p[2].covariance(0, 0), 0.002 * 0.002);

  // SUCHAI-3's CAD inertia: λ = I1/I3, μ = (I2 − I3)/I1.
  const std::vector<ParameterPrior> q = parse_priors("inertia=0.038479,0.038529,0.006874:0.0004,0.0004,0.0001");
  ASSERT_EQ(q.size(), 1u);
  EXPECT_EQ(q[0].indices, (std::vector<int>{kLambda, kMu}));
  EXPECT_NEAR(q[0].mean[0], 0.038479 / 0.006874, 1e-12);
  EXPECT_NEAR(q[0].mean[1], (0.038529 - 0.006874) / 0.038479, 1e-12);
  // The linearised covariance against a Monte-Carlo of the moments (small σ: linear regime).
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  constexpr int kDraws = 200000;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Matrix2d sum2 = Eigen::Matrix2d::Zero();
  for (int k = 0; k < kDraws; ++k) {
    const double i1 = 0.038479 + 0.0004 * n01(rng), i2 = 0.038529 + 0.0004 * n01(rng),
                 i3 = 0.006874 + 0.0001 * n01(rng);
    const Eigen::Vector2d v(i1 / i3, (i2 - i3) / i1);
    sum += v;
    sum2 += v * v.transpose();
  }
  const Eigen::Vector2d mean = sum / kDraws;
  const Eigen::Matrix2d cov = sum2 / kDraws - mean * mean.transpose();
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      EXPECT_NEAR(q[0].covariance(a, b), cov(a, b), 0.03 * std::sqrt(cov(a, a) * cov(b, b))) << a << "," << b;
}

TEST(ParameterPrior, RefusesWhatIsNotAPrior) {
  for (const char* bad :
       {"theta1=0:1", "lambda=5.6", "lambda=5.6:0", "lambda=5.6:-1", "lambda=-1:0.1", "mu=1.5:0.1", "m1=0.01:0.001",
        "foo=1:1", "lambda=x:1", "lambda=1:0.1,lambda=2:0.1", "inertia=0.03,0.03:0.001", "inertia=0.01,0.01,0.05:0.001",
        "inertia=0.03,0.03,0.01:0,1,1", ""})
    EXPECT_THROW(parse_priors(bad), InputError) << bad;
  // Twice across options (a FIT.toml list, several --prior).
  const std::vector<ParameterPrior> first = parse_priors("inertia=0.038479,0.038529,0.006874:0.001");
  EXPECT_THROW(parse_priors("mu=0.8:0.1", "--prior", first), InputError);
}

// A 15-min session of the example geometry at 100 nT, fitted from near the truth.
struct PriorCase {
  test::ExampleSession session = [] {
    test::ExampleSpec spec;
    spec.span_min = 15.0;
    spec.sigma_nT = 100.0;
    spec.noise_seed = 515;
    return test::make_example_session(spec);
  }();
  InitialGuess start() const {
    InitialGuess g = session.truth;
    g.state.q_body_to_teme = quaternion_multiply(g.state.q_body_to_teme,
                                                 quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.01, 0.01)));
    return g;
  }
  FitResult fit_with(const std::string& priors) const {
    FitOptions o;
    if (!priors.empty()) o.priors = parse_priors(priors);
    return fit(*session.model, session.h_nT, start(), o);
  }
};

TEST(ParameterPrior, PosteriorIsTheCombinationOfTwoGaussians) {
  const PriorCase c;
  const FitResult data = c.fit_with("");
  ASSERT_TRUE(data.converged) << data.termination;
  const double x_d = data.value[kLambda], s_d = data.sigma[kLambda];
  ASSERT_TRUE(std::isfinite(s_d) && s_d > 0.0);
  for (const double offset : {2.0, -3.0}) {
    for (const double ratio : {1.0, 0.5}) {  // σ_p / σ_d
      const double m = x_d + offset * s_d, s_p = ratio * s_d;
      const FitResult post = c.fit_with(fmt::format("lambda={:.17g}:{:.17g}", m, s_p));
      ASSERT_TRUE(post.converged) << post.termination;
      const double w_d = 1.0 / (s_d * s_d), w_p = 1.0 / (s_p * s_p);
      const double x_expected = (x_d * w_d + m * w_p) / (w_d + w_p), s_expected = 1.0 / std::sqrt(w_d + w_p);
      EXPECT_NEAR(post.value[kLambda], x_expected, 0.05 * s_expected) << offset << " " << ratio;
      EXPECT_NEAR(post.sigma[kLambda], s_expected, 0.02 * s_expected) << offset << " " << ratio;
      ASSERT_EQ(post.prior.terms.size(), 1u);
      const PriorTerm& t = post.prior.terms[0];
      EXPECT_DOUBLE_EQ(t.value, post.value[kLambda]);
      EXPECT_NEAR(t.sigma_data_only, s_d, 0.02 * s_d);
      EXPECT_NEAR(t.prior_share, w_p / (w_d + w_p), 0.02);
      // Data's Φ and σ: the data alone (the prior's penalty apart).
      EXPECT_GT(post.phi_nT2, data.phi_nT2);
      EXPECT_NEAR(post.prior.noise_nT, post.sigma_nT, 1e-3 * post.sigma_nT);
      const double z2 = offset * offset / (1.0 + ratio * ratio);
      EXPECT_NEAR(post.prior.agreement_chi2, z2, 0.05 * z2);
      EXPECT_EQ(post.prior.agreement_dof, 1);
      EXPECT_FALSE(post.prior.conflict);
      // The other free parameters move with λ along their correlation: μ's shift is
      // ρ σ_μ/σ_λ times λ's (linear regression of the Gaussian posterior).
      const int lam = static_cast<int>(std::find(data.free_indices.begin(), data.free_indices.end(), kLambda) -
                                       data.free_indices.begin());
      const int mu = static_cast<int>(std::find(data.free_indices.begin(), data.free_indices.end(), kMu) -
                                      data.free_indices.begin());
      const double slope = data.covariance(mu, lam) / data.covariance(lam, lam);
      EXPECT_NEAR(post.value[kMu] - data.value[kMu], slope * (post.value[kLambda] - x_d),
                  0.05 * std::abs(slope * (post.value[kLambda] - x_d)) + 0.02 * data.sigma[kMu]);
    }
  }
}

TEST(ParameterPrior, FarPriorIsAConflictAndAWideOneChangesNothing) {
  const PriorCase c;
  const FitResult data = c.fit_with("");
  const double x_d = data.value[kLambda], s_d = data.sigma[kLambda];
  const FitResult far = c.fit_with(fmt::format("lambda={:.17g}:{:.17g}", x_d + 10.0 * s_d, s_d));
  EXPECT_TRUE(far.prior.conflict);
  EXPECT_NEAR(far.prior.agreement_chi2, 50.0, 2.5);
  EXPECT_LT(far.prior.agreement_p_value, 1e-3);
  bool warned = false;
  for (const std::string& w : far.warnings) warned = warned || w.find("disagree with the prior") != std::string::npos;
  EXPECT_TRUE(warned);

  const FitResult wide = c.fit_with(fmt::format("lambda={:.17g}:{:.17g},mu=0.3:10", x_d, 1000.0 * s_d));
  EXPECT_NEAR(wide.value[kLambda], x_d, 1e-3 * s_d);
  EXPECT_NEAR(wide.sigma[kLambda], s_d, 1e-4 * s_d);
  EXPECT_NEAR(wide.value[kMu], data.value[kMu], 1e-3 * data.sigma[kMu]);
  EXPECT_LT(wide.prior.terms[0].prior_share, 1e-5);
}

TEST(ParameterPrior, PriorOnAHeldParameterIsRefused) {
  const PriorCase c;
  FitOptions o;
  o.fixed = FixedParameters::parse("lambda=1.226");
  o.priors = parse_priors("lambda=1.2:0.1");
  EXPECT_THROW(fit(*c.session.model, c.session.h_nT, c.start(), o), InputError);
  o.fixed = {};
  o.priors = parse_priors("epsilon=0:1e-6");  // no torque axis: ε is held at 0
  EXPECT_THROW(fit(*c.session.model, c.session.h_nT, c.start(), o), InputError);
}

}  // namespace parameter_prior_test
}  // namespace magrec
