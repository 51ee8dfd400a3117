// Magnetometer calibration h = S A h° + Δ + Δ' t in the fit (linear_terms.hpp): the elimination
// against explicit weighted least squares with the design written out term by term here; the
// cost function's Kaufman Jacobian and the exact variable-projection Jacobian (Golub–Pereyra,
// written out here) against central differences of the projected residuals; recovery of a known
// symmetric S and drift within 3σ on the kinematic toy and on the dynamic example geometry
// (SGP4 + IGRF); the full mode's S A against the truth's; the profile of Φ in one S entry against
// its formal σ; and the default rule on data with and without a calibration.
// Units: nT (D), s since t1, rad, rad/s, S dimensionless, drift nT/s.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <optional>
#include <random>

#include "estimate/attitude_manifold.hpp"
#include "estimate/projected_residual_cost.hpp"
#include "example_session.hpp"
#include "magrec/core/error.hpp"
#include "magrec/dynamics/device_matrix.hpp"
#include "magrec/estimate/body_frame_convention.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/forward_model.hpp"
#include "magrec/estimate/kinematic_model.hpp"
#include "magrec/estimate/linear_terms.hpp"
#include "magrec/estimate/reconstruct.hpp"
#include "magrec/frames/rotations.hpp"
#include "toy_models.hpp"

namespace magrec {
namespace {

// A scale / soft-iron matrix like a CubeSat's: scale errors 5–14 %, off-diagonal 0.02–0.1.
Eigen::Matrix3d true_calibration() {
  Eigen::Matrix3d s;
  s << 1.08, 0.04, -0.10,  //
      0.04, 0.94, 0.02,    //
      -0.10, 0.02, 1.14;
  return s;
}

const Eigen::Vector3d kTrueDrift(0.8, -1.5, 0.4);  // nT/s
const Eigen::Vector3d kTrueBias(1e5, -6e4, 3e4);   // nT

// The model h = S g + Δ + Δ' t at term values c, written for each mode from its definition
// (symmetric: S = [[c0 c1 c2] [c1 c3 c4] [c2 c4 c5]]); `with_offsets` false drops Δ, Δ'.
Eigen::Matrix3Xd model_of(Calibration mode, bool drift, const Eigen::VectorXd& c, const Eigen::Matrix3Xd& g,
                          const std::vector<double>& t, bool with_offsets = true) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  int k = 0;
  switch (mode) {
    case Calibration::kNone:
      break;
    case Calibration::kScale:
      s.diagonal() = c.head<3>();
      k = 3;
      break;
    case Calibration::kSymmetric:
      s << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
      k = 6;
      break;
    case Calibration::kFull:
      s << c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8];
      k = 9;
      break;
  }
  Eigen::Matrix3Xd out = s * g;
  if (!with_offsets) return out;
  for (Eigen::Index n = 0; n < g.cols(); ++n) {
    out.col(n) += c.segment<3>(k);
    if (drift) out.col(n) += c.segment<3>(k + 3) * t[static_cast<std::size_t>(n)];
  }
  return out;
}

int num_terms(Calibration mode, bool drift) { return num_calibration_terms(mode) + 3 + (drift ? 3 : 0); }

// Design matrix 3N x L (rows 3n+i) of model_of: column k = model at the k-th unit vector.
Eigen::MatrixXd design(Calibration mode, bool drift, const Eigen::Matrix3Xd& g, const std::vector<double>& t,
                       bool with_offsets = true) {
  const int l = num_terms(mode, drift);
  Eigen::MatrixXd x(3 * g.cols(), l);
  for (int k = 0; k < l; ++k) {
    const Eigen::Matrix3Xd col = model_of(mode, drift, Eigen::VectorXd::Unit(l, k), g, t, with_offsets);
    x.col(k) = Eigen::Map<const Eigen::VectorXd>(col.data(), col.size());
  }
  return x;
}

std::vector<double> calibration_sample_times(int n, double step_s) {
  std::vector<double> t(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) t[static_cast<std::size_t>(k)] = step_s * k;
  return t;
}

Eigen::Matrix3Xd calibrated(const Eigen::Matrix3Xd& g, const std::vector<double>& t, const Eigen::Matrix3d& s,
                            const Eigen::Vector3d& bias, const Eigen::Vector3d& drift, double sigma_nT,
                            std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma_nT);
  Eigen::Matrix3Xd h = s * g;
  for (Eigen::Index n = 0; n < g.cols(); ++n) {
    h.col(n) += bias + drift * t[static_cast<std::size_t>(n)];
    for (int i = 0; i < 3; ++i) h(i, n) += normal(rng);
  }
  return h;
}

