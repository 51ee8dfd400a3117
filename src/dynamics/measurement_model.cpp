// MeasurementModel: integrates the seed's equations (with or without their variational equations)
// by DOP853 in seed units and maps the state to ĥ = A C(Q)ᵀ H in the device frame [nT].
//
// Error control is on the 7 state components only, not on the 72 sensitivities. Reasons: (1) the
// model values — what the fit's residuals and σ are made of — then do not depend on whether a
// Jacobian was requested: propagate(), predict() and predict(jacobian) take the same steps and give
// bit-identical states, which keeps a trust-region solver's accept/reject decisions consistent;
// (2) the sensitivities obey the linearisation of the same flow, with the same time scales, so the
// steps chosen for the state resolve them too (checked against finite differences to 1e-6 in
// tests/dynamics/test_sensitivities.cpp); (3) their magnitudes differ by many orders (∂ω/∂p grows
// like |h| t) and would need per-column tolerances to control meaningfully. The same choice is
// the default of SUNDIALS CVODES (sensitivities excluded from the error test).
//
// The error weights use the norms of the ω and Q blocks (sk = atol + rtol |ω|, atol + rtol |Q|)
// rather than each component: a component passing through zero would otherwise force needlessly
// short steps, although the attitude error that matters is relative to |ω| and |Q| = 1.
#include "magrec/dynamics/measurement_model.hpp"

#include <cmath>
#include <span>
#include <string>

#include "magrec/core/error.hpp"
#include "magrec/dynamics/rotational_equations.hpp"
#include "magrec/dynamics/seed_units.hpp"
#include "magrec/integrate/dop853.hpp"

namespace magrec {

namespace {

constexpr int kStateSize = 7;
// y, then the 6×Cols tangent sensitivities (Cols 13, or 11 without a torque: rotational_equations.hpp).
template <int Cols>
using FullVectorOf = Eigen::Matrix<double, kStateSize + 6 * Cols, 1>;

// Error weights from the norms of the ω block (components 0..2) and the Q block (3..6).
struct StateNormScale {
  double rtol, atol;
  template <class V>
  void operator()(const V& y_old, const V& y_new, Eigen::Matrix<double, kStateSize, 1>& sk) const {
    const double w_old = std::sqrt(y_old[0] * y_old[0] + y_old[1] * y_old[1] + y_old[2] * y_old[2]);
    const double w_new = std::sqrt(y_new[0] * y_new[0] + y_new[1] * y_new[1] + y_new[2] * y_new[2]);
    double q_old = 0, q_new = 0;
    for (int i = 3; i < 7; ++i) q_old += y_old[i] * y_old[i], q_new += y_new[i] * y_new[i];
    const double sw = atol + rtol * std::max(w_old, w_new);
    const double sq = atol + rtol * std::sqrt(std::max(q_old, q_new));
    sk << sw, sw, sw, sq, sq, sq, sq;
  }
};

}  // namespace

struct MeasurementModel::Impl {
  std::shared_ptr<const Environment> environment;
  std::vector<double> times_s;
  std::vector<double> times_seed;  // the same in seed time units
  Eigen::Matrix3Xd h_teme_nT;      // field at the measurement times
  IntegratorOptions options;

  // Position [1e6 m] and field [nT] in TEME at seed time tau.
  void environment_at(double tau, Eigen::Vector3d& x_teme_Mm, Eigen::Vector3d& h_nT) const {
    Eigen::Vector3d r_km;
    environment->evaluate(tau * seed_units::kTime_s, r_km, h_nT);
    x_teme_Mm = r_km / seed_units::kLength_km;
  }

  Dop853Options dop_options() const {
    Dop853Options o;
    o.max_step = options.max_step_s / seed_units::kTime_s;
    o.max_steps = options.max_steps;
    return o;
  }

  StateNormScale scale() const { return {options.relative_tolerance, options.absolute_tolerance}; }

  static RotationalVector initial_vector(const RotationalState& initial) {
    const double norm = initial.q_body_to_teme.norm();
    if (!initial.omega_body_rad_s.allFinite() || !std::isfinite(norm))
      throw NumericalError("MeasurementModel: non-finite initial state");
    if (norm < 1e-6) throw InputError(InputLocation{"", 0, "quaternion"}, "initial quaternion is (nearly) zero");
    RotationalVector y;
    y.head<3>() = initial.omega_body_rad_s / seed_units::kRate_rad_s;
    y.tail<4>() = initial.q_body_to_teme / norm;
    return y;
  }

  static RotationalState to_state(const RotationalVector& y) {
    RotationalState s;
    s.omega_body_rad_s = y.head<3>() * seed_units::kRate_rad_s;
    s.q_body_to_teme = y.tail<4>();
    return s;
  }

