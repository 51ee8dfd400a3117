// Right-hand side and hand-derived Jacobians of the seed's rotational equations (seed units; see
// rotational_equations.hpp for the equations and frames).
//
// Derivation notes (g_i and τ_i as in the header, D = 1 + λμ):
//   a1 = μ, a2 = (1−λ)/D, a3 = −(1−λ+λμ), b2 = λ/D, b3 = λ;
//   ∂a2/∂λ = −(1+μ)/D², ∂a3/∂λ = 1−μ, ∂b2/∂λ = 1/D², ∂b3/∂λ = 1;
//   ∂a1/∂μ = 1, ∂a2/∂μ = −λ(1−λ)/D², ∂a3/∂μ = −λ, ∂b2/∂μ = −λ²/D².
//   ∂ω'/∂ω = [[0, a1ω3, a1ω2], [a2ω3, 0, a2ω1], [a3ω2, a3ω1, 0]],
//   ∂ω'/∂x = −ν [[0, a1x3, a1x2], [a2x3, 0, a2x1], [a3x2, a3x1, 0]],
//   ∂ω'/∂h° = [[0, −p3, p2], [b2p3, 0, −b2p1], [−b3p2, b3p1, 0]],
//   ∂ω'/∂p = [[0, h3, −h2], [−b2h3, 0, b2h1], [b3h2, −b3h1, 0]],
//   ∂ω'/∂ε = e_k, ∂ω'/∂ε̇ = t e_k (the torque term is ε + ε̇ t alone in ω_k': no dependence on the
//   state or λ, μ, p).
// Attitude in tangent form, Q̃ = Q ∘ (1, η/2): C(Q̃)ᵀX = (I − [η×]) x, so ∂x/∂η = [x×], ∂h°/∂η = [h°×]
// and ∂ω'/∂η = (∂ω'/∂x)[x×] + (∂ω'/∂h°)[h°×]. From Q̃' = ½ Q̃∘(0, ω + δω) and Q' = ½ Q∘(0, ω),
// to first order (0, η') = (1, η/2)∘(0, ω + δω) − (0, ω)∘(1, η/2) = (0, δω + η × ω), i.e.
// η' = δω − ω × η.
// For unconstrained quaternion components: ∂(C(Q)ᵀv)/∂Q0 = 2Q0 v − 2 q × v,
// ∂(C(Q)ᵀv)/∂q = 2(q·v) I − 2 v qᵀ + 2 q vᵀ + 2 Q0 [v×].
#include "magrec/dynamics/rotational_equations.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

#include "magrec/core/error.hpp"
#include "magrec/dynamics/seed_units.hpp"