TEST(LinearTerms, EliminationEqualsExplicitWeightedLeastSquares) {
  const int n = 60;
  const std::vector<double> t = calibration_sample_times(n, 20.0);
  const Eigen::Matrix3Xd g = test::toy_field_samples(t);
  Eigen::VectorXd w(n);
  for (int k = 0; k < n; ++k) w[k] = 0.3 + 0.7 * std::abs(std::sin(0.37 * k));
  const Eigen::Matrix3Xd h = calibrated(g, t, true_calibration(), kTrueBias, kTrueDrift, 50.0, 5);
  for (Calibration mode : {Calibration::kNone, Calibration::kScale, Calibration::kSymmetric, Calibration::kFull}) {
    for (bool drift : {false, true}) {
      SCOPED_TRACE(std::string(calibration_name(mode)) + (drift ? " + drift" : ""));
      const Eigen::MatrixXd x = design(mode, drift, g, t);
      // Without S terms the model is g + Δ (+ Δ' t): the data side is h − g.
      const Eigen::Matrix3Xd y = mode == Calibration::kNone ? Eigen::Matrix3Xd(h - g) : h;
      const Eigen::VectorXd flat_h = Eigen::Map<const Eigen::VectorXd>(y.data(), y.size());
      Eigen::VectorXd w3(3 * n);
      for (int k = 0; k < n; ++k) w3.segment<3>(3 * k).setConstant(w[k]);
      const Eigen::MatrixXd normal = x.transpose() * w3.asDiagonal() * x;
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
      const Eigen::VectorXd c = ldlt.solve(x.transpose() * w3.asDiagonal() * flat_h);
      const Eigen::MatrixXd inverse = ldlt.solve(Eigen::MatrixXd::Identity(x.cols(), x.cols()));

      const LinearTerms terms(LinearTermsSpec{mode, drift, {}, {}}, t, w, g);
      ASSERT_EQ(terms.size(), x.cols());
      Eigen::Matrix3Xd e = h - g;
      const Eigen::VectorXd values = terms.eliminate(e);
      const Eigen::Matrix3Xd expected_residual = y - model_of(mode, drift, c, g, t);
      const Eigen::Matrix3d s_expected =
          mode == Calibration::kNone
              ? Eigen::Matrix3d(Eigen::Matrix3d::Identity())
              : Eigen::Matrix3d(model_of(mode, false, c, Eigen::Matrix3d::Identity(), {0.0, 0.0, 0.0}, false));
      const Eigen::Matrix3d s = terms.calibration_matrix(values);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          EXPECT_NEAR(s(i, j), s_expected(i, j), 1e-7) << i << j;  // the normal equations square the condition
      const int k0 = num_calibration_terms(mode);
      for (int k = k0; k < x.cols(); ++k) EXPECT_NEAR(values[k], c[k], 1e-7 * (1.0 + std::abs(c[k]))) << k;
      for (int k = 0; k < n; ++k)
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(e(i, k), expected_residual(i, k), 1e-6) << k << " " << i;
      const Eigen::MatrixXd inv = terms.inverse_normal_matrix();
      for (int a = 0; a < x.cols(); ++a)
        for (int b = 0; b < x.cols(); ++b)
          EXPECT_NEAR(inv(a, b), inverse(a, b), 1e-7 * std::sqrt(inverse(a, a) * inverse(b, b))) << a << " " << b;
    }
  }
  // A held term: its column moves to the data side.
  LinearTermsSpec spec{Calibration::kSymmetric, true, {{"S12", 0.05}}, {}};
  const LinearTerms held(spec, t, w, g);
  EXPECT_EQ(held.num_free(), 11);
  Eigen::Matrix3Xd e = h - g;
  const Eigen::VectorXd values = held.eliminate(e);
  EXPECT_EQ(values[1], 0.05);
  Eigen::MatrixXd x = design(Calibration::kSymmetric, true, g, t);
  Eigen::VectorXd target = Eigen::Map<const Eigen::VectorXd>(h.data(), h.size()) - 0.05 * x.col(1);
  Eigen::MatrixXd x_free(x.rows(), 11);
  x_free << x.col(0), x.rightCols(10);
  Eigen::VectorXd w3(3 * n);
  for (int k = 0; k < n; ++k) w3.segment<3>(3 * k).setConstant(w[k]);
  const Eigen::MatrixXd normal_free = x_free.transpose() * w3.asDiagonal() * x_free;
  const Eigen::VectorXd c = normal_free.ldlt().solve(x_free.transpose() * w3.asDiagonal() * target);
  // Free terms: S11 S13 S22 S23 S33 bias1..3 drift1..3 (values: S11 S12 S13 S22 ... drift3).
  EXPECT_NEAR(values[0], c[0], 1e-9);
  EXPECT_NEAR(values[2], c[1], 1e-9);
  EXPECT_NEAR(values[3], c[2], 1e-9);
  EXPECT_NEAR(values[6], c[5], 1e-6);
  EXPECT_NEAR(values[9], c[8], 1e-7);
  EXPECT_THROW(LinearTerms(LinearTermsSpec{Calibration::kScale, false, {{"S12", 0.0}}, {}}, t, w, g), InputError);
  EXPECT_THROW(parse_calibration("diagonal", "--calibration"), InputError);
  EXPECT_EQ(parse_calibration("full", "--calibration"), Calibration::kFull);
}

RotationalState kinematic_state() {
  RotationalState s;
  s.omega_body_rad_s = Eigen::Vector3d(0.02, -0.035, 0.05);
  s.q_body_to_teme = Eigen::Vector4d(0.5, -0.3, 0.7, 0.2).normalized();
  return s;
}

ModelParameters kinematic_params() {
  ModelParameters p;
  p.gamma_rad = 0.024;
  p.alpha_rad = 0.16;
  p.beta_rad = -0.191;
  return p;
}

KinematicModel calibration_kinematic_model(int n, double step_s) {
  const auto times = calibration_sample_times(n, step_s);
  return KinematicModel(UtcInstant::parse("2013-05-16T20:25:29Z"), times, test::toy_field_samples(times));
}

// 40 samples of the kinematic model with a symmetric S, a drift and 100-nT noise, weighted
// 0.5 → 1: the case of the cost's Jacobian and reduced-rows checks.
struct CalibratedKinematicCase {
  static constexpr int n = 40;
  KinematicModel model = calibration_kinematic_model(n, 9.0);
  RotationalState s = kinematic_state();
  ModelParameters p = kinematic_params();
  Eigen::Matrix3Xd h;
  Eigen::VectorXd weights = Eigen::VectorXd::LinSpaced(n, 0.5, 1.0);
  LinearTermsSpec spec{Calibration::kSymmetric, true, {}, {}};
  CalibratedKinematicCase() {
    Eigen::Matrix3Xd g_true;
    model.predict(s, p, g_true, nullptr);
    h = calibrated(g_true, model.times_s(), true_calibration(), kTrueBias, kTrueDrift, 100.0, 3);
  }
};

