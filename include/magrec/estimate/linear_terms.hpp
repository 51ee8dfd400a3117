// The linear nuisance terms of the measurement model, eliminated exactly by variable projection
// at every evaluation of the fit (docs/estimation.md, "Magnetometer calibration").
//
// Model: h⁽ⁿ⁾ = S ĝ_n + Δ + Δ' t_n + Σ_j k_j r_j(t_n) + noise, ĝ_n = A h°(t_n) the model without
// calibration [nT, D], t_n in s since t1, r_j given bias regressors (sun-sensor currents, an eclipse
// indicator: anything the bias follows linearly) with per-axis coefficients k_j [nT per unit of r_j]. S = I + E is the
// magnetometer's scale / soft-iron matrix; the terms linear in the residual are the free entries of E (by
// `Calibration`: none 0, scale 3 (diagonal), symmetric 6 (S = Sᵀ), full 9), the bias Δ (3) and, with `bias_drift`, its
// rate Δ' (3). For given nonlinear parameters (the 14 of parameters.hpp) they enter linearly, with a design matrix X
// built from ĝ, ones and t: the fit minimises the residuals projected onto the complement of the
// span of X (weighted by w_n per time), which is least squares over both sets.
//
// Term order (names in `linear_term_names`): the S entries (scale S11 S22 S33; symmetric S11 S12
// S13 S22 S23 S33; full S11 S12 S13 S21 … S33, row i = device axis i), then bias1..3 [nT], then
// drift1..3 [nT/s], then <name>_1..3 of each regressor [nT per unit of it]. S entries are
// dimensionless.
//
// Layouts: residuals 3 x N (column n = time n); Jacobians 3N x m with row 3n+i (component i of
// time n). With Calibration::kNone and no drift nothing changes from bias_projection.hpp (the same
// per-component mean removal, bit for bit).
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace magrec {

enum class Calibration { kNone, kScale, kSymmetric, kFull };

// "none", "scale", "symmetric", "full"; parse throws InputError naming `where` for another name.
std::string_view calibration_name(Calibration c);
Calibration parse_calibration(std::string_view name, std::string_view where);

// A series the bias follows linearly, one value per time of the fit (the same times as the model).
struct BiasRegressor {
  std::string name;  // term names are <name>_1, <name>_2, <name>_3 (device axes)
  std::string unit;  // of the values, for reports ("mA", "1"); coefficients are nT per this unit
  std::vector<double> values;
};

struct LinearTermsSpec {
  Calibration calibration = Calibration::kNone;
  bool bias_drift = false;
  // Terms held at a given value instead of estimated (names of linear_term_names; S entries as
  // values of S, not of E): the profile-likelihood tests use it. Empty in normal use.
  std::map<std::string, double> held;
  std::vector<BiasRegressor> regressors;

  // Only the bias, estimated: the elimination is the plain weighted mean removal.
  bool bias_only() const {
    return calibration == Calibration::kNone && !bias_drift && held.empty() && regressors.empty();
  }
};

// Number of S entries estimated by the mode: 0, 3, 6, 9.
int num_calibration_terms(Calibration c);
// Every linear term of the spec, held ones included, in the order above.
std::vector<std::string> linear_term_names(const LinearTermsSpec& spec);

// A calibration held in common by several sessions (the joint fit, joint_fit.hpp) is not
// eliminated per session but solved for as parameters: its S entries (values of S, in the term
// order and with the names of linear_term_names, e.g. S11 S12 S13 S22 S23 S33 for symmetric) enter
// the model as S ĝ. These give the entries' names, the entries of S = I, S from entries, and
// ∂(S ĝ)/∂entries (3N x num_calibration_terms(c), row 3n+i, in nT; a symmetric off-diagonal entry
// moves both S_ij and S_ji).
std::vector<std::string> calibration_entry_names(Calibration c);
Eigen::VectorXd identity_calibration_entries(Calibration c);
Eigen::Matrix3d calibration_matrix_from_entries(Calibration c, const double* entries);
Eigen::MatrixXd calibration_entry_jacobian(Calibration c, const Eigen::Matrix3Xd& g_nT);
// Whether `name` names an S entry (S11 ... S33, any mode).
bool is_calibration_entry_name(std::string_view name);
// The σ's of the entries (calibration_entry_names(c) order) as a 3 x 3 matrix: each at (i, j),
// and at (j, i) too for symmetric; NaN where S has no entry of its own.
Eigen::Matrix3d calibration_sigma_matrix(Calibration c, const Eigen::VectorXd& entry_sigma);

// The part of the bias that varies in time, Δ' t_n + Σ_j k_j r_j(t_n) (3 x N, nT), for the terms'
// values (in linear_term_names order; S entries are ignored).
Eigen::Matrix3Xd varying_bias_nT(const LinearTermsSpec& spec, const std::vector<double>& times_s,
                                 const Eigen::VectorXd& values);

// The elimination at one point of the nonlinear parameters: built from the model ĝ (3 x N), the
// times [s since t1] and the per-time weights (all positive; size N). Throws InputError for an
// unknown held name. Holds references to `times_s` and `weights`; they must outlive it.
class LinearTerms {
 public:
  LinearTerms(const LinearTermsSpec& spec, const std::vector<double>& times_s, const Eigen::VectorXd& weights,
              const Eigen::Matrix3Xd& g_nT);

  int size() const { return static_cast<int>(names_.size()); }     // every term, held ones included
  int num_free() const { return static_cast<int>(free_.size()); }  // the estimated ones
  int rank() const { return rank_; }                               // of the weighted design (free terms)
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<int>& free_terms() const { return free_; }  // indices of the estimated terms

  // e = h − ĝ on input; on output the residual h − S ĝ − Δ − Δ' t of the least-squares terms.
  // Returns every term's value (held ones at their value).
  Eigen::VectorXd eliminate(Eigen::Matrix3Xd& e) const;

  // S from the terms' values (I plus the estimated and held entries).
  Eigen::Matrix3d calibration_matrix(const Eigen::VectorXd& values) const;
  Eigen::Vector3d bias(const Eigen::VectorXd& values) const { return values.segment<3>(bias_offset_); }
  Eigen::Vector3d drift(const Eigen::VectorXd& values) const;  // zero without bias_drift
  // Index of the first term of the drift (-1 without) and of the regressors (size() without).
  int drift_offset() const { return drift_offset_; }
  int regressor_offset() const { return regressor_offset_; }

  // The Jacobian of the weighted projected residuals in Kaufman's form: `jacobian` = ∂ĝ/∂x
  // (3N x m, unweighted) on input, P⊥ W^½ (S ∂ĝ/∂x) on output, the sign of ∂ĥ/∂x (the residual's
  // Jacobian is its negative). Returns B = X̃⁺ W^½ (S ∂ĝ/∂x) (num_free x m, X̃ = W^½ X): the
  // change of the free terms' least-squares values per unit x is −B (0 rows beyond the rank).
  Eigen::MatrixXd project_jacobian(Eigen::Ref<Eigen::MatrixXd> jacobian, const Eigen::Matrix3d& s) const;

  // (X̃ᵀ X̃)⁻¹ over the free terms (num_free²), NaN rows/columns for terms the design does not
  // determine (rank deficiency).
  Eigen::MatrixXd inverse_normal_matrix() const;

 private:
  enum class Kind { kS, kBias, kDrift, kRegressor };
  void fill_column(int term, const Eigen::Matrix3Xd& g, Eigen::Ref<Eigen::VectorXd> column) const;

  const std::vector<double>& times_;
  const Eigen::VectorXd& weights_;
  Calibration calibration_;
  std::vector<std::string> names_;
  std::vector<Kind> kind_;
  // S entry (row, column) of each S term; (component, component) for Δ, Δ'; (component, regressor)
  std::vector<std::pair<int, int>> entry_;
  std::vector<std::vector<double>> regressors_;
  std::vector<int> free_;
  Eigen::VectorXd held_value_;  // per term (NaN: free)
  int bias_offset_ = 0;
  int drift_offset_ = -1;
  int regressor_offset_ = 0;
  bool mean_only_ = false;  // none, no drift, nothing held: plain weighted mean removal
  int rank_ = 0;
  Eigen::MatrixXd x_;           // 3N x num_free, unweighted design
  Eigen::Matrix3Xd held_part_;  // Σ held terms' columns × value (3 x N)
  Eigen::VectorXd sqrt_w_;
  Eigen::VectorXd column_scale_;  // norms of the weighted columns
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr_;
};

}  // namespace magrec
