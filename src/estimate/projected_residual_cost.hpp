// The Ceres cost function of a fit: the weighted residual vector of all 3N measurement components
// (one residual block) with the linear terms (bias, and calibration / drift when asked,
// linear_terms.hpp) eliminated, and its Jacobian from the model's analytic one (Kaufman's
// projected form, exact when only the bias is eliminated).
//
// Parameter blocks: [0] the attitude quaternion (4, on BodyRotationManifold), then one scalar
// block for each of ω1, ω2, ω3, p1, p2, p3, λ, μ, ε, ε̇, γ, α, β (ModelParameterIndex 3..15).
// Residual r_{3n+i} = √w_n (h − ĥ − Δ_w)_i [nT], Δ_w the weighted mean (bias_projection.hpp); with
// calibration r = √w_n (h − S ĝ − Δ − Δ' t)_i, the terms the weighted least-squares ones.
// With reduced rows (the single-session fit) Ceres sees the 16 rows of reduce_rows() instead of
// the 3N: the same cost, gradient and Levenberg–Marquardt steps, without Ceres' copies of a
// 3N-row Jacobian (memory, and its dense QR per iteration).
// Evaluate returns false (a rejected trial step) outside the physical inertia domain or when the
// model cannot be evaluated.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <mutex>
#include <utility>

#include "evaluation_cache.hpp"
#include "magrec/estimate/forward_model.hpp"
#include "magrec/estimate/linear_terms.hpp"
#include "magrec/estimate/parameters.hpp"