  static RotationalEquations equations(const ModelParameters& p) {
    if (!std::isfinite(p.lambda) || !std::isfinite(p.mu) || !p.p_seed.allFinite() ||
        (p.torque_axis != 0 && (!std::isfinite(p.epsilon_rad_s2) || !std::isfinite(p.epsilon_rate_rad_s3))))
      throw NumericalError("MeasurementModel: non-finite model parameters");
    return RotationalEquations(p.lambda, p.mu, p.p_seed, p.gravity_gradient_torque, p.torque_axis,
                               p.epsilon_rad_s2 / seed_units::kAcceleration_rad_s2,
                               p.epsilon_rate_rad_s3 / seed_units::kJerk_rad_s3);
  }

  // Integrates the state with its 13 tangent sensitivity columns and calls on_sample(n, state,
  // sensitivities) at every output time n (a 6×13 TangentSensitivity or a Map of one). Without a
  // torque axis the ε, ε̇ columns stay zero: only the first 11 are integrated (85 components become
  // 73; the step sizes are the state's alone, so every other column is the same number), and
  // on_sample gets them with the two zero columns appended.
  template <class OnSample>
  void integrate_with_sensitivities(const RotationalEquations& eq, const RotationalVector& y0,
                                    OnSample&& on_sample) const {
    if (eq.torque_axis() == 0) integrate_columns<kNumTorqueFreeDynamicParameters>(eq, y0, on_sample);
    else integrate_columns<kNumDynamicParameters>(eq, y0, on_sample);
  }

  template <int Cols, class OnSample>
  void integrate_columns(const RotationalEquations& eq, const RotationalVector& y0, OnSample& on_sample) const {
    using Full = FullVectorOf<Cols>;
    using Sensitivity = TangentSensitivityOf<Cols>;
    Full full0;
    full0.template head<kStateSize>() = y0;
    Eigen::Map<Sensitivity>(full0.data() + kStateSize) =
        RotationalEquations::initial_sensitivities().template leftCols<Cols>();
    auto rhs = [&](double tau, const Full& y, Full& dy) {
      Eigen::Vector3d x, h;
      environment_at(tau, x, h);
      RotationalVector dy_state;
      eq.rhs_with_sensitivities<Cols>(y.template head<kStateSize>(),
                                      Eigen::Map<const Sensitivity>(y.data() + kStateSize), x, h, tau, dy_state,
                                      Eigen::Map<Sensitivity>(dy.data() + kStateSize));
      dy.template head<kStateSize>() = dy_state;
    };
    TangentSensitivity padded = TangentSensitivity::Zero();
    auto observer = [&](std::size_t n, double, const Full& y) {
      const RotationalVector ys = y.template head<kStateSize>();
      if constexpr (Cols == kNumDynamicParameters) {
        on_sample(n, ys, Eigen::Map<const TangentSensitivity>(y.data() + kStateSize));
      } else {
        padded.template leftCols<Cols>() = Eigen::Map<const Sensitivity>(y.data() + kStateSize);
        on_sample(n, ys, padded);
      }
    };
    integrate_dop853<kStateSize>(rhs, scale(), 0.0, full0, std::span<const double>(times_seed), observer,
                                 dop_options());
  }