// The cost's Jacobian with a symmetric S and a drift eliminated (weighted): Kaufman's form is the
// part of the true Jacobian outside the span of the linear terms; the true one adds
// −X̃ (X̃ᵀX̃)⁻¹ D̃ₖᵀ r̃ (Golub–Pereyra, D̃ₖ the design built from ∂ĝ/∂xₖ), checked by central
// differences of the residuals.
TEST(ProjectedResidualCost, CalibratedJacobianMatchesFiniteDifferences) {
  constexpr int n = CalibratedKinematicCase::n;
  const CalibratedKinematicCase kc;
  const auto& [model, s, p, h, weights, spec] = kc;
  detail::EvaluationCache cache;
  const detail::ProjectedResidualCost cost(model, h, weights, cache, true, spec);
  Eigen::Vector4d q =
      quaternion_multiply(s.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.05, 0, -0.03)));
  auto x = pack_parameters(s, p);
  x[kOmega2] += 0.002;
  x[kAlpha] += 0.01;
  std::vector<double> scalars(x.data() + 3, x.data() + kNumFitParameters);
  const int rows = 3 * n;
  auto evaluate = [&](const Eigen::Vector4d& qq, const std::vector<double>& sc, std::vector<std::vector<double>>* jac) {
    std::vector<const double*> blocks = {qq.data()};
    for (const double& v : sc) blocks.push_back(&v);
    std::vector<double> r(static_cast<std::size_t>(rows));
    std::vector<double*> jp;
    if (jac) {
      jac->assign(kNumFitParameters - 2, {});
      (*jac)[0].resize(static_cast<std::size_t>(4 * rows));
      for (int b = 1; b < kNumFitParameters - 2; ++b)
        (*jac)[static_cast<std::size_t>(b)].resize(static_cast<std::size_t>(rows));
      for (auto& v : *jac) jp.push_back(v.data());
    }
    EXPECT_TRUE(cost.Evaluate(blocks.data(), r.data(), jac ? jp.data() : nullptr));
    return Eigen::VectorXd(Eigen::Map<Eigen::VectorXd>(r.data(), rows));
  };
  std::vector<std::vector<double>> jac;
  const Eigen::VectorXd r0 = evaluate(q, scalars, &jac);
  detail::BodyRotationManifold manifold;
  Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jac;
  manifold.PlusJacobian(q.data(), plus_jac.data());
  const Eigen::MatrixXd ambient =
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>>(jac[0].data(), rows, 4);
  const Eigen::MatrixXd tangent = ambient * plus_jac;
  Eigen::MatrixXd kaufman(rows, kNumFitParameters);
  kaufman.leftCols<3>() = tangent;
  for (int c = 3; c < kNumFitParameters; ++c)
    kaufman.col(c) = Eigen::Map<Eigen::VectorXd>(jac[static_cast<std::size_t>(c - 2)].data(), rows);

  // The exact Jacobian from the written-out design, at this point.
  RotationalState st = s;
  st.q_body_to_teme = q;
  ModelParameters pp;
  unpack_parameters(x, st, pp);
  Eigen::Matrix3Xd g;
  Eigen::MatrixXd dg;
  model.predict(st, pp, g, &dg);
  const auto& t = model.times_s();
  Eigen::VectorXd sqrt_w3(rows);
  for (int k = 0; k < n; ++k) sqrt_w3.segment<3>(3 * k).setConstant(std::sqrt(weights[k]));
  const Eigen::MatrixXd xw = sqrt_w3.asDiagonal() * design(spec.calibration, true, g, t);
  const Eigen::MatrixXd normal_inv = (xw.transpose() * xw).inverse();
  const Eigen::MatrixXd projector = Eigen::MatrixXd::Identity(rows, rows) - xw * normal_inv * xw.transpose();
  Eigen::MatrixXd exact(rows, kNumFitParameters);
  for (int c = 0; c < kNumFitParameters; ++c) {
    const Eigen::Matrix3Xd dgc = Eigen::Map<const Eigen::Matrix3Xd>(dg.col(c).data(), 3, n);
    const Eigen::MatrixXd dw = sqrt_w3.asDiagonal() * design(spec.calibration, true, dgc, t, false);
    // ∂(W^½ (h − ĝ − X c))/∂x at fixed c is −W^½ S ∂ĝ; with c moving, the Golub–Pereyra terms.
    const Eigen::VectorXd yw =
        sqrt_w3.asDiagonal() * Eigen::Map<const Eigen::VectorXd>(Eigen::Matrix3Xd(h - g).data(), rows);
    const Eigen::VectorXd coef = normal_inv * xw.transpose() * yw;
    const Eigen::VectorXd direct = sqrt_w3.asDiagonal() * Eigen::Map<const Eigen::VectorXd>(dg.col(c).data(), rows);
    exact.col(c) = -projector * (direct + dw * coef) - xw * normal_inv * dw.transpose() * r0;
  }
  double worst_exact = 0.0, worst_projected = 0.0, dropped = 0.0;
  for (int c = 0; c < kNumFitParameters; ++c) {
    Eigen::VectorXd plus, minus;
    double step;
    if (c < 3) {
      step = 1e-6;
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d[c] = step;
      Eigen::Vector4d qp, qm;
      manifold.Plus(q.data(), d.data(), qp.data());
      const Eigen::Vector3d md = -d;
      manifold.Plus(q.data(), md.data(), qm.data());
      plus = evaluate(qp, scalars, nullptr);
      minus = evaluate(qm, scalars, nullptr);
    } else {
      step = c < 6 ? 1e-8 : 1e-6;
      auto sp = scalars, sm = scalars;
      sp[static_cast<std::size_t>(c - 3)] += step;
      sm[static_cast<std::size_t>(c - 3)] -= step;
      plus = evaluate(q, sp, nullptr);
      minus = evaluate(q, sm, nullptr);
    }
    const Eigen::VectorXd fd = (plus - minus) / (2.0 * step);
    const double scale = std::max(1.0, fd.cwiseAbs().maxCoeff());
    worst_exact = std::max(worst_exact, (exact.col(c) - fd).cwiseAbs().maxCoeff() / scale);
    // Kaufman's Jacobian is the true one projected onto the complement of the linear terms.
    worst_projected = std::max(worst_projected, (kaufman.col(c) - projector * fd).cwiseAbs().maxCoeff() / scale);
    dropped = std::max(dropped, (kaufman.col(c) - fd).cwiseAbs().maxCoeff() / scale);
  }
  EXPECT_LT(worst_exact, 2e-6);
  EXPECT_LT(worst_projected, 2e-6);
  EXPECT_GT(dropped, 1e-5);  // the dropped term is there (the residuals are not zero) ...
  // ... and does not change the gradient: Jᵀr is the same with either Jacobian.
  const Eigen::VectorXd grad_kaufman = kaufman.transpose() * r0, grad_exact = exact.transpose() * r0;
  for (int c = 0; c < kNumFitParameters; ++c)
    EXPECT_NEAR(grad_kaufman[c], grad_exact[c], 1e-6 * grad_exact.cwiseAbs().maxCoeff()) << c;
}

