// Constant-body-rate rigid rotation as a ForwardModel: ĥ(t) = A Exp(ωt)ᵀ C(Q1)ᵀ h_I(t), nT in D,
// with its analytic Jacobian (see kinematic_model.hpp).
#include "magrec/estimate/kinematic_model.hpp"

#include <cmath>
#include <utility>

#include "magrec/core/error.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {

Eigen::Matrix3d rotation_matrix_from_vector(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  const Eigen::Matrix3d k = cross_matrix(phi);
  double a, b;  // sin(θ)/θ, (1 − cos θ)/θ²
  if (angle < 1e-4) {
    const double t2 = angle * angle;
    a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0;
    b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
  } else {
    a = std::sin(angle) / angle;
    b = (1.0 - std::cos(angle)) / (angle * angle);
  }
  return Eigen::Matrix3d::Identity() + a * k + b * k * k;
}

Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  const Eigen::Matrix3d k = cross_matrix(phi);
  double b, c;  // (1 − cos θ)/θ², (θ − sin θ)/θ³
  if (angle < 1e-4) {
    const double t2 = angle * angle;
    b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
    c = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
  } else {
    b = (1.0 - std::cos(angle)) / (angle * angle);
    c = (angle - std::sin(angle)) / (angle * angle * angle);
  }
  return Eigen::Matrix3d::Identity() - b * k + c * k * k;
}

KinematicModel::KinematicModel(const Environment& environment, std::vector<double> times_s)
    : t1_(environment.t1()), times_s_(std::move(times_s)), h_teme_nT_(3, static_cast<Eigen::Index>(times_s_.size())) {
  Eigen::Vector3d r_km, h_nT;
  for (std::size_t n = 0; n < times_s_.size(); ++n) {
    environment.evaluate(times_s_[n], r_km, h_nT);
    h_teme_nT_.col(static_cast<Eigen::Index>(n)) = h_nT;
  }
}

KinematicModel::KinematicModel(UtcInstant t1, std::vector<double> times_s, Eigen::Matrix3Xd h_teme_nT)
    : t1_(t1), times_s_(std::move(times_s)), h_teme_nT_(std::move(h_teme_nT)) {
  if (h_teme_nT_.cols() != static_cast<Eigen::Index>(times_s_.size())) {
    throw NumericalError("KinematicModel: field samples and times differ in number");
  }
}

void KinematicModel::predict(const RotationalState& initial, const ModelParameters& params,
                             Eigen::Matrix3Xd& h_device_nT, Eigen::MatrixXd* jacobian) const {
  const Eigen::Index n = static_cast<Eigen::Index>(times_s_.size());
  const Eigen::Matrix3d teme_to_body = quaternion_to_matrix(initial.q_body_to_teme).transpose();
  const Eigen::Matrix3d a = device_matrix(params.gamma_rad, params.alpha_rad, params.beta_rad);
  const DeviceMatrixPartials partials = device_matrix_partials(params.gamma_rad, params.alpha_rad, params.beta_rad);
  const Eigen::Matrix3d& da_g = partials.d_gamma;
  const Eigen::Matrix3d& da_a = partials.d_alpha;
  const Eigen::Matrix3d& da_b = partials.d_beta;
  const Eigen::Vector3d& omega = initial.omega_body_rad_s;
  h_device_nT.resize(3, n);
  if (jacobian) jacobian->setZero(3 * n, kNumModelParameters);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double t = times_s_[static_cast<std::size_t>(k)];
    const Eigen::Vector3d phi = -t * omega;
    const Eigen::Matrix3d e = rotation_matrix_from_vector(phi);  // Exp(ωt)ᵀ
    const Eigen::Vector3d v = teme_to_body * h_teme_nT_.col(k);  // field in B at t1's attitude
    const Eigen::Vector3d u = e * v;                             // field in B at t
    h_device_nT.col(k) = a * u;
    if (!jacobian) continue;
    const Eigen::Matrix3d ev = e * cross_matrix(v);
    jacobian->block<3, 3>(3 * k, kTheta1) = a * ev;
    jacobian->block<3, 3>(3 * k, kOmega1) = t * a * ev * so3_right_jacobian(phi);
    jacobian->block<3, 1>(3 * k, kGamma) = da_g * u;
    jacobian->block<3, 1>(3 * k, kAlpha) = da_a * u;
    jacobian->block<3, 1>(3 * k, kBeta) = da_b * u;
  }
}

}  // namespace magrec