namespace magrec {

Eigen::Vector3d body_from_teme(const Quaternion4& q, const Eigen::Vector3d& v) {
  const double q0 = q[0];
  const Eigen::Vector3d qv = q.tail<3>();
  return (q0 * q0 - qv.squaredNorm()) * v + (2.0 * qv.dot(v)) * qv - (2.0 * q0) * qv.cross(v);
}

Eigen::Matrix<double, 3, 4> body_from_teme_jacobian(const Quaternion4& q, const Eigen::Vector3d& v) {
  const double q0 = q[0];
  const Eigen::Vector3d qv = q.tail<3>();
  Eigen::Matrix<double, 3, 4> j;
  j.col(0) = 2.0 * q0 * v - 2.0 * qv.cross(v);
  j.rightCols<3>() = (2.0 * qv.dot(v)) * Eigen::Matrix3d::Identity() - 2.0 * v * qv.transpose() +
                     2.0 * qv * v.transpose() + (2.0 * q0) * cross_matrix(v);
  return j;
}

RotationalEquations::RotationalEquations(double lambda, double mu, const Eigen::Vector3d& p_seed,
                                         bool gravity_gradient_torque, int torque_axis, double epsilon_seed,
                                         double epsilon_rate_seed)
    : lambda_(lambda),
      mu_(mu),
      p_(p_seed),
      gravity_(gravity_gradient_torque),
      torque_axis_(torque_axis),
      epsilon_(torque_axis == 0 ? 0.0 : epsilon_seed),
      epsilon_rate_(torque_axis == 0 ? 0.0 : epsilon_rate_seed) {
  if (torque_axis < 0 || torque_axis > 3)
    throw InputError(InputLocation{"", 0, "torque_axis"}, "must be 1, 2 or 3 (0: no constant torque)");
  if (!std::isfinite(epsilon_seed) || !std::isfinite(epsilon_rate_seed))
    throw NumericalError("RotationalEquations: non-finite epsilon or epsilon rate");
  const double d = 1.0 + lambda * mu, d2 = d * d;
  a1_ = mu;
  a2_ = (1.0 - lambda) / d;
  a3_ = -(1.0 - lambda + lambda * mu);
  b2_ = lambda / d;
  b3_ = lambda;
  da2_dl_ = -(1.0 + mu) / d2;
  da3_dl_ = 1.0 - mu;
  db2_dl_ = 1.0 / d2;
  da2_dm_ = -lambda * (1.0 - lambda) / d2;
  da3_dm_ = -lambda;
  db2_dm_ = -lambda * lambda / d2;
}

// Quantities shared by the right-hand side and the Jacobians at one point.
struct RotationalEquations::Point {
  Eigen::Vector3d w, x, h;  // ω, body position, body field
  Quaternion4 q;
  double nu;               // 3 μ_E / |X|⁵ (0 without gravity gradient)
  Eigen::Vector3d g, tau;  // g_i = ω_jω_k − ν x_j x_k, τ = magnetic cross terms
};

RotationalEquations::Point RotationalEquations::point(const RotationalVector& y, const Eigen::Vector3d& x_teme,
                                                      const Eigen::Vector3d& h_teme) const {
  Point pt;
  pt.w = y.head<3>();
  pt.q = y.tail<4>();
  pt.h = body_from_teme(pt.q, h_teme);
  if (gravity_) {
    pt.x = body_from_teme(pt.q, x_teme);
    const double r2 = x_teme.squaredNorm();
    pt.nu = 3.0 * seed_units::kEarthMu / (r2 * r2 * std::sqrt(r2));
  } else {
    pt.x.setZero();
    pt.nu = 0.0;
  }
  const Eigen::Vector3d& w = pt.w;
  const Eigen::Vector3d& x = pt.x;
  const Eigen::Vector3d& h = pt.h;
  const Eigen::Vector3d& p = p_;
  pt.g << w[1] * w[2] - pt.nu * x[1] * x[2], w[2] * w[0] - pt.nu * x[2] * x[0], w[0] * w[1] - pt.nu * x[0] * x[1];
  pt.tau << p[1] * h[2] - p[2] * h[1], p[2] * h[0] - p[0] * h[2], p[0] * h[1] - p[1] * h[0];
  return pt;
}

// f from the point quantities (shared, so that rhs() and the state column of
// rhs_with_sensitivities() are the same arithmetic).
RotationalVector RotationalEquations::rhs_at(const Point& pt, double tau_seed) const {
  const double a1 = a1_, a2 = a2_, a3 = a3_, b2 = b2_, b3 = b3_;
  RotationalVector f;
  const Eigen::Vector3d& w = pt.w;
  const Quaternion4& q = pt.q;
  f[0] = a1 * pt.g[0] + pt.tau[0];
  f[1] = a2 * pt.g[1] + b2 * pt.tau[1];
  f[2] = a3 * pt.g[2] + b3 * pt.tau[2];
  if (torque_axis_ != 0) f[torque_axis_ - 1] += epsilon_ + epsilon_rate_ * tau_seed;
  f[3] = -0.5 * (q[1] * w[0] + q[2] * w[1] + q[3] * w[2]);
  f[4] = 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]);
  f[5] = 0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2]);
  f[6] = 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]);
  return f;
}

RotationalVector RotationalEquations::rhs(const RotationalVector& y, const Eigen::Vector3d& x_teme_Mm,
                                          const Eigen::Vector3d& h_teme_nT, double tau_seed) const {
  return rhs_at(point(y, x_teme_Mm, h_teme_nT), tau_seed);
}

void RotationalEquations::jacobians(const RotationalVector& y, const Eigen::Vector3d& x_teme_Mm,
                                    const Eigen::Vector3d& h_teme_nT, Eigen::Matrix<double, 3, 6>& dwdot_dstate,
                                    Eigen::Matrix<double, 3, 5>& dwdot_dparams) const {
  jacobians_at(point(y, x_teme_Mm, h_teme_nT), dwdot_dstate, dwdot_dparams);
}

void RotationalEquations::jacobians_at(const Point& pt, Eigen::Matrix<double, 3, 6>& dwdot_dstate,
                                       Eigen::Matrix<double, 3, 5>& dwdot_dparams) const {
  const Eigen::Vector3d& w = pt.w;
  const Eigen::Vector3d& x = pt.x;
  const Eigen::Vector3d& h = pt.h;
  const Eigen::Vector3d& p = p_;
  const double nu = pt.nu;

  // ∂ω'/∂ω
  dwdot_dstate.leftCols<3>() << 0, a1_ * w[2], a1_ * w[1], a2_ * w[2], 0, a2_ * w[0], a3_ * w[1], a3_ * w[0], 0;
  // ∂ω'/∂η = (∂ω'/∂h°)[h°×] + (∂ω'/∂x)[x×]
  Eigen::Matrix3d d_dh;
  d_dh << 0, -p[2], p[1], b2_ * p[2], 0, -b2_ * p[0], -b3_ * p[1], b3_ * p[0], 0;
  dwdot_dstate.rightCols<3>().noalias() = d_dh * cross_matrix(h);
  if (gravity_) {
    Eigen::Matrix3d d_dx;
    d_dx << 0, -a1_ * nu * x[2], -a1_ * nu * x[1], -a2_ * nu * x[2], 0, -a2_ * nu * x[0], -a3_ * nu * x[1],
        -a3_ * nu * x[0], 0;
    dwdot_dstate.rightCols<3>().noalias() += d_dx * cross_matrix(x);
  }

  // ∂ω'/∂(p1, p2, p3, λ, μ)
  dwdot_dparams.leftCols<3>() << 0, h[2], -h[1], -b2_ * h[2], 0, b2_ * h[0], b3_ * h[1], -b3_ * h[0], 0;
  dwdot_dparams(0, 3) = 0.0;
  dwdot_dparams(1, 3) = da2_dl_ * pt.g[1] + db2_dl_ * pt.tau[1];
  dwdot_dparams(2, 3) = da3_dl_ * pt.g[2] + pt.tau[2];
  dwdot_dparams(0, 4) = pt.g[0];
  dwdot_dparams(1, 4) = da2_dm_ * pt.g[1] + db2_dm_ * pt.tau[1];
  dwdot_dparams(2, 4) = da3_dm_ * pt.g[2];
}