  // predict() with the Jacobian: ĥ into h_device_nT (3 x N, sized by the caller) and, in time
  // order, on_rows(n, rows) with rows = ∂ĥ(t_n)/∂x (3 x 16, ModelParameterIndex's columns).
  template <class OnRows>
  void predict_jacobian_rows(const RotationalEquations& eq, const RotationalVector& y0, const ModelParameters& params,
                             Eigen::Matrix3Xd& h_device_nT, std::vector<RotationalState>* states,
                             OnRows&& on_rows) const;
};

template <class OnRows>
void MeasurementModel::Impl::predict_jacobian_rows(const RotationalEquations& eq, const RotationalVector& y0,
                                                   const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
                                                   std::vector<RotationalState>* states, OnRows&& on_rows) const {
  const Eigen::Matrix3d a = device_matrix(params.gamma_rad, params.alpha_rad, params.beta_rad);
  const DeviceMatrixPartials da = device_matrix_partials(params.gamma_rad, params.alpha_rad, params.beta_rad);
  Eigen::Matrix<double, 3, kNumModelParameters> rows;
  integrate_with_sensitivities(eq, y0, [&](std::size_t n, const RotationalVector& ys, const auto& sens) {
    const auto col = static_cast<Eigen::Index>(n);
    const Eigen::Vector3d h_body = body_from_teme(ys.tail<4>(), h_teme_nT.col(col));
    h_device_nT.col(col) = a * h_body;
    if (states) (*states)[n] = to_state(ys);
    // ĥ = A h°, ∂h°/∂η = [h°×]
    Eigen::Matrix3d h_cross;
    h_cross << 0, -h_body[2], h_body[1], h_body[2], 0, -h_body[0], -h_body[1], h_body[0], 0;
    const Eigen::Matrix3d dh_deta = a * h_cross;
    rows.leftCols<kNumDynamicParameters>().noalias() = dh_deta * sens.template bottomRows<3>();
    rows.middleCols<3>(kOmega1) /= seed_units::kRate_rad_s;  // ∂/∂ω in rad/s = 1e3 ∂/∂ω in seed units
    rows.col(kEpsilon) /= seed_units::kAcceleration_rad_s2;  // ∂/∂ε in rad/s² = 1e6 ∂/∂ε in seed units
    rows.col(kEpsilonRate) /= seed_units::kJerk_rad_s3;
    rows.col(kGamma) = da.d_gamma * h_body;
    rows.col(kAlpha) = da.d_alpha * h_body;
    rows.col(kBeta) = da.d_beta * h_body;
    on_rows(n, rows);
  });
}

MeasurementModel::MeasurementModel(std::shared_ptr<const Environment> environment, std::vector<double> times_s,
                                   IntegratorOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (!environment) throw InputError(InputLocation{"", 0, "environment"}, "no environment given");
  if (!(options.relative_tolerance > 0) || !(options.absolute_tolerance >= 0) || !(options.max_step_s >= 0) ||
      options.max_steps <= 0)
    throw InputError(InputLocation{"", 0, "integrator options"},
                     "tolerances must be positive, max_step_s >= 0 and max_steps > 0");
  for (std::size_t n = 0; n < times_s.size(); ++n) {
    if (!std::isfinite(times_s[n]) || (n == 0 && times_s[n] < 0) || (n > 0 && !(times_s[n] > times_s[n - 1])))
      throw InputError(InputLocation{"", 0, "times_s[" + std::to_string(n) + "]"},
                       "measurement times must be finite, >= 0 and strictly increasing");
  }
  impl_->environment = std::move(environment);
  impl_->options = options;
  impl_->h_teme_nT.resize(3, static_cast<Eigen::Index>(times_s.size()));
  impl_->times_seed.reserve(times_s.size());
  for (std::size_t n = 0; n < times_s.size(); ++n) {
    Eigen::Vector3d r_km, h_nT;
    impl_->environment->evaluate(times_s[n], r_km, h_nT);
    impl_->h_teme_nT.col(static_cast<Eigen::Index>(n)) = h_nT;
    impl_->times_seed.push_back(times_s[n] / seed_units::kTime_s);
  }
  impl_->times_s = std::move(times_s);
}

MeasurementModel::~MeasurementModel() = default;
MeasurementModel::MeasurementModel(MeasurementModel&&) noexcept = default;
MeasurementModel& MeasurementModel::operator=(MeasurementModel&&) noexcept = default;

const std::vector<double>& MeasurementModel::times_s() const { return impl_->times_s; }
const Environment& MeasurementModel::environment() const { return *impl_->environment; }
const IntegratorOptions& MeasurementModel::options() const { return impl_->options; }

MeasurementModel MeasurementModel::with_options(const IntegratorOptions& options) const {
  return MeasurementModel(impl_->environment, impl_->times_s, options);
}

std::vector<RotationalState> MeasurementModel::propagate(const RotationalState& initial,
                                                         const ModelParameters& params) const {
  const Impl& im = *impl_;
  const RotationalEquations eq = Impl::equations(params);
  std::vector<RotationalState> states(im.times_s.size());
  auto rhs = [&](double tau, const RotationalVector& y, RotationalVector& dy) {
    Eigen::Vector3d x, h;
    im.environment_at(tau, x, h);
    dy = eq.rhs(y, x, h, tau);
  };
  auto observer = [&](std::size_t n, double, const RotationalVector& y) { states[n] = Impl::to_state(y); };
  integrate_dop853<kStateSize>(rhs, im.scale(), 0.0, Impl::initial_vector(initial),
                               std::span<const double>(im.times_seed), observer, im.dop_options());
  return states;
}

void MeasurementModel::predict(const RotationalState& initial, const ModelParameters& params,
                               Eigen::Matrix3Xd& h_device_nT, Eigen::MatrixXd* jacobian,
                               std::vector<RotationalState>* states) const {
  const Impl& im = *impl_;
  const RotationalEquations eq = Impl::equations(params);
  const std::size_t n_times = im.times_s.size();
  const Eigen::Matrix3d a = device_matrix(params.gamma_rad, params.alpha_rad, params.beta_rad);
  h_device_nT.resize(3, static_cast<Eigen::Index>(n_times));
  if (states) states->resize(n_times);
  const RotationalVector y0 = Impl::initial_vector(initial);
  const std::span<const double> t_out(im.times_seed);

  if (!jacobian) {
    auto rhs = [&](double tau, const RotationalVector& y, RotationalVector& dy) {
      Eigen::Vector3d x, h;
      im.environment_at(tau, x, h);
      dy = eq.rhs(y, x, h, tau);
    };
    auto observer = [&](std::size_t n, double, const RotationalVector& y) {
      const auto col = static_cast<Eigen::Index>(n);
      h_device_nT.col(col) = a * body_from_teme(y.tail<4>(), im.h_teme_nT.col(col));
      if (states) (*states)[n] = Impl::to_state(y);
    };
    integrate_dop853<kStateSize>(rhs, im.scale(), 0.0, y0, t_out, observer, im.dop_options());
    return;
  }

  jacobian->resize(3 * static_cast<Eigen::Index>(n_times), kNumModelParameters);
  im.predict_jacobian_rows(eq, y0, params, h_device_nT, states, [&](std::size_t n, const auto& rows) {
    jacobian->middleRows<3>(3 * static_cast<Eigen::Index>(n)) = rows;
  });
}

void MeasurementModel::predict_in_blocks(const RotationalState& initial, const ModelParameters& params,
                                         Eigen::Matrix3Xd& h_device_nT, std::size_t block_samples,
                                         const JacobianBlockSink& on_block) const {
  const Impl& im = *impl_;
  if (block_samples == 0) throw InputError(InputLocation{"", 0, "block_samples"}, "must be positive");
  const RotationalEquations eq = Impl::equations(params);
  const std::size_t n_times = im.times_s.size();
  h_device_nT.resize(3, static_cast<Eigen::Index>(n_times));
  const RotationalVector y0 = Impl::initial_vector(initial);
  Eigen::MatrixXd block(3 * static_cast<Eigen::Index>(std::min(block_samples, n_times)), kNumModelParameters);
  std::size_t first = 0;
  im.predict_jacobian_rows(eq, y0, params, h_device_nT, nullptr, [&](std::size_t n, const auto& rows) {
    block.middleRows<3>(3 * static_cast<Eigen::Index>(n - first)) = rows;
    const std::size_t filled = n - first + 1;
    if (filled == block_samples || n + 1 == n_times) {
      on_block(first, block.topRows(3 * static_cast<Eigen::Index>(filled)));
      first = n + 1;
    }
  });
}

void MeasurementModel::predict_rates(const RotationalState& initial, const ModelParameters& params,
                                     Eigen::Matrix3Xd& omega_device_rad_s, Eigen::MatrixXd* jacobian) const {
  const Impl& im = *impl_;
  const RotationalEquations eq = Impl::equations(params);
  const auto n_times = static_cast<Eigen::Index>(im.times_s.size());
  const Eigen::Matrix3d a = device_matrix(params.gamma_rad, params.alpha_rad, params.beta_rad);
  omega_device_rad_s.resize(3, n_times);
  const RotationalVector y0 = Impl::initial_vector(initial);
  if (!jacobian) {
    const std::vector<RotationalState> states = propagate(initial, params);
    for (Eigen::Index n = 0; n < n_times; ++n)
      omega_device_rad_s.col(n) = a * states[static_cast<std::size_t>(n)].omega_body_rad_s;
    return;
  }
  jacobian->resize(3 * n_times, kNumModelParameters);
  const DeviceMatrixPartials da = device_matrix_partials(params.gamma_rad, params.alpha_rad, params.beta_rad);
  im.integrate_with_sensitivities(eq, y0, [&](std::size_t n, const RotationalVector& ys, const auto& sens) {
    const auto col = static_cast<Eigen::Index>(n);
    const Eigen::Vector3d omega_body = ys.head<3>() * seed_units::kRate_rad_s;
    omega_device_rad_s.col(col) = a * omega_body;
    auto rows = jacobian->middleRows<3>(3 * col);
    // ω_D = A ω_B: the ω rows of the sensitivities, from seed units to rad/s.
    rows.leftCols<kNumDynamicParameters>().noalias() = (seed_units::kRate_rad_s * a) * sens.template topRows<3>();
    rows.middleCols<3>(kOmega1) /= seed_units::kRate_rad_s;
    rows.col(kEpsilon) /= seed_units::kAcceleration_rad_s2;
    rows.col(kEpsilonRate) /= seed_units::kJerk_rad_s3;
    rows.col(kGamma) = da.d_gamma * omega_body;
    rows.col(kAlpha) = da.d_alpha * omega_body;
    rows.col(kBeta) = da.d_beta * omega_body;
  });
}

}  // namespace magrec