// Everything free on the kinematic toy but p, λ, μ (zero columns there) and the device angles
// (degenerate with the attitude without dynamics).
FitOptions kinematic_options(Calibration mode, bool drift) {
  FitOptions options;
  options.fixed = FixedParameters::parse("p,inertia,device");
  options.calibration = mode;
  options.bias_drift = drift;
  return options;
}

InitialGuess perturbed_kinematic_start() {
  InitialGuess start{kinematic_state(), kinematic_params()};
  start.state.q_body_to_teme = quaternion_multiply(start.state.q_body_to_teme,
                                                   quaternion_from_rotation_vector(Eigen::Vector3d(0.05, -0.03, 0.04)));
  start.state.omega_body_rad_s *= 1.001;
  return start;
}

// reduce_rows (projected_residual_cost.hpp): for a random tall matrix and residual, the 7 rows
// [Q₁ᵀr; ρ], [R; 0] give ‖r − Pδ‖² for any δ, and the same PᵀP and Pᵀr, entry by entry.
TEST(ReduceRows, SameSumOfSquaresNormalMatrixAndGradient) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto random = [&](Eigen::Index rows, Eigen::Index cols) {
    Eigen::MatrixXd a(rows, cols);
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(rng);
    return a;
  };
  const Eigen::MatrixXd p = random(90, 6) * Eigen::Vector<double, 6>(1, 10, 1e-3, 1e4, 1, 0.1).asDiagonal();
  const Eigen::VectorXd r = random(90, 1);
  Eigen::MatrixXd work = p;
  Eigen::VectorXd r_reduced;
  const Eigen::MatrixXd p_reduced = detail::reduce_rows(work, &r, &r_reduced);
  ASSERT_EQ(p_reduced.rows(), 7);
  ASSERT_EQ(p_reduced.cols(), 6);
  ASSERT_EQ(r_reduced.size(), 7);
  EXPECT_TRUE(p_reduced.row(6).isZero(0.0));
  const Eigen::MatrixXd normal_full = p.transpose() * p, normal_reduced = p_reduced.transpose() * p_reduced;
  const Eigen::VectorXd gradient_full = p.transpose() * r, gradient_reduced = p_reduced.transpose() * r_reduced;
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(gradient_reduced[i], gradient_full[i], 1e-12 * p.col(i).norm() * r.norm()) << i;
    for (int j = 0; j < 6; ++j)
      EXPECT_NEAR(normal_reduced(i, j), normal_full(i, j), 1e-12 * p.col(i).norm() * p.col(j).norm()) << i << j;
  }
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd delta = random(6, 1).cwiseQuotient(p.colwise().norm().transpose());
    const double full = (r - p * delta).squaredNorm(), reduced = (r_reduced - p_reduced * delta).squaredNorm();
    EXPECT_NEAR(reduced, full, 1e-12 * full) << trial;
  }
  Eigen::MatrixXd square = random(6, 6);
  EXPECT_THROW(detail::reduce_rows(square), NumericalError);
}

// The residuals and the Jacobian of `cost` over all its blocks, [ambient quaternion (4) | ω1..β
// (12)], at (q, scalars).
Eigen::VectorXd evaluate_all_blocks(const detail::ProjectedResidualCost& cost, const Eigen::Vector4d& q,
                                    const std::vector<double>& scalars, Eigen::MatrixXd& jacobian) {
  const int rows = cost.num_residuals();
  std::vector<const double*> blocks = {q.data()};
  for (const double& v : scalars) blocks.push_back(&v);
  Eigen::VectorXd r(rows);
  Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> ambient(rows, 4);
  std::vector<Eigen::VectorXd> columns(scalars.size(), Eigen::VectorXd(rows));
  std::vector<double*> jp{ambient.data()};
  for (auto& c : columns) jp.push_back(c.data());
  EXPECT_TRUE(cost.Evaluate(blocks.data(), r.data(), jp.data()));
  jacobian.resize(rows, 4 + static_cast<Eigen::Index>(columns.size()));
  jacobian.leftCols<4>() = ambient;
  for (std::size_t b = 0; b < columns.size(); ++b) jacobian.col(4 + static_cast<Eigen::Index>(b)) = columns[b];
  return r;
}

// Two least-squares problems (r, J) give Levenberg–Marquardt the same steps: equal ‖r‖², Jᵀr
// and JᵀJ, entry by entry, relative to the columns' scale.
void expect_same_least_squares(const Eigen::VectorXd& r_a, const Eigen::MatrixXd& j_a, const Eigen::VectorXd& r_b,
                               const Eigen::MatrixXd& j_b, double tolerance) {
  ASSERT_EQ(j_a.cols(), j_b.cols());
  EXPECT_NEAR(r_b.squaredNorm(), r_a.squaredNorm(), tolerance * r_a.squaredNorm());
  const Eigen::VectorXd g_a = j_a.transpose() * r_a, g_b = j_b.transpose() * r_b;
  const Eigen::MatrixXd n_a = j_a.transpose() * j_a, n_b = j_b.transpose() * j_b;
  for (Eigen::Index i = 0; i < j_a.cols(); ++i) {
    const double ci = j_a.col(i).norm();
    EXPECT_NEAR(g_b[i], g_a[i], tolerance * ci * r_a.norm()) << i;
    for (Eigen::Index k = 0; k < j_a.cols(); ++k)
      EXPECT_NEAR(n_b(i, k), n_a(i, k), tolerance * ci * j_a.col(k).norm()) << i << ", " << k;
  }
}