template <int Cols>
void RotationalEquations::rhs_with_sensitivities(const RotationalVector& y,
                                                 Eigen::Map<const TangentSensitivityOf<Cols>> s,
                                                 const Eigen::Vector3d& x_teme_Mm, const Eigen::Vector3d& h_teme_nT,
                                                 double tau_seed, RotationalVector& dy_dt,
                                                 Eigen::Map<TangentSensitivityOf<Cols>> ds_dt) const {
  static_assert(Cols == kNumDynamicParameters || Cols == kNumTorqueFreeDynamicParameters);
  if (Cols != kNumDynamicParameters && torque_axis_ != 0)
    throw std::logic_error("RotationalEquations: the torque's sensitivity columns are needed with a torque axis");
  const Point pt = point(y, x_teme_Mm, h_teme_nT);
  Eigen::Matrix<double, 3, 6> j;
  Eigen::Matrix<double, 3, 5> jp;
  jacobians_at(pt, j, jp);
  dy_dt = rhs_at(pt, tau_seed);
  const double w0 = pt.w[0], w1 = pt.w[1], w2 = pt.w[2];
  // Column by column, in scalars: the same sums as the row expressions
  // ds_dt.row(i) = Σ_k j(i, k) s.row(k), which under the sanitizers cost ten times the arithmetic.
  for (int c = 0; c < Cols; ++c) {
    const double s0 = s(0, c), s1 = s(1, c), s2 = s(2, c), s3 = s(3, c), s4 = s(4, c), s5 = s(5, c);
    // δω' = J (δω, η)
    for (int i = 0; i < 3; ++i)
      ds_dt(i, c) = j(i, 0) * s0 + j(i, 1) * s1 + j(i, 2) * s2 + j(i, 3) * s3 + j(i, 4) * s4 + j(i, 5) * s5;
    // η' = δω − ω × η
    ds_dt(3, c) = s0 - (w1 * s5 - w2 * s4);
    ds_dt(4, c) = s1 - (w2 * s3 - w0 * s5);
    ds_dt(5, c) = s2 - (w0 * s4 - w1 * s3);
  }
  ds_dt.template block<3, 5>(0, 6) += jp;  // columns p1, p2, p3, λ, μ
  if constexpr (Cols == kNumDynamicParameters) {
    if (torque_axis_ != 0) {
      ds_dt(torque_axis_ - 1, kNumDynamicParameters - 2) += 1.0;       // ε: ∂ω_k'/∂ε = 1
      ds_dt(torque_axis_ - 1, kNumDynamicParameters - 1) += tau_seed;  // ε̇: ∂ω_k'/∂ε̇ = t
    }
  }
}

template void RotationalEquations::rhs_with_sensitivities<kNumDynamicParameters>(
    const RotationalVector&, Eigen::Map<const TangentSensitivityOf<kNumDynamicParameters>>, const Eigen::Vector3d&,
    const Eigen::Vector3d&, double, RotationalVector&, Eigen::Map<TangentSensitivityOf<kNumDynamicParameters>>) const;
template void RotationalEquations::rhs_with_sensitivities<kNumTorqueFreeDynamicParameters>(
    const RotationalVector&, Eigen::Map<const TangentSensitivityOf<kNumTorqueFreeDynamicParameters>>,
    const Eigen::Vector3d&, const Eigen::Vector3d&, double, RotationalVector&,
    Eigen::Map<TangentSensitivityOf<kNumTorqueFreeDynamicParameters>>) const;

TangentSensitivity RotationalEquations::initial_sensitivities() {
  TangentSensitivity s = TangentSensitivity::Zero();
  s.block<3, 3>(3, 0).setIdentity();  // θ: η = e_k
  s.block<3, 3>(0, 3).setIdentity();  // ω(t1)
  return s;
}

Eigen::Matrix<double, 4, kNumDynamicParameters> RotationalEquations::quaternion_sensitivities(
    const Quaternion4& q, const TangentSensitivity& s) {
  Eigen::Matrix<double, 4, kNumDynamicParameters> dq;
  for (int c = 0; c < kNumDynamicParameters; ++c) {
    const Quaternion4 eta(0.0, s(3, c), s(4, c), s(5, c));
    dq.col(c) = 0.5 * quaternion_multiply(q, eta);
  }
  return dq;
}

}  // namespace magrec