namespace magrec::detail {

// The rows of a least-squares problem reduced to its triangular factor. `projected` (rows x p,
// rows > p, the sign of ∂ĥ/∂x) is destroyed: Householder QR in place, projected = Q R. With
// `residual` r: `reduced_residual` = [Q₁ᵀ r; ‖r − Q₁Q₁ᵀ r‖] (p + 1). Returns [R; 0] ((p + 1) x p).
// Then ‖r − projected δ‖² = ‖reduced_residual − [R; 0] δ‖² for every δ, and the normal matrices
// are equal: a least-squares solver takes the same steps on the p + 1 rows as on all of them.
Eigen::MatrixXd reduce_rows(Eigen::MatrixXd& projected, const Eigen::VectorXd* residual = nullptr,
                            Eigen::VectorXd* reduced_residual = nullptr);

// The inertia coordinates of the solver when λ and μ are both free: the λ slot holds
// k3 = (I1 − I2)/I3 = λ(1 − μ) − 1 and μ = k1 = (I2 − I3)/I1 stays. The physical domain (positive
// moments, triangle inequalities) is then exactly the box k1, k3 ∈ [−1, 1], and Euler's equations
// are linear in (k1, k3) apart from the torque terms, which straightens the curved λ–μ valley of
// near-axisymmetric bodies (fit.hpp). λ = (1 + k3)/(1 − k1).
inline double k3_from_lambda(double lambda, double mu) { return lambda * (1.0 - mu) - 1.0; }
inline double lambda_from_k3(double k3, double mu) { return (1.0 + k3) / (1.0 - mu); }

// The state and parameters of solver values (x in (λ, μ)); `torque_axis` is the fit's (0: none,
// ε and ε̇ then 0 whatever x holds).
inline void to_state(const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x, int torque_axis,
                     RotationalState& state, ModelParameters& params) {
  Eigen::Matrix<double, kNumFitParameters, 1> full;
  full.head<3>().setZero();
  full.tail<kNumScalarBlocks>() = x;
  unpack_parameters(full, state, params);
  params.torque_axis = torque_axis;
  if (torque_axis == 0) params.epsilon_rad_s2 = params.epsilon_rate_rad_s3 = 0.0;
  state.q_body_to_teme = q / q.norm();
}

// terms.project_jacobian(jacobian, s) (linear_terms.hpp) on a model Jacobian of all 16 columns.
// Without a torque axis and with more linear terms than the bias, the ε, ε̇ columns (zero then)
// are left out of the products, so that the other columns come out bit for bit as the 14-column
// fit gave them (the blocked Householder products round differently with another column count):
// the columns after them are moved down over them and the first 14 projected in place (a copy of the
// 3N x 14 would be 67 MB at N = 200 000). The bias alone is removed column by column. Returns B
// with zero ε, ε̇ columns then.
inline Eigen::MatrixXd project_model_jacobian(const LinearTerms& terms, Eigen::MatrixXd& jacobian,
                                              const Eigen::Matrix3d& s, int torque_axis) {
  const bool bias_only = terms.size() == 3 && terms.free_terms().size() == 3;
  if (torque_axis != 0 || bias_only) return terms.project_jacobian(jacobian, s);
  constexpr Eigen::Index kTorqueColumns = kEpsilonRate - kEpsilon + 1;
  const Eigen::Index kept = jacobian.cols() - kTorqueColumns, after = kept - kEpsilon;
  // The columns after ε, ε̇ move down over them (zero columns: nothing is lost), and back after.
  for (Eigen::Index c = kEpsilon; c < kept; ++c) jacobian.col(c) = jacobian.col(c + kTorqueColumns);
  const Eigen::MatrixXd b_narrow = terms.project_jacobian(jacobian.leftCols(kept), s);
  for (Eigen::Index c = jacobian.cols() - 1; c >= kEpsilon + kTorqueColumns; --c)
    jacobian.col(c) = jacobian.col(c - kTorqueColumns);
  jacobian.middleCols(kEpsilon, kTorqueColumns).setZero();
  Eigen::MatrixXd b(b_narrow.rows(), jacobian.cols());
  b.leftCols(kEpsilon) = b_narrow.leftCols(kEpsilon);
  b.middleCols(kEpsilon, kTorqueColumns).setZero();
  b.rightCols(after) = b_narrow.rightCols(after);
  return b;
}

// A calibration shared by the sessions of a joint fit, applied to the model before the
// elimination: ĝ ← S ĝ and, with `jacobian` (3N x 15 on input, ∂ĝ/∂x), [S ∂ĝ/∂x | ∂(S ĝ)/∂s]
// (3N x (15 + num_calibration_terms(c))); `entries` as calibration_entry_names(c). Nothing for kNone.
void apply_shared_calibration(Calibration c, const double* entries, Eigen::Matrix3Xd& g_nT, Eigen::MatrixXd* jacobian);

// The solver's values of the blocks [attitude, ω1..β] (q, and x in (λ, μ): with `inertia_k3` the
// λ block holds k3) and the state and parameters they stand for. False outside the physical
// inertia domain or for non-finite values (a trial step to reject).
bool read_model_blocks(double const* const* parameters, bool inertia_k3, int torque_axis, Eigen::Vector4d& q,
                       Eigen::Matrix<double, kNumScalarBlocks, 1>& x, RotationalState& state, ModelParameters& params);

// The Ceres Jacobians of the blocks [attitude, ω1..β] of a residual r = (data) − (model) from the
// model's (projected) Jacobian in tangent coordinates, rows × 15 (∂model/∂x, modified in place:
// with `inertia_k3` its λ, μ columns are turned into the solver's (k3, μ)). Null entries of
// `jacobians` are skipped.
void write_model_block_jacobians(Eigen::MatrixXd& model_jacobian, const Eigen::Vector4d& q,
                                 const ModelParameters& params, bool inertia_k3, double** jacobians);

// Residual r_{3n+i} = √w_n (h − ĥ − Δ_w)_i and its Jacobian, one Ceres residual block of 3N.
class ProjectedResidualCost final : public ceres::CostFunction {
 public:
  // `inertia_k3`: the λ block holds k3 (see k3_from_lambda) and the Jacobian is taken in (k3, μ).
  // `torque_axis`: of the model's constant torque (0: none; the ε block is then held by the caller).
  // `shared_calibration` (joint fit): a last parameter block of its S entries, applied to the model
  // by apply_shared_calibration (`linear` then eliminates no S of its own).
  // `reduced_rows`: the kNumFitParameters + 1 rows of reduce_rows() instead of the 3N (when 3N is
  // more and there is no shared calibration); the Jacobian is then always computed.
  ProjectedResidualCost(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                        EvaluationCache& cache, bool always_jacobian = true, LinearTermsSpec linear = {},
                        bool inertia_k3 = false, int torque_axis = 0,
                        Calibration shared_calibration = Calibration::kNone, bool reduced_rows = false)
      : model_(model),
        h_(h),
        weights_(weights),
        linear_(std::move(linear)),
        sqrt_w_(weights.cwiseSqrt()),
        cache_(cache),
        always_jacobian_(always_jacobian),
        inertia_k3_(inertia_k3),
        torque_axis_(torque_axis),
        shared_calibration_(shared_calibration),
        reduced_rows_(reduced_rows && shared_calibration == Calibration::kNone &&
                      3 * h.cols() > kNumFitParameters + 1) {
    set_num_residuals(reduced_rows_ ? kNumFitParameters + 1 : static_cast<int>(3 * h.cols()));
    mutable_parameter_block_sizes()->push_back(4);
    for (int b = 0; b < kNumScalarBlocks; ++b) mutable_parameter_block_sizes()->push_back(1);
    if (shared_calibration != Calibration::kNone)
      mutable_parameter_block_sizes()->push_back(num_calibration_terms(shared_calibration));
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  // With reduced rows and only the bias eliminated, sessions of more than this many samples stream
  // the Jacobian in blocks of this many (stream_reduced_rows); shorter ones materialise it.
  static constexpr std::size_t kStreamBlockSamples = 4096;
  void set_stream_block_samples(std::size_t samples) { stream_block_samples_ = samples; }  // for tests

 private:
  // Evaluate() with reduced rows, at the blocks it read.
  bool evaluate_reduced(const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x,
                        const RotationalState& state, const ModelParameters& params, double* residuals,
                        double** jacobians) const;
  bool stream_reduced_rows(const RotationalState& state, const ModelParameters& params, Eigen::Matrix3Xd& h_model,
                           Eigen::VectorXd& reduced_residual, Eigen::MatrixXd& reduced_jacobian,
                           Eigen::MatrixXd& b_all) const;

  const ForwardModel& model_;
  const Eigen::Matrix3Xd& h_;
  const Eigen::VectorXd& weights_;
  LinearTermsSpec linear_;
  Eigen::VectorXd sqrt_w_;
  EvaluationCache& cache_;
  bool always_jacobian_;  // compute (and cache) the Jacobian even when Ceres asks for residuals only
  bool inertia_k3_;
  int torque_axis_;
  Calibration shared_calibration_;
  bool reduced_rows_;
  std::size_t stream_block_samples_ = kStreamBlockSamples;
};

}  // namespace magrec::detail