// The cost with reduced rows (fit()'s) against the same cost on all 3N rows, symmetric S and a
// drift eliminated, with weights, λ in k3: equal cost, gradient and normal matrix over every
// block (the quaternion's ambient columns included), so Levenberg–Marquardt takes the same steps.
TEST(ProjectedResidualCost, ReducedRowsGiveTheFullRowsCostGradientAndNormalMatrix) {
  constexpr int n = CalibratedKinematicCase::n;
  const CalibratedKinematicCase kc;
  const auto& [model, s, p, h, weights, spec] = kc;
  detail::EvaluationCache full_cache, reduced_cache;
  const detail::ProjectedResidualCost full(model, h, weights, full_cache, true, spec, true);
  const detail::ProjectedResidualCost reduced(model, h, weights, reduced_cache, true, spec, true, 0, Calibration::kNone,
                                              true);
  ASSERT_EQ(full.num_residuals(), 3 * n);
  ASSERT_EQ(reduced.num_residuals(), kNumFitParameters + 1);
  const Eigen::Vector4d q =
      quaternion_multiply(s.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.05, 0, -0.03)));
  auto x = pack_parameters(s, p);
  x[kOmega2] += 0.002;
  x[kAlpha] += 0.01;
  std::vector<double> scalars(x.data() + 3, x.data() + kNumFitParameters);
  scalars[kLambda - 3] = detail::k3_from_lambda(x[kLambda], x[kMu]);
  Eigen::MatrixXd j_full, j_reduced;
  const Eigen::VectorXd r_full = evaluate_all_blocks(full, q, scalars, j_full);
  const Eigen::VectorXd r_reduced = evaluate_all_blocks(reduced, q, scalars, j_reduced);
  expect_same_least_squares(r_full, j_full, r_reduced, j_reduced, 1e-10);
  // A second call at the same point (Ceres' after accepting a step) comes from the cache, equal.
  Eigen::MatrixXd j_again;
  const Eigen::VectorXd r_again = evaluate_all_blocks(reduced, q, scalars, j_again);
  for (Eigen::Index i = 0; i < r_again.size(); ++i) EXPECT_EQ(r_again[i], r_reduced[i]) << i;
  EXPECT_TRUE(j_again.isApprox(j_reduced, 0.0));
}

// The bias-only reduced rows streamed block by block (sessions longer than kStreamBlockSamples;
// here blocks of 50 samples and a shorter last one, on the dynamic example) against the same rows
// from the materialised Jacobian and against all 3N rows, with weights: the same least squares,
// and the same B (the bias's change per unit x) in the cache for the statistics.
TEST(ProjectedResidualCost, StreamedReducedRowsEqualTheMaterialisedOnes) {
  test::ExampleSpec spec;
  spec.span_min = 60.0;
  const test::ExampleSession session = test::make_example_session(spec);
  const MeasurementForwardModel model(*session.model);
  const Eigen::Index n = session.h_nT.cols();
  ASSERT_GT(n, 100);
  ASSERT_NE(n % 50, 0);
  const Eigen::VectorXd weights = Eigen::VectorXd::LinSpaced(n, 0.3, 1.0);
  detail::EvaluationCache full_cache, materialised_cache, streamed_cache;
  const detail::ProjectedResidualCost full(model, session.h_nT, weights, full_cache, true, {}, true);
  detail::ProjectedResidualCost materialised(model, session.h_nT, weights, materialised_cache, true, {}, true, 0,
                                             Calibration::kNone, true);
  detail::ProjectedResidualCost streamed(model, session.h_nT, weights, streamed_cache, true, {}, true, 0,
                                         Calibration::kNone, true);
  materialised.set_stream_block_samples(static_cast<std::size_t>(n));  // not more than n: materialised
  streamed.set_stream_block_samples(50);
  RotationalState s = session.truth.state;
  ModelParameters p = session.truth.parameters;
  s.q_body_to_teme =
      quaternion_multiply(s.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.02, 0.005)));
  s.omega_body_rad_s += Eigen::Vector3d(1e-4, -2e-4, 5e-5);
  p.lambda *= 1.01;
  const auto x = pack_parameters(s, p);
  std::vector<double> scalars(x.data() + 3, x.data() + kNumFitParameters);
  scalars[kLambda - 3] = detail::k3_from_lambda(x[kLambda], x[kMu]);
  Eigen::MatrixXd j_full, j_materialised, j_streamed;
  const Eigen::VectorXd r_full = evaluate_all_blocks(full, s.q_body_to_teme, scalars, j_full);
  const Eigen::VectorXd r_materialised = evaluate_all_blocks(materialised, s.q_body_to_teme, scalars, j_materialised);
  const Eigen::VectorXd r_streamed = evaluate_all_blocks(streamed, s.q_body_to_teme, scalars, j_streamed);
  expect_same_least_squares(r_full, j_full, r_streamed, j_streamed, 1e-9);
  expect_same_least_squares(r_materialised, j_materialised, r_streamed, j_streamed, 1e-9);
  const detail::CachedEvaluation* streamed_entry = streamed_cache.newest();
  const detail::CachedEvaluation* materialised_entry = materialised_cache.newest();
  ASSERT_TRUE(streamed_entry && materialised_entry);
  ASSERT_TRUE(streamed_entry->reduced && materialised_entry->reduced);
  const Eigen::MatrixXd& b_streamed = streamed_entry->b_all;
  const Eigen::MatrixXd& b_materialised = materialised_entry->b_all;
  ASSERT_EQ(b_streamed.rows(), 3);
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < kNumFitParameters; ++c)
      EXPECT_NEAR(b_streamed(i, c), b_materialised(i, c), 1e-10 * b_materialised.col(c).norm() + 1e-300)
          << i << ", " << c;
  for (Eigen::Index k = 0; k < n; ++k)
    for (int i = 0; i < 3; ++i) EXPECT_EQ(streamed_entry->h(i, k), materialised_entry->h(i, k));
}

