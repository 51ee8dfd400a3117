// Variable projection of the linear nuisance terms (calibration S, bias Δ, drift Δ'): the weighted
// design from ĝ [nT, D], 1 and t [s since t1], its column-pivoted QR, the least-squares terms, the
// projected residuals and Kaufman's projected Jacobian. See linear_terms.hpp.
#include "magrec/estimate/linear_terms.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "magrec/core/error.hpp"
#include "magrec/estimate/bias_projection.hpp"

namespace magrec {

std::string_view calibration_name(Calibration c) {
  switch (c) {
    case Calibration::kNone:
      return "none";
    case Calibration::kScale:
      return "scale";
    case Calibration::kSymmetric:
      return "symmetric";
    case Calibration::kFull:
      return "full";
  }
  return "?";
}

Calibration parse_calibration(std::string_view name, std::string_view where) {
  for (Calibration c : {Calibration::kNone, Calibration::kScale, Calibration::kSymmetric, Calibration::kFull}) {
    if (name == calibration_name(c)) return c;
  }
  throw InputError(InputLocation{"", 0, std::string(where)},
                   fmt::format("unknown calibration '{}' (none, scale, symmetric, full)", name));
}

int num_calibration_terms(Calibration c) {
  switch (c) {
    case Calibration::kNone:
      return 0;
    case Calibration::kScale:
      return 3;
    case Calibration::kSymmetric:
      return 6;
    case Calibration::kFull:
      return 9;
  }
  throw InputError(InputLocation{"", 0, "calibration"}, "not a calibration mode");
}

namespace {

// (row, column) of each S entry of a mode, in term order.
std::vector<std::pair<int, int>> s_entries(Calibration c) {
  std::vector<std::pair<int, int>> out;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if ((c == Calibration::kScale && i == j) || (c == Calibration::kSymmetric && j >= i) || c == Calibration::kFull)
        out.emplace_back(i, j);
    }
  }
  return out;
}

}  // namespace

std::vector<std::string> linear_term_names(const LinearTermsSpec& spec) {
  std::vector<std::string> names = calibration_entry_names(spec.calibration);
  for (int i = 0; i < 3; ++i) names.push_back(fmt::format("bias{}", i + 1));
  if (spec.bias_drift)
    for (int i = 0; i < 3; ++i) names.push_back(fmt::format("drift{}", i + 1));
  for (const BiasRegressor& r : spec.regressors)
    for (int i = 0; i < 3; ++i) names.push_back(fmt::format("{}_{}", r.name, i + 1));
  return names;
}

std::vector<std::string> calibration_entry_names(Calibration c) {
  std::vector<std::string> names;
  for (const auto& [i, j] : s_entries(c)) names.push_back(fmt::format("S{}{}", i + 1, j + 1));
  return names;
}

bool is_calibration_entry_name(std::string_view name) {
  const std::vector<std::string> all = calibration_entry_names(Calibration::kFull);
  return std::find(all.begin(), all.end(), name) != all.end();
}

Eigen::Matrix3d calibration_sigma_matrix(Calibration c, const Eigen::VectorXd& entry_sigma) {
  Eigen::Matrix3d out = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const auto entries = s_entries(c);
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const auto [i, j] = entries[k];
    out(i, j) = entry_sigma[static_cast<Eigen::Index>(k)];
    if (c == Calibration::kSymmetric) out(j, i) = out(i, j);
  }
  return out;
}

Eigen::VectorXd identity_calibration_entries(Calibration c) {
  const auto entries = s_entries(c);
  Eigen::VectorXd out(static_cast<Eigen::Index>(entries.size()));
  for (std::size_t k = 0; k < entries.size(); ++k)
    out[static_cast<Eigen::Index>(k)] = entries[k].first == entries[k].second ? 1.0 : 0.0;
  return out;
}

Eigen::Matrix3d calibration_matrix_from_entries(Calibration c, const double* entries) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  const auto list = s_entries(c);
  for (std::size_t k = 0; k < list.size(); ++k) {
    const auto [i, j] = list[k];
    s(i, j) = entries[k];
    if (c == Calibration::kSymmetric) s(j, i) = entries[k];
  }
  return s;
}

