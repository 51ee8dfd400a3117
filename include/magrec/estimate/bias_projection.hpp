// Exact elimination of the constant magnetometer bias Δ (docs/design.md §3).
//
// The seed's functional Φ = Σ_i {Σ_n r_in² − N Δ_i²}, Δ_i = mean_n r_in, equals Σ_i Σ_n (r_in − Δ_i)²:
// the squared norm of the residuals projected onto the complement of the three per-component
// constant vectors. Minimising it over the model parameters is the same as least squares with Δ
// as three extra linear unknowns. The same projection applied to the Jacobian columns gives the
// Jacobian of the projected residuals. With per-sample weights w_n (robust loss, see fit.hpp) the
// projection is the weighted one: Δ_i = Σ w_n r_in / Σ w_n.
//
// Layouts: residuals as a 3 x N matrix (nT, device frame D, column n = time n); Jacobians as
// 3N x m with row 3n+i for component i at time n.
#pragma once

#include <Eigen/Core>

namespace magrec {

// Subtracts the (weighted) per-component mean from `residual_nT`; returns that mean, which is the
// least-squares bias estimate. `weights` (size N, positive) may be null for unit weights.
Eigen::Vector3d project_out_bias(Eigen::Matrix3Xd& residual_nT, const Eigen::VectorXd* weights = nullptr);

// Subtracts from each Jacobian row 3n+i the (weighted) mean over n of the rows of component i;
// returns those means as a 3 x m matrix (∂(mean model)/∂x, used for the bias's covariance).
Eigen::MatrixXd project_out_bias_jacobian(Eigen::Ref<Eigen::MatrixXd> jacobian,
                                          const Eigen::VectorXd* weights = nullptr);

}  // namespace magrec