TEST(CalibrationFit, KinematicRecoversSymmetricScaleAndDriftWithin3Sigma) {
  const KinematicModel model = calibration_kinematic_model(400, 3.0);
  Eigen::Matrix3Xd g;
  model.predict(kinematic_state(), kinematic_params(), g, nullptr);
  const Eigen::Matrix3Xd h = calibrated(g, model.times_s(), true_calibration(), kTrueBias, kTrueDrift, 300.0, 42);
  const FitResult r = fit(model, h, perturbed_kinematic_start(), kinematic_options(Calibration::kSymmetric, true));
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_NEAR(r.sigma_nT, 300.0, 300.0 * 0.06);
  EXPECT_EQ(r.degrees_of_freedom, 3.0 * 400 - 6 - 12);
  const Eigen::Matrix3d s_true = true_calibration();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_LT(std::abs(r.calibration.matrix(i, j) - s_true(i, j)), 3.0 * r.calibration.matrix_sigma(i, j))
          << "S" << i + 1 << j + 1 << " sigma " << r.calibration.matrix_sigma(i, j);
      EXPECT_EQ(r.calibration.matrix(i, j), r.calibration.matrix(j, i));
    }
    EXPECT_LT(std::abs(r.calibration.drift_nT_s[i] - kTrueDrift[i]), 3.0 * r.calibration.drift_sigma_nT_s[i]) << i;
    EXPECT_LT(std::abs(r.bias_nT[i] - kTrueBias[i]), 3.0 * r.bias_sigma_nT[i]) << i;
  }
  ASSERT_EQ(r.calibration.terms.size(), 12u);
  EXPECT_EQ(r.calibration.terms[1], "S12");
  EXPECT_EQ(r.calibration.terms[11], "drift3");
  EXPECT_EQ(r.calibration.correlation_with_parameters.rows(), 12);
  EXPECT_EQ(r.calibration.correlation_with_parameters.cols(), r.num_free);
  // The model written to the report: S ĝ + Δ' t, so that ĥ + Δ + residual is the data.
  for (Eigen::Index k = 0; k < h.cols(); k += 37)
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.h_model_nT(i, k) + r.bias_nT[i] + r.residual_nT(i, k), h(i, k), 1e-6);
}

TEST(CalibrationFit, DefaultRuleKeepsNoneWithoutAndChoosesSymmetricWithACalibration) {
  const KinematicModel model = calibration_kinematic_model(400, 3.0);
  Eigen::Matrix3Xd g;
  model.predict(kinematic_state(), kinematic_params(), g, nullptr);
  const FitOptions options = kinematic_options(Calibration::kNone, false);
  const Eigen::Matrix3Xd plain =
      calibrated(g, model.times_s(), Eigen::Matrix3d::Identity(), kTrueBias, Eigen::Vector3d::Zero(), 300.0, 7);
  const FitResult r0 = fit_choosing_calibration(model, plain, perturbed_kinematic_start(), options);
  EXPECT_EQ(r0.calibration.mode, Calibration::kNone);
  EXPECT_NE(r0.calibration.chosen_by.find("default rule: none"), std::string::npos) << r0.calibration.chosen_by;
  EXPECT_LT(r0.calibration.selection_statistic, r0.calibration.selection_threshold);
  EXPECT_NEAR(r0.calibration.selection_threshold, 6.0 * std::log(1200.0), 1e-9);
  // With a calibration, ~1 % of the field: far above the noise.
  const Eigen::Matrix3Xd cal =
      calibrated(g, model.times_s(), true_calibration(), kTrueBias, Eigen::Vector3d::Zero(), 300.0, 7);
  const FitResult r1 = fit_choosing_calibration(model, cal, perturbed_kinematic_start(), options);
  EXPECT_EQ(r1.calibration.mode, Calibration::kSymmetric) << r1.calibration.chosen_by;
  EXPECT_NE(r1.calibration.chosen_by.find("default rule: symmetric"), std::string::npos) << r1.calibration.chosen_by;
  EXPECT_NEAR(r1.sigma_nT, 300.0, 300.0 * 0.06);
}

// The dynamic model on the example geometry, 80 min: S and drift from a truth-perturbed start.
struct CalibratedExample {
  test::ExampleSession session;
  Eigen::Matrix3Xd h_nT;
  FitResult symmetric;
};

const CalibratedExample& calibrated_example() {
  static const CalibratedExample e = [] {
    test::ExampleSpec spec;
    spec.span_min = 80.0;
    spec.sigma_nT = 300.0;
    CalibratedExample out{test::make_example_session(spec), {}, {}};
    Eigen::Matrix3Xd g;
    out.session.model->predict(out.session.truth.state, out.session.truth.parameters, g);
    out.h_nT = calibrated(g, out.session.times_s, true_calibration(), kTrueBias, kTrueDrift, spec.sigma_nT, 99);
    InitialGuess start = out.session.truth;
    start.state.omega_body_rad_s *= 1.0 + 2e-5;
    start.parameters.lambda *= 1.002;
    start.parameters.mu *= 0.998;
    start.parameters.alpha_rad += 0.002;
    FitOptions options;
    options.calibration = Calibration::kSymmetric;
    options.bias_drift = true;
    out.symmetric = fit(*out.session.model, out.h_nT, start, options);
    return out;
  }();
  return e;
}

TEST(CalibrationFit, DynamicRecoversSymmetricScaleAndDriftWithin3Sigma) {
  const CalibratedExample& e = calibrated_example();
  const FitResult& r = e.symmetric;
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_NEAR(r.sigma_nT, 300.0, 300.0 * 0.08);
  const Eigen::Matrix3d s_true = true_calibration();
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j)
      EXPECT_LT(std::abs(r.calibration.matrix(i, j) - s_true(i, j)), 3.0 * r.calibration.matrix_sigma(i, j))
          << "S" << i + 1 << j + 1 << " sigma " << r.calibration.matrix_sigma(i, j);
    EXPECT_LT(std::abs(r.calibration.drift_nT_s[i] - kTrueDrift[i]), 3.0 * r.calibration.drift_sigma_nT_s[i]) << i;
  }
  const auto x = pack_parameters(e.session.truth.state, e.session.truth.parameters);
  for (int j : r.free_indices) {
    if (j < kOmega1) continue;
    const auto k = static_cast<std::size_t>(j);
    EXPECT_LT(std::abs(r.value[k] - x[j]), 4.0 * r.sigma[k]) << fit_parameter_names()[k];
  }
}

