// Closed-form attitude and bias for a given constant body rate (linear least squares, SO(3)
// projection, Wahba/bias alternation); nT, s, rad/s. See kinematic_start.hpp.
#include "magrec/estimate/kinematic_start.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "magrec/core/robust_stats.hpp"
#include "magrec/estimate/kinematic_model.hpp"

namespace magrec {

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

KinematicStart kinematic_start(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_device_nT,
                               const Eigen::Matrix3Xd& h_teme_nT, const Eigen::Vector3d& omega, int alternations) {
  const Eigen::Index m = h_device_nT.cols();
  std::vector<Eigen::Matrix3d> e(static_cast<std::size_t>(m));
  for (Eigen::Index k = 0; k < m; ++k) {
    e[static_cast<std::size_t>(k)] = rotation_matrix_from_vector(-times_s[static_cast<std::size_t>(k)] * omega);
  }
  // Linear least squares in (vec R column-major, Δ): h_n = Σ_j v_nj E_n R[:, j] + Δ. The data are
  // scaled to ~1 so the pseudo-inverse tolerance is meaningful.
  const double scale = 1.0 / std::max(1.0, h_teme_nT.colwise().norm().maxCoeff());
  Eigen::Matrix<double, 12, 12> normal = Eigen::Matrix<double, 12, 12>::Zero();
  Eigen::Matrix<double, 12, 1> rhs = Eigen::Matrix<double, 12, 1>::Zero();
  for (Eigen::Index k = 0; k < m; ++k) {
    Eigen::Matrix<double, 3, 12> row;
    const Eigen::Vector3d v = scale * h_teme_nT.col(k);
    for (int j = 0; j < 3; ++j) row.block<3, 3>(0, 3 * j) = v[j] * e[static_cast<std::size_t>(k)];
    row.block<3, 3>(0, 9) = Eigen::Matrix3d::Identity();
    normal += row.transpose() * row;
    rhs += row.transpose() * (scale * h_device_nT.col(k));
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, 12, 12>> svd(normal, Eigen::ComputeFullU | Eigen::ComputeFullV);
  svd.setThreshold(1e-8);
  const Eigen::Matrix<double, 12, 1> x = svd.solve(rhs);
  Eigen::Matrix3d r;
  for (int j = 0; j < 3; ++j) r.col(j) = x.segment<3>(3 * j);
  r = nearest_rotation(r);
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();

  auto update_bias = [&] {
    bias.setZero();
    for (Eigen::Index k = 0; k < m; ++k) {
      bias += h_device_nT.col(k) - e[static_cast<std::size_t>(k)] * r * h_teme_nT.col(k);
    }
    bias /= static_cast<double>(m);
  };
  update_bias();
  for (int it = 0; it < alternations; ++it) {
    Eigen::Matrix3d b = Eigen::Matrix3d::Zero();
    for (Eigen::Index k = 0; k < m; ++k) {
      const Eigen::Vector3d u = e[static_cast<std::size_t>(k)].transpose() * (h_device_nT.col(k) - bias);
      b += u * h_teme_nT.col(k).transpose();
    }
    r = nearest_rotation(b);
    update_bias();
  }
  KinematicStart out;
  out.bias_nT = bias;
  double phi = 0.0;
  for (Eigen::Index k = 0; k < m; ++k) {
    phi += (h_device_nT.col(k) - bias - e[static_cast<std::size_t>(k)] * r * h_teme_nT.col(k)).squaredNorm();
  }
  out.phi_nT2 = phi;
  out.q_body_to_teme = matrix_to_quaternion(r.transpose());
  return out;
}

Eigen::Vector3d chord_rate_estimate(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h, std::size_t count) {
  count = std::min<std::size_t>(count, static_cast<std::size_t>(h.cols()));
  if (count < 4) return Eigen::Vector3d::Zero();
  Eigen::Matrix3Xd chords(3, static_cast<Eigen::Index>(count - 1));
  for (std::size_t k = 0; k + 1 < count; ++k) {
    chords.col(static_cast<Eigen::Index>(k)) =
        h.col(static_cast<Eigen::Index>(k + 1)) - h.col(static_cast<Eigen::Index>(k));
  }
  const Eigen::Matrix3d scatter = chords * chords.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  const Eigen::Vector3d values = eig.eigenvalues();  // ascending
  if (!(values[1] > 4.0 * values[0])) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d axis = eig.eigenvectors().col(0);
  double turn = 0.0;
  std::vector<double> rates;
  for (std::size_t k = 0; k + 2 < count; ++k) {
    const Eigen::Vector3d a =
        chords.col(static_cast<Eigen::Index>(k)) - axis * axis.dot(chords.col(static_cast<Eigen::Index>(k)));
    const Eigen::Vector3d b =
        chords.col(static_cast<Eigen::Index>(k + 1)) - axis * axis.dot(chords.col(static_cast<Eigen::Index>(k + 1)));
    const double s = axis.dot(a.cross(b));
    turn += s;
    const double angle = std::atan2(std::abs(s), a.dot(b));
    rates.push_back(2.0 * angle / (times_s[k + 2] - times_s[k]));
  }
  const double rate = median_of(std::move(rates));
  // The field turns by −ω in the body frame: a positive turn about `axis` means ω along −axis.
  return (turn > 0.0 ? -rate : rate) * axis;
}

}  // namespace magrec