Eigen::MatrixXd calibration_entry_jacobian(Calibration c, const Eigen::Matrix3Xd& g_nT) {
  const auto list = s_entries(c);
  const Eigen::Index n = g_nT.cols();
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(3 * n, static_cast<Eigen::Index>(list.size()));
  for (std::size_t k = 0; k < list.size(); ++k) {
    const auto [i, j] = list[k];
    const auto col = static_cast<Eigen::Index>(k);
    for (Eigen::Index t = 0; t < n; ++t) {
      out(3 * t + i, col) = g_nT(j, t);
      if (c == Calibration::kSymmetric && i != j) out(3 * t + j, col) = g_nT(i, t);
    }
  }
  return out;
}

Eigen::Matrix3Xd varying_bias_nT(const LinearTermsSpec& spec, const std::vector<double>& times_s,
                                 const Eigen::VectorXd& values) {
  const auto n = static_cast<Eigen::Index>(times_s.size());
  Eigen::Matrix3Xd out = Eigen::Matrix3Xd::Zero(3, n);
  int k = num_calibration_terms(spec.calibration) + 3;
  if (spec.bias_drift) {
    const Eigen::Vector3d rate = values.segment<3>(k);
    for (Eigen::Index t = 0; t < n; ++t) out.col(t) += rate * times_s[static_cast<std::size_t>(t)];
    k += 3;
  }
  for (const BiasRegressor& r : spec.regressors) {
    const Eigen::Vector3d coefficient = values.segment<3>(k);
    for (Eigen::Index t = 0; t < n; ++t) out.col(t) += coefficient * r.values[static_cast<std::size_t>(t)];
    k += 3;
  }
  return out;
}

LinearTerms::LinearTerms(const LinearTermsSpec& spec, const std::vector<double>& times_s,
                         const Eigen::VectorXd& weights, const Eigen::Matrix3Xd& g_nT)
    : times_(times_s), weights_(weights), calibration_(spec.calibration), names_(linear_term_names(spec)) {
  const int num_s = num_calibration_terms(spec.calibration);
  const auto entries = s_entries(spec.calibration);
  for (int k = 0; k < num_s; ++k) {
    kind_.push_back(Kind::kS);
    entry_.push_back(entries[static_cast<std::size_t>(k)]);
  }
  bias_offset_ = num_s;
  for (int i = 0; i < 3; ++i) {
    kind_.push_back(Kind::kBias);
    entry_.emplace_back(i, i);
  }
  if (spec.bias_drift) {
    drift_offset_ = num_s + 3;
    for (int i = 0; i < 3; ++i) {
      kind_.push_back(Kind::kDrift);
      entry_.emplace_back(i, i);
    }
  }
  regressor_offset_ = static_cast<int>(kind_.size());
  for (std::size_t j = 0; j < spec.regressors.size(); ++j) {
    const BiasRegressor& r = spec.regressors[j];
    if (r.values.size() != times_s.size())
      throw NumericalError(fmt::format("LinearTerms: bias regressor '{}' has {} values for {} times", r.name,
                                       r.values.size(), times_s.size()));
    for (double v : r.values)
      if (!std::isfinite(v))
        throw InputError(InputLocation{"", 0, "bias regressors"},
                         fmt::format("bias regressor '{}' has a non-finite value", r.name));
    for (int i = 0; i < 3; ++i) {
      kind_.push_back(Kind::kRegressor);
      entry_.emplace_back(i, static_cast<int>(j));
    }
    regressors_.push_back(r.values);
  }
  const int total = size();
  held_value_ = Eigen::VectorXd::Constant(total, std::numeric_limits<double>::quiet_NaN());
  for (const auto& [name, value] : spec.held) {
    int found = -1;
    for (int k = 0; k < total; ++k)
      if (names_[static_cast<std::size_t>(k)] == name) found = k;
    if (found < 0)
      throw InputError(InputLocation{"", 0, "held linear terms"},
                       fmt::format("'{}' is not a linear term of calibration '{}'{}", name,
                                   calibration_name(spec.calibration), spec.bias_drift ? " with drift" : ""));
    if (!std::isfinite(value))
      throw InputError(InputLocation{"", 0, "held linear terms"}, fmt::format("'{}' held at a non-finite value", name));
    held_value_[found] = value;
  }
  for (int k = 0; k < total; ++k)
    if (std::isnan(held_value_[k])) free_.push_back(k);

  const Eigen::Index n = g_nT.cols();
  if (weights.size() != n || static_cast<Eigen::Index>(times_s.size()) != n)
    throw NumericalError("LinearTerms: times, weights and model differ in size");
  mean_only_ = spec.bias_only();
  if (mean_only_) {
    rank_ = 3;
    return;
  }

  // The unweighted design of the free terms (S entries as E = S − I: the model is ĝ + X c) and
  // the fixed contribution of the held ones.
  const auto f = static_cast<Eigen::Index>(free_.size());
  x_.resize(3 * n, f);
  for (Eigen::Index a = 0; a < f; ++a) fill_column(free_[static_cast<std::size_t>(a)], g_nT, x_.col(a));
  held_part_ = Eigen::Matrix3Xd::Zero(3, n);
  Eigen::VectorXd column(3 * n);
  for (int k = 0; k < total; ++k) {
    if (std::isnan(held_value_[k])) continue;
    fill_column(k, g_nT, column);
    const double e_value =
        kind_[static_cast<std::size_t>(k)] == Kind::kS &&
                entry_[static_cast<std::size_t>(k)].first == entry_[static_cast<std::size_t>(k)].second
            ? held_value_[k] - 1.0
            : held_value_[k];
    held_part_ += e_value * Eigen::Map<const Eigen::Matrix3Xd>(column.data(), 3, n);
  }
  sqrt_w_ = weights.cwiseSqrt();
  // The weighted, column-scaled design W^½ X D⁻¹ is evaluated straight into the QR's storage (no
  // copy of the 3N-row design beside x_: 43 MB at N = 200 000 with a symmetric S).
  Eigen::VectorXd sqrt_w_rows(3 * n);
  for (Eigen::Index k = 0; k < n; ++k) sqrt_w_rows.segment<3>(3 * k).setConstant(sqrt_w_[k]);
  column_scale_.resize(f);
  for (Eigen::Index a = 0; a < f; ++a) {
    column_scale_[a] = sqrt_w_rows.cwiseProduct(x_.col(a)).norm();
    if (!(column_scale_[a] > 0.0) || !std::isfinite(column_scale_[a])) column_scale_[a] = 1.0;
  }
  qr_.setThreshold(1e-10);
  qr_.compute(sqrt_w_rows.asDiagonal() * x_ * column_scale_.cwiseInverse().asDiagonal());
  rank_ = static_cast<int>(qr_.rank());
}

