// Gaussian priors on the fit's parameters (a CAD inertia, a dipole or misalignment known from
// ground tests), and what a fit reports about them: the posterior beside the data's own
// information, and whether the data and the prior agree.
//
// A prior on parameters x_I (indices into the 15 of parameters.hpp, in their units) with mean m
// and covariance C adds σ̂² (x_I − m)ᵀ C⁻¹ (x_I − m) to Φ [nT²], σ̂ being the fit's residual σ: the
// negative log posterior of Gaussian residuals, up to the factor 1/(2σ̂²). The fit iterates σ̂ to
// the σ of its own solution (fit.cpp). A full inertia I1, I2, I3 [kg m²] with σ's becomes a
// correlated prior on (λ, μ) = (I1/I3, (I2 − I3)/I1), linearised at the given moments.
//
// The report (PriorSummary): per parameter the prior's value and σ, the posterior's, the σ the
// data alone give (NaN when they do not determine it) and the prior's share of the information,
// σ_post²/σ_prior² (0: the data decide, 1: the prior does). The agreement test: in the linear
// Gaussian case x_post − m has covariance C − C_post, so
//   z² = (x_post − m)ᵀ (C − C_post)⁺ (x_post − m)
// is χ² with the rank of C − C_post degrees of freedom (the directions the data inform). p below
// 10⁻³ means the data contradict the prior.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "magrec/estimate/parameters.hpp"

namespace magrec {

struct ParameterPrior {
  std::string text;            // as given, e.g. "lambda=5.6:0.3" (for reports and messages)
  std::vector<int> indices;    // ModelParameterIndex of the parameters (θ excluded)
  Eigen::VectorXd mean;        // in the parameters' units (parameters.hpp)
  Eigen::MatrixXd covariance;  // the units squared; positive definite
};

// Parses "lambda=5.6:0.3,mu=0.82:0.05" (NAME=VALUE:SIGMA, the parameters' units: rad, rad/s, seed
// units of p, 1, rad/s²) and "inertia=I1,I2,I3:SIGMA" or "inertia=I1,I2,I3:S1,S2,S3" [kg m²].
// Items are separated by commas; the inertia's numbers are the commas that start no NAME=.
// InputError naming `source` for an unknown name, a θ, the dipole in SI (m1..m3), a non-finite
// value, σ ≤ 0, λ ≤ 0, |μ| > 1, an unphysical inertia or a parameter given twice (also across
// `existing`).
std::vector<ParameterPrior> parse_priors(std::string_view text, std::string_view source = "--prior",
                                         const std::vector<ParameterPrior>& existing = {});

// The prior's residuals r = L⁻¹ (x_I − m), C = L Lᵀ, stacked over `priors` (dimensionless), and
// the matrix ∂r/∂x over the 16 parameters (rows: stacked dimensions). `x_all`: the 16 parameters.
struct PriorRows {
  Eigen::VectorXd residual;
  Eigen::MatrixXd jacobian;  // rows x 15
};
PriorRows prior_rows(const std::vector<ParameterPrior>& priors,
                     const Eigen::Matrix<double, kNumFitParameters, 1>& x_all);

// One parameter under a prior, as a fit reports it (units of the parameter).
struct PriorTerm {
  std::string name, unit;
  double prior_value = 0.0, prior_sigma = 0.0;
  double value = 0.0, sigma = std::numeric_limits<double>::quiet_NaN();
  double sigma_data_only = std::numeric_limits<double>::quiet_NaN();  // NaN: the data alone do not determine it
  double prior_share = std::numeric_limits<double>::quiet_NaN();      // σ_post² / σ_prior², in [0, 1]
};

struct PriorSummary {
  std::vector<std::string> given;  // the priors' texts
  std::vector<PriorTerm> terms;    // one per parameter, in the priors' order
  double noise_nT = 0.0;           // σ̂ that weighs the prior against the data
  double penalty = 0.0;            // (x − m)ᵀ C⁻¹ (x − m) at the posterior, summed over the priors
  double agreement_chi2 = 0.0;     // z² above
  int agreement_dof = 0;           // rank of C − C_post
  double agreement_p_value = 1.0;
  bool conflict = false;  // p < 1e-3
  bool empty() const { return given.empty(); }
};

// The summary of `priors` at the posterior `x_all` with the posterior covariance `cov_post` and the
// data-only covariance `cov_data` over the free parameters `free_indices` (NaN rows where the data
// do not determine a parameter). Fills the warnings' sentences into `warnings`: a conflict, and a
// parameter that the prior decides (share > 0.5).
// `guess` moved to the priors' means (the parameters they name; λ, μ kept physical).
void move_to_prior_means(const std::vector<ParameterPrior>& priors, Eigen::Matrix<double, kNumFitParameters, 1>& x_all);

PriorSummary summarise_priors(const std::vector<ParameterPrior>& priors,
                              const Eigen::Matrix<double, kNumFitParameters, 1>& x_all,
                              const std::vector<int>& free_indices, const Eigen::MatrixXd& cov_post,
                              const Eigen::MatrixXd& cov_data, double noise_nT, std::vector<std::string>& warnings);

}  // namespace magrec
