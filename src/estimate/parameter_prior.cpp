// Gaussian priors on fit parameters: parsing, their residual rows, and the posterior's summary
// against the data's own information (parameter_prior.hpp).
#include "magrec/estimate/parameter_prior.hpp"

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <boost/math/special_functions/gamma.hpp>

#include <algorithm>
#include <cmath>

#include "magrec/core/error.hpp"
#include "magrec/core/text.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/estimate/physical_units.hpp"

namespace magrec {
namespace {

InputError prior_error(std::string_view source, std::string_view item, const std::string& what) {
  return InputError(InputLocation{std::string(source), 0, std::string(item)}, what);
}

std::vector<double> numbers_of(std::string_view source, std::string_view item, std::string_view text) {
  std::vector<double> out;
  for (const std::string& token : split_trimmed(text, ',')) {
    const std::optional<double> v = parse_finite_double(token);
    if (!v) throw prior_error(source, item, fmt::format("'{}' is not a finite number", token));
    out.push_back(*v);
  }
  return out;
}

// "inertia=I1,I2,I3:S" or ":S1,S2,S3" [kg m²] as a prior on (λ, μ), linearised at the moments.
ParameterPrior inertia_prior(std::string_view source, const std::string& item, std::string_view value,
                             std::string_view sigma) {
  const std::vector<double> moments = numbers_of(source, item, value);
  std::vector<double> sigmas = numbers_of(source, item, sigma);
  if (moments.size() != 3)
    throw prior_error(source, item, "needs the three principal moments: inertia=I1,I2,I3:SIGMA [kg m^2]");
  if (sigmas.size() == 1) sigmas.assign(3, sigmas[0]);
  if (sigmas.size() != 3) throw prior_error(source, item, "needs one sigma or three (S1,S2,S3) [kg m^2]");
  const InertiaInput inertia = inertia_from_values(moments, std::string(source) + " " + item);
  for (double s : sigmas)
    if (!(s > 0.0)) throw prior_error(source, item, fmt::format("sigma {} kg m^2 must be > 0", s));
  const Eigen::Vector3d& m = inertia.moments_kg_m2;
  const auto [lambda, mu] = inertia_ratios_of(m);
  // ∂(λ, μ)/∂(I1, I2, I3) at the moments.
  Eigen::Matrix<double, 2, 3> j;
  j << 1.0 / m[2], 0.0, -m[0] / (m[2] * m[2]), -(m[1] - m[2]) / (m[0] * m[0]), 1.0 / m[0], -1.0 / m[0];
  const Eigen::Vector3d var(sigmas[0] * sigmas[0], sigmas[1] * sigmas[1], sigmas[2] * sigmas[2]);
  ParameterPrior p;
  p.text = item;
  p.indices = {kLambda, kMu};
  p.mean = Eigen::Vector2d(lambda, mu);
  p.covariance = j * var.asDiagonal() * j.transpose();
  return p;
}

ParameterPrior scalar_prior(std::string_view source, const std::string& item, const std::string& name,
                            std::string_view value, std::string_view sigma) {
  if (is_si_dipole_name(name))
    throw prior_error(source, item,
                      fmt::format("a prior on the dipole in A m^2 is not supported: give p{} in seed units "
                                  "(0.1 g^-1/2 cm^1/2 s^-1)",
                                  name.substr(1)));
  const int index = fit_parameter_index(name);
  if (index < 0 || index <= kTheta3)
    throw prior_error(source, item,
                      fmt::format("unknown parameter '{}' (omega1..3, p1..3, lambda, mu, epsilon, gamma, alpha, beta, "
                                  "or inertia=I1,I2,I3:SIGMA)",
                                  name));
  const std::vector<double> v = numbers_of(source, item, value), s = numbers_of(source, item, sigma);
  if (v.size() != 1 || s.size() != 1) throw prior_error(source, item, "expects NAME=VALUE:SIGMA");
  if (!(s[0] > 0.0)) throw prior_error(source, item, fmt::format("sigma {} must be > 0", s[0]));
  if (index == kLambda && !(v[0] > 0.0)) throw prior_error(source, item, "lambda = I1/I3 must be > 0");
  if (index == kMu && std::abs(v[0]) > 1.0) throw prior_error(source, item, "mu = (I2 - I3)/I1 must be in [-1, 1]");
  ParameterPrior p;
  p.text = item;
  p.indices = {index};
  p.mean = Eigen::VectorXd::Constant(1, v[0]);
  p.covariance = Eigen::MatrixXd::Constant(1, 1, s[0] * s[0]);
  return p;
}

}  // namespace

std::vector<ParameterPrior> parse_priors(std::string_view text, std::string_view source,
                                         const std::vector<ParameterPrior>& existing) {
  // Items: the comma-separated fields, a field without '=' continuing the previous item (the
  // inertia's moments and σ's).
  std::vector<std::string> items;
  for (const std::string& field : split_trimmed(text, ',')) {
    if (field.find('=') == std::string::npos && !items.empty()) items.back() += "," + field;
    else items.push_back(field);
  }
  if (items.empty()) throw prior_error(source, "", "is empty: expects NAME=VALUE:SIGMA, e.g. lambda=5.6:0.3");
  std::vector<ParameterPrior> out;
  std::vector<int> taken;
  for (const ParameterPrior& p : existing) taken.insert(taken.end(), p.indices.begin(), p.indices.end());
  for (const std::string& item : items) {
    const std::size_t eq = item.find('='), colon = item.find(':');
    if (eq == std::string::npos || colon == std::string::npos || colon < eq)
      throw prior_error(source, item, "expects NAME=VALUE:SIGMA (e.g. lambda=5.6:0.3, inertia=I1,I2,I3:SIGMA)");
    const std::string name = to_lower(trim(std::string_view(item).substr(0, eq)));
    const std::string_view value = std::string_view(item).substr(eq + 1, colon - eq - 1);
    const std::string_view sigma = std::string_view(item).substr(colon + 1);
    ParameterPrior p =
        name == "inertia" ? inertia_prior(source, item, value, sigma) : scalar_prior(source, item, name, value, sigma);
    for (int index : p.indices) {
      if (std::find(taken.begin(), taken.end(), index) != taken.end())
        throw prior_error(
            source, item,
            fmt::format("gives '{}' a second prior", fit_parameter_names()[static_cast<std::size_t>(index)]));
      taken.push_back(index);
    }
    out.push_back(std::move(p));
  }
  return out;
}

PriorRows prior_rows(const std::vector<ParameterPrior>& priors,
                     const Eigen::Matrix<double, kNumFitParameters, 1>& x_all) {
  Eigen::Index rows = 0;
  for (const ParameterPrior& p : priors) rows += static_cast<Eigen::Index>(p.indices.size());
  PriorRows out{Eigen::VectorXd::Zero(rows), Eigen::MatrixXd::Zero(rows, kNumFitParameters)};
  Eigen::Index at = 0;
  for (const ParameterPrior& p : priors) {
    const auto k = static_cast<Eigen::Index>(p.indices.size());
    const Eigen::MatrixXd l_inv = Eigen::MatrixXd(p.covariance.llt().matrixL()).inverse();
    Eigen::VectorXd d(k);
    for (Eigen::Index i = 0; i < k; ++i) d[i] = x_all[p.indices[static_cast<std::size_t>(i)]] - p.mean[i];
    out.residual.segment(at, k) = l_inv * d;
    for (Eigen::Index i = 0; i < k; ++i)
      out.jacobian.block(at, p.indices[static_cast<std::size_t>(i)], k, 1) = l_inv.col(i);
    at += k;
  }
  return out;
}

void move_to_prior_means(const std::vector<ParameterPrior>& priors,
                         Eigen::Matrix<double, kNumFitParameters, 1>& x_all) {
  for (const ParameterPrior& p : priors)
    for (std::size_t i = 0; i < p.indices.size(); ++i) x_all[p.indices[i]] = p.mean[static_cast<Eigen::Index>(i)];
  if (!inertia_ratios_physical(x_all[kLambda], x_all[kMu])) clamp_inertia_ratios(x_all[kLambda], x_all[kMu]);
}

PriorSummary summarise_priors(const std::vector<ParameterPrior>& priors,
                              const Eigen::Matrix<double, kNumFitParameters, 1>& x_all,
                              const std::vector<int>& free_indices, const Eigen::MatrixXd& cov_post,
                              const Eigen::MatrixXd& cov_data, double noise_nT, std::vector<std::string>& warnings) {
  PriorSummary s;
  s.noise_nT = noise_nT;
  s.penalty = prior_rows(priors, x_all).residual.squaredNorm();
  const auto column_of = [&](int index) {
    return static_cast<Eigen::Index>(std::find(free_indices.begin(), free_indices.end(), index) - free_indices.begin());
  };
  std::vector<int> all;
  Eigen::Index rows = 0;
  for (const ParameterPrior& p : priors) rows += static_cast<Eigen::Index>(p.indices.size());
  Eigen::MatrixXd c_prior = Eigen::MatrixXd::Zero(rows, rows), c_post(rows, rows);
  Eigen::VectorXd d(rows);
  Eigen::Index at = 0;
  for (const ParameterPrior& p : priors) {
    s.given.push_back(p.text);
    const auto k = static_cast<Eigen::Index>(p.indices.size());
    c_prior.block(at, at, k, k) = p.covariance;
    for (Eigen::Index i = 0; i < k; ++i) {
      const int index = p.indices[static_cast<std::size_t>(i)];
      all.push_back(index);
      PriorTerm t;
      t.name = fit_parameter_names()[static_cast<std::size_t>(index)];
      t.unit = fit_parameter_units()[static_cast<std::size_t>(index)];
      t.prior_value = p.mean[i];
      t.prior_sigma = std::sqrt(p.covariance(i, i));
      t.value = x_all[index];
      const Eigen::Index c = column_of(index);
      t.sigma = std::sqrt(cov_post(c, c));
      t.sigma_data_only = std::sqrt(cov_data(c, c));
      t.prior_share = std::clamp(cov_post(c, c) / p.covariance(i, i), 0.0, 1.0);
      d[at + i] = t.value - t.prior_value;
      s.terms.push_back(t);
    }
    at += k;
  }
  for (Eigen::Index a = 0; a < rows; ++a)
    for (Eigen::Index b = 0; b < rows; ++b)
      c_post(a, b) = cov_post(column_of(all[static_cast<std::size_t>(a)]), column_of(all[static_cast<std::size_t>(b)]));
  // z² over the directions the data inform: C − C_post's eigenvalues above 10⁻⁶ of C's largest.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(c_prior - c_post);
  const double floor = 1e-6 * c_prior.diagonal().maxCoeff();
  for (Eigen::Index i = 0; i < rows; ++i) {
    const double ev = es.eigenvalues()[i];
    if (!(ev > floor)) continue;
    const double u = es.eigenvectors().col(i).dot(d);
    s.agreement_chi2 += u * u / ev;
    ++s.agreement_dof;
  }
  if (s.agreement_dof > 0) s.agreement_p_value = boost::math::gamma_q(0.5 * s.agreement_dof, 0.5 * s.agreement_chi2);
  s.conflict = s.agreement_p_value < 1e-3;
  if (s.conflict) {
    std::string moved;
    for (const PriorTerm& t : s.terms)
      moved += fmt::format("{}{} {:.4g} against the prior's {:.4g} +- {:.2g}", moved.empty() ? "" : ", ", t.name,
                           t.value, t.prior_value, t.prior_sigma);
    warnings.push_back(fmt::format(
        "the data disagree with the prior: chi2 = {:.3g} for {} degrees of freedom (p = {:.2g}); {}: the prior or "
        "the model is wrong, or the fit is not at the data's minimum",
        s.agreement_chi2, s.agreement_dof, s.agreement_p_value, moved));
  }
  for (const PriorTerm& t : s.terms)
    if (t.prior_share > 0.5)
      warnings.push_back(fmt::format(
          "{} is decided mostly by its prior ({:.0f} % of its information; sigma {:.3g} "
          "with the prior, {} from the data alone)",
          t.name, 100.0 * t.prior_share, t.sigma,
          std::isfinite(t.sigma_data_only) ? fmt::format("{:.3g}", t.sigma_data_only) : std::string("undetermined")));
  return s;
}

}  // namespace magrec