void LinearTerms::fill_column(int term, const Eigen::Matrix3Xd& g, Eigen::Ref<Eigen::VectorXd> column) const {
  column.setZero();
  const Eigen::Index n = g.cols();
  const auto [i, j] = entry_[static_cast<std::size_t>(term)];
  switch (kind_[static_cast<std::size_t>(term)]) {
    case Kind::kS:
      for (Eigen::Index k = 0; k < n; ++k) {
        column[3 * k + i] = g(j, k);
        if (calibration_ == Calibration::kSymmetric && i != j) column[3 * k + j] = g(i, k);
      }
      break;
    case Kind::kBias:
      for (Eigen::Index k = 0; k < n; ++k) column[3 * k + i] = 1.0;
      break;
    case Kind::kDrift:
      for (Eigen::Index k = 0; k < n; ++k) column[3 * k + i] = times_[static_cast<std::size_t>(k)];
      break;
    case Kind::kRegressor: {
      const std::vector<double>& r = regressors_[static_cast<std::size_t>(j)];
      for (Eigen::Index k = 0; k < n; ++k) column[3 * k + i] = r[static_cast<std::size_t>(k)];
      break;
    }
  }
}

Eigen::VectorXd LinearTerms::eliminate(Eigen::Matrix3Xd& e) const {
  if (mean_only_) return project_out_bias(e, &weights_);
  const Eigen::Index n = e.cols();
  e -= held_part_;
  Eigen::VectorXd y(3 * n);
  for (Eigen::Index k = 0; k < n; ++k) y.segment<3>(3 * k) = sqrt_w_[k] * e.col(k);
  y.applyOnTheLeft(qr_.householderQ().adjoint());
  const Eigen::VectorXd z =
      qr_.matrixQR().topLeftCorner(rank_, rank_).triangularView<Eigen::Upper>().solve(y.head(rank_));
  const auto f = static_cast<Eigen::Index>(free_.size());
  Eigen::VectorXd c = Eigen::VectorXd::Zero(f);
  const auto& perm = qr_.colsPermutation().indices();
  for (Eigen::Index a = 0; a < rank_; ++a) c[perm[a]] = z[a] / column_scale_[perm[a]];
  const Eigen::VectorXd fitted = x_ * c;
  e -= Eigen::Map<const Eigen::Matrix3Xd>(fitted.data(), 3, n);

  Eigen::VectorXd values = held_value_;
  for (Eigen::Index a = 0; a < f; ++a) {
    const int k = free_[static_cast<std::size_t>(a)];
    const auto [i, j] = entry_[static_cast<std::size_t>(k)];
    values[k] = c[a] + (kind_[static_cast<std::size_t>(k)] == Kind::kS && i == j ? 1.0 : 0.0);
  }
  return values;
}

