// Relabelling the principal axes to the acute-angle convention (see body_frame_convention.hpp).
// Angles in rad, ω in rad/s, p in seed units.
#include "magrec/estimate/body_frame_convention.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>

#include "magrec/estimate/kinematic_model.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {

Eigen::Vector3d device_angles_from_matrix(const Eigen::Matrix3d& a) {
  // Row 2 of A is (sβ, cβ cγ, −cβ sγ); column 1 is (cα cβ, sβ, −sα cβ).
  const double beta = std::asin(std::clamp(a(1, 0), -1.0, 1.0));
  const double gamma = std::atan2(-a(1, 2), a(1, 1));
  const double alpha = std::atan2(-a(2, 0), a(0, 0));
  return {gamma, alpha, beta};
}

Eigen::Matrix3d canonicalise_body_frame(RotationalState& state, ModelParameters& params) {
  const Eigen::Matrix3d a = device_matrix(params.gamma_rad, params.alpha_rad, params.beta_rad);
  // The 24 proper signed permutation matrices.
  Eigen::Matrix3d best = Eigen::Matrix3d::Identity();
  double best_trace = a.trace();
  const std::array<std::array<int, 3>, 6> perms = {{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& perm : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
      for (int j = 0; j < 3; ++j) p(perm[static_cast<std::size_t>(j)], j) = (signs >> j) & 1 ? -1.0 : 1.0;
      if (p.determinant() < 0.0) continue;
      const double trace = (a * p).trace();
      if (trace > best_trace + 1e-12) {
        best_trace = trace;
        best = p;
      }
    }
  }
  if (best.isIdentity()) return best;
  // Moments with I3 = 1 in the old labelling, then permuted: I'_j = I_{σ(j)}.
  const Eigen::Vector3d moments(params.lambda, 1.0 + params.lambda * params.mu, 1.0);
  const Eigen::Vector3d permuted = (best.transpose() * moments.asDiagonal() * best).diagonal();
  const Eigen::Vector3d dipole = moments[0] * params.p_seed;  // m = I1 p (moments in the scale I3 = 1)
  params.lambda = permuted[0] / permuted[2];
  params.mu = (permuted[1] - permuted[2]) / permuted[0];
  params.p_seed = best.transpose() * dipole / permuted[0];  // p' = m' / I1'
  const Eigen::Vector3d angles = device_angles_from_matrix(a * best);
  params.gamma_rad = angles[0];
  params.alpha_rad = angles[1];
  params.beta_rad = angles[2];
  state.omega_body_rad_s = best.transpose() * state.omega_body_rad_s;
  // A torque M e_k becomes Pᵀ M e_k = P(k, k') M e_k' about the axis k' that takes the moment
  // I_k: ε' = P(k, k') ε, and its rate likewise.
  if (params.torque_axis != 0) {
    const int k = params.torque_axis - 1;
    for (int j = 0; j < 3; ++j) {
      if (best(k, j) == 0.0) continue;
      params.torque_axis = j + 1;
      params.epsilon_rad_s2 *= best(k, j);
      params.epsilon_rate_rad_s3 *= best(k, j);
      break;
    }
  }
  const Eigen::Matrix3d c = quaternion_to_matrix(state.q_body_to_teme) * best;
  state.q_body_to_teme = matrix_to_quaternion(c);
  return best;
}

bool relabelling_allowed(const FixedParameters& fixed) {
  const std::array<bool, kNumFitParameters> mask = fixed.mask();
  return std::none_of(mask.begin() + kP1, mask.end(), [](bool f) { return f; });
}

}  // namespace magrec