// A start whose device matrix is turned by 180° about an eigenvector v of the true S: the symmetric
// fit from there fits the data exactly as well with S' = S R (R = 2vvᵀ − I commutes with S), whose
// two negative eigenvalues implausible_calibration() refuses. The default rule must see through
// it: |S'| = S with A turned back is the same fit, and S, A and σ are the truth's.
TEST(CalibrationFit, DefaultRuleTurnsBackADeviceMatrixTurnedBy180Degrees) {
  const CalibratedExample& e = calibrated_example();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(true_calibration());
  const Eigen::Vector3d v = eigen.eigenvectors().col(0);
  const Eigen::Matrix3d turn = 2.0 * v * v.transpose() - Eigen::Matrix3d::Identity();
  ASSERT_NEAR(turn.determinant(), 1.0, 1e-12);
  const ModelParameters& truth = e.session.truth.parameters;
  InitialGuess start = e.session.truth;
  const Eigen::Vector3d turned =
      device_angles_from_matrix(turn * device_matrix(truth.gamma_rad, truth.alpha_rad, truth.beta_rad));
  start.parameters.gamma_rad = turned[0];
  start.parameters.alpha_rad = turned[1];
  start.parameters.beta_rad = turned[2];
  FitOptions options;
  options.bias_drift = true;
  const FitResult r = fit_choosing_calibration(*e.session.model, e.h_nT, start, options);
  ASSERT_EQ(r.calibration.mode, Calibration::kSymmetric) << r.calibration.chosen_by;
  EXPECT_EQ(implausible_calibration(r.calibration.matrix), "");
  EXPECT_NEAR(r.sigma_nT, 300.0, 300.0 * 0.08);
  const Eigen::Matrix3d s_true = true_calibration();
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j)
      EXPECT_LT(std::abs(r.calibration.matrix(i, j) - s_true(i, j)), 3.0 * r.calibration.matrix_sigma(i, j))
          << "S" << i + 1 << j + 1;
  const Eigen::Matrix3d a_fit = device_matrix(r.parameters.gamma_rad, r.parameters.alpha_rad, r.parameters.beta_rad);
  const Eigen::Matrix3d a_true = device_matrix(truth.gamma_rad, truth.alpha_rad, truth.beta_rad);
  EXPECT_LT((a_fit - a_true).cwiseAbs().maxCoeff(), 0.01) << a_fit;
}

// turned_device_start() on its own: a result whose S' = S R (R a 180° turn about an eigenvector
// of S, so S' has two negative eigenvalues) and A' = Rᵀ A describes the same S' A' = S A; the start
// it gives must have A back (|S'| = S), and there is none for a plausible S or for held angles.
TEST(CalibrationFit, TurnedDeviceStartUndoesATurnOfTheDeviceAxes) {
  const CalibratedExample& e = calibrated_example();
  const Eigen::Matrix3d s_true = true_calibration();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(s_true);
  const Eigen::Vector3d v = eigen.eigenvectors().col(2);
  const Eigen::Matrix3d turn = 2.0 * v * v.transpose() - Eigen::Matrix3d::Identity();
  const ModelParameters& truth = e.session.truth.parameters;
  const Eigen::Matrix3d a_true = device_matrix(truth.gamma_rad, truth.alpha_rad, truth.beta_rad);
  FitResult r = e.symmetric;
  r.calibration.matrix = s_true * turn;
  const Eigen::Vector3d turned = device_angles_from_matrix(turn.transpose() * a_true);
  r.parameters.gamma_rad = turned[0];
  r.parameters.alpha_rad = turned[1];
  r.parameters.beta_rad = turned[2];
  const std::optional<InitialGuess> start = turned_device_start(r);
  ASSERT_TRUE(start.has_value());
  const Eigen::Matrix3d a_back =
      device_matrix(start->parameters.gamma_rad, start->parameters.alpha_rad, start->parameters.beta_rad);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(a_back(i, j), a_true(i, j), 1e-12) << "A" << i + 1 << j + 1;
  EXPECT_EQ(start->parameters.lambda, r.parameters.lambda);
  EXPECT_EQ(start->state.omega_body_rad_s, r.initial_state.omega_body_rad_s);
  r.calibration.matrix = s_true;
  EXPECT_FALSE(turned_device_start(r).has_value()) << "a plausible S is no turn";
  r.calibration.matrix = s_true * turn;
  r.free[kAlpha] = false;
  EXPECT_FALSE(turned_device_start(r).has_value()) << "A held by the user is not turned";
}

// With a full S the device angles are held; S A is what the data fix, and it must be the truth's.
TEST(CalibrationFit, FullModeHoldsTheDeviceAnglesAndRecoversSA) {
  const CalibratedExample& e = calibrated_example();
  InitialGuess start{e.symmetric.initial_state, e.symmetric.parameters};
  start.parameters.gamma_rad = start.parameters.alpha_rad = start.parameters.beta_rad = 0.0;
  FitOptions options;
  options.calibration = Calibration::kFull;
  options.bias_drift = true;
  const FitResult r = fit(*e.session.model, e.h_nT, start, options);
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_FALSE(r.free[kGamma] || r.free[kAlpha] || r.free[kBeta]);
  EXPECT_NE(r.calibration.constraint.find("absorbs the rotation A"), std::string::npos);
  EXPECT_NEAR(r.phi_nT2, e.symmetric.phi_nT2, 1e-4 * e.symmetric.phi_nT2);  // the same model, parametrised anew
  const ModelParameters& tp = e.session.truth.parameters;
  const Eigen::Matrix3d sa_true = true_calibration() * device_matrix(tp.gamma_rad, tp.alpha_rad, tp.beta_rad);
  // A = I here, so S itself estimates S_true A_true; σ of its entries from the covariance.
  for (int k = 0; k < 9; ++k) {
    const int i = k / 3, j = k % 3;
    EXPECT_LT(std::abs(r.calibration.matrix(i, j) - sa_true(i, j)), 3.0 * r.calibration.matrix_sigma(i, j))
        << "(S A)" << i + 1 << j + 1;
  }
}