Eigen::Matrix3d LinearTerms::calibration_matrix(const Eigen::VectorXd& values) const {
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  for (int k = 0; k < bias_offset_; ++k) {
    const auto [i, j] = entry_[static_cast<std::size_t>(k)];
    s(i, j) = values[k];
    if (calibration_ == Calibration::kSymmetric) s(j, i) = values[k];
  }
  return s;
}

Eigen::Vector3d LinearTerms::drift(const Eigen::VectorXd& values) const {
  return drift_offset_ < 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(values.segment<3>(drift_offset_));
}

Eigen::MatrixXd LinearTerms::project_jacobian(Eigen::Ref<Eigen::MatrixXd> jacobian, const Eigen::Matrix3d& s) const {
  const Eigen::Index n = jacobian.rows() / 3;
  if (mean_only_) {
    Eigen::MatrixXd mean = project_out_bias_jacobian(jacobian, &weights_);
    for (Eigen::Index k = 0; k < n; ++k) jacobian.middleRows(3 * k, 3) *= std::sqrt(weights_[k]);
    return mean;
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Matrix3d sw = sqrt_w_[k] * s;
    for (Eigen::Index c = 0; c < jacobian.cols(); ++c) {
      const Eigen::Vector3d column = sw * jacobian.block<3, 1>(3 * k, c);
      jacobian.block<3, 1>(3 * k, c) = column;
    }
  }
  jacobian.applyOnTheLeft(qr_.householderQ().adjoint());
  const Eigen::MatrixXd top =
      qr_.matrixQR().topLeftCorner(rank_, rank_).triangularView<Eigen::Upper>().solve(jacobian.topRows(rank_));
  const auto f = static_cast<Eigen::Index>(free_.size());
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(f, jacobian.cols());
  const auto& perm = qr_.colsPermutation().indices();
  for (Eigen::Index a = 0; a < rank_; ++a) b.row(perm[a]) = top.row(a) / column_scale_[perm[a]];
  jacobian.topRows(rank_).setZero();
  jacobian.applyOnTheLeft(qr_.householderQ());
  return b;
}

Eigen::MatrixXd LinearTerms::inverse_normal_matrix() const {
  if (mean_only_) return Eigen::MatrixXd::Identity(3, 3) / weights_.sum();
  const auto f = static_cast<Eigen::Index>(free_.size());
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(f, f, std::numeric_limits<double>::quiet_NaN());
  const Eigen::MatrixXd r_inv = qr_.matrixQR()
                                    .topLeftCorner(rank_, rank_)
                                    .triangularView<Eigen::Upper>()
                                    .solve(Eigen::MatrixXd::Identity(rank_, rank_));
  const Eigen::MatrixXd m = r_inv * r_inv.transpose();
  const auto& perm = qr_.colsPermutation().indices();
  for (Eigen::Index a = 0; a < rank_; ++a)
    for (Eigen::Index b = 0; b < rank_; ++b)
      out(perm[a], perm[b]) = m(a, b) / (column_scale_[perm[a]] * column_scale_[perm[b]]);
  return out;
}

}  // namespace magrec