// The profile of Φ in S12: held at the estimate ± 2σ with everything else refitted, Φ rises by
// (2σ)²/σ² · σ_res² = 4 σ_res² when the formal σ is right (a quadratic minimum).
TEST(CalibrationFit, ProfileOfS12MatchesItsFormalSigma) {
  const CalibratedExample& e = calibrated_example();
  const FitResult& best = e.symmetric;
  const double s12 = best.calibration.matrix(0, 1), sd = best.calibration.matrix_sigma(0, 1);
  const double sigma2 = best.sigma_nT * best.sigma_nT;
  for (double k : {-2.0, 2.0}) {
    FitOptions options;
    options.calibration = Calibration::kSymmetric;
    options.bias_drift = true;
    options.held_linear_terms["S12"] = s12 + k * sd;
    const FitResult r = fit(*e.session.model, e.h_nT, InitialGuess{best.initial_state, best.parameters}, options);
    ASSERT_TRUE(r.converged) << r.termination;
    EXPECT_EQ(r.calibration.matrix(0, 1), s12 + k * sd);
    EXPECT_TRUE(std::isnan(r.calibration.matrix_sigma(0, 1)));
    const double rise = (r.phi_nT2 - best.phi_nT2) / sigma2;
    EXPECT_NEAR(rise, k * k, 0.1 * k * k) << "S12 = estimate " << k << " sigma";
  }
}

}  // namespace
}  // namespace magrec

namespace magrec {
namespace {

// The attitude-independent magnitude test (reconstruct.hpp): quiet on the seed's model (S = I, the
// statistic then follows ~χ²₆, far below 6 ln N), loud with a CubeSat-like S.
TEST(MagnitudeTest, QuietWithoutACalibrationLoudWithOne) {
  test::ExampleSpec spec;
  spec.span_min = 60.0;
  spec.sigma_nT = 300.0;
  const test::ExampleSession session = test::make_example_session(spec);
  const Eigen::Index n = session.h_nT.cols();
  Eigen::VectorXd field(n);
  Eigen::Matrix3Xd g(3, n);
  session.model->predict(session.truth.state, session.truth.parameters, g);
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Vector3d r, b;
    session.environment->evaluate(session.times_s[static_cast<std::size_t>(k)], r, b);
    field[k] = b.norm();
    EXPECT_NEAR(g.col(k).norm(), field[k], 1e-6 * field[k]);  // A is a rotation: |A h°| = |B|
  }
  const MagnitudeCalibrationTest quiet = magnitude_calibration_test(session.h_nT, field);
  EXPECT_LT(quiet.statistic, 30.0);
  EXPECT_FALSE(quiet.indicated()) << quiet.statistic << " vs " << quiet.threshold;
  EXPECT_NEAR(quiet.threshold, 6.0 * std::log(static_cast<double>(n)), 1e-12);
  Eigen::Matrix3Xd calibrated = true_calibration() * g;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 300.0);
  for (Eigen::Index k = 0; k < n; ++k)
    for (int i = 0; i < 3; ++i) calibrated(i, k) += session.bias_nT[i] + noise(rng);
  const MagnitudeCalibrationTest loud = magnitude_calibration_test(calibrated, field);
  EXPECT_TRUE(loud.indicated());
  EXPECT_GT(loud.statistic, 10.0 * loud.threshold);
  // The gains g of S = true_calibration(): M = S⁻ᵀS⁻¹ and the test's 1/√eig(M) are S's eigenvalues
  // (S symmetric), the largest |g − 1| independent of the fit.
  const Eigen::Vector3d gains = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(true_calibration()).eigenvalues();
  const double departure = (gains.array() - 1.0).abs().maxCoeff();
  EXPECT_NEAR(loud.gain_departure, departure, 0.05 * departure);
  EXPECT_LT(quiet.gain_departure, MagnitudeCalibrationTest::kMinGainDeparture);  // 0.4 % at this N
  EXPECT_TRUE(std::isnan(magnitude_calibration_test(calibrated.leftCols(20), field.head(20)).statistic));
}

// At 200 000 samples without a calibration the ellipsoid's statistic alone passes the threshold
// (noise in the regressors: ~400 against 73, measured with 300 nT), but its gains stay within
// 0.1 % of 1, so no calibration is indicated; a 3 % scale error on one axis still is.
TEST(MagnitudeTest, ManySamplesWithoutACalibrationAreNotIndicated) {
  test::ExampleSpec spec;
  spec.span_min = 333.3;
  spec.step_min_s = spec.step_max_s = 0.1;
  spec.sigma_nT = 300.0;
  const test::ExampleSession session = test::make_example_session(spec);
  const Eigen::Index n = session.h_nT.cols();
  ASSERT_GT(n, 199000);
  Eigen::VectorXd field(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Vector3d r, b;
    session.environment->evaluate(session.times_s[static_cast<std::size_t>(k)], r, b);
    field[k] = b.norm();
  }
  const MagnitudeCalibrationTest quiet = magnitude_calibration_test(session.h_nT, field);
  EXPECT_GT(quiet.statistic, quiet.threshold) << "the statistic alone no longer misleads: revisit the rule";
  EXPECT_LT(quiet.gain_departure, 0.003);
  EXPECT_FALSE(quiet.indicated()) << quiet.statistic << " vs " << quiet.threshold << ", " << quiet.gain_departure;
  Eigen::Matrix3Xd scaled = session.h_nT;
  scaled.row(0) = 1.03 * (session.h_nT.row(0).array() - session.bias_nT[0]) + session.bias_nT[0];
  const MagnitudeCalibrationTest loud = magnitude_calibration_test(scaled, field);
  EXPECT_TRUE(loud.indicated()) << loud.statistic << ", " << loud.gain_departure;
  EXPECT_NEAR(loud.gain_departure, 0.03, 0.003);
}

}  // namespace
}  // namespace magrec
