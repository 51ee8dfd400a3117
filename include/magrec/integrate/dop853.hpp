// Dormand–Prince 8(5,3) (DOP853): adaptive explicit Runge–Kutta of order 8 with an order-7 dense
// output, for fixed-size Eigen state vectors, integrating forward to a list of output times.
//
// Units: whatever the caller's problem uses (magrec integrates in the seed's scaled units, where
// all state components are O(1)..O(1e3)); `t` and the step limits are in the problem's time unit.
//
// Why our own integrator rather than Boost.Odeint: odeint's dense-output steppers are dopri5
// (order 5) and Rosenbrock/Bulirsch–Stoer; its order-7/8 controlled stepper
// (runge_kutta_fehlberg78) has no dense output, so reaching thousands of measurement times would
// force a step to every one of them. Order 8 with a free-running step and an order-7 interpolant
// is what the sessions need (10^4..10^6 steps at relative accuracy ~1e-12), and writing DOP853
// lets us (a) control the error on a chosen leading block of the state only (the attitude state,
// not its sensitivities, see measurement_model.cpp), (b) use a problem-specific error scale,
// (c) keep every work array on the stack with fixed-size types, and (d) report step underflow,
// non-finite values and step-count overflow as NumericalError.
//
// Algorithm (Hairer, Nørsett & Wanner, Solving ODEs I, §II.10 and the dop853 code): FSAL stage
// reuse, the combined 5th/3rd-order error estimate
//   err = |h| E5² / sqrt(M (E5² + 0.01 E3²)),  E_q² = Σ_i (e_q,i / sk_i)²  (i over the M controlled
// components), accept if err ≤ 1, new step h · clamp(0.9 err^(-1/8), 1/3, 6) (no increase right
// after a rejection). The three extra stages of the dense output are only computed for steps that
// contain an output time strictly inside them.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

#include <Eigen/Core>

#include "magrec/core/error.hpp"
#include "magrec/integrate/dop853_tableau.hpp"

namespace magrec {

struct Dop853Options {
  double max_step = 0.0;                // 0: no limit (time unit of the problem)
  double initial_step = 0.0;            // 0: chosen automatically (Hairer's starting-step algorithm)
  std::int64_t max_steps = 10'000'000;  // accepted + rejected; exceeding it is a NumericalError
};

struct Dop853Statistics {
  std::int64_t accepted_steps = 0;
  std::int64_t rejected_steps = 0;
  std::int64_t rhs_evaluations = 0;
};

// Component-wise error scale sk_i = atol + rtol max(|y_old,i|, |y_new,i|) (Hairer's default).
template <int M>
struct ComponentwiseScale {
  double relative_tolerance = 1e-10;
  double absolute_tolerance = 1e-12;
  template <class V>
  void operator()(const V& y_old, const V& y_new, Eigen::Matrix<double, M, 1>& sk) const {
    for (int i = 0; i < M; ++i)
      sk[i] = absolute_tolerance + relative_tolerance * std::max(std::abs(y_old[i]), std::abs(y_new[i]));
  }
};

// out = y + h (c_1 v_1 + c_2 v_2 + ... + c_K v_K), the sum taken left to right in every component:
// the arithmetic of the Eigen expression y + h * (c_1 * v_1 + ...), written as one loop over the
// components. A 12-term Eigen expression is a nested expression-template object that the compiler
// flattens in an optimised build but that, once the sanitizers keep Eigen's small functions from
// inlining, is copied level by level on every evaluation (measured: most of the sanitized run time).
namespace dop853_detail {
template <int N, std::size_t K>
void combine(Eigen::Matrix<double, N, 1>& out, const Eigen::Matrix<double, N, 1>& y, double h, const double (&c)[K],
             const Eigen::Matrix<double, N, 1>* const (&v)[K]) {
  static_assert(K >= 1);
  const double* vp[K];
  for (std::size_t j = 0; j < K; ++j) vp[j] = v[j]->data();
  const double* yp = y.data();
  double* op = out.data();
  for (int i = 0; i < N; ++i) {
    double sum = c[0] * vp[0][i];
    for (std::size_t j = 1; j < K; ++j) sum += c[j] * vp[j][i];
    op[i] = yp[i] + h * sum;
  }
}
}  // namespace dop853_detail

// Integrates y' = rhs(t, y) from (t0, y0) forward and calls observer(k, t_out[k], y(t_out[k])) for
// every k in order. Call as integrate_dop853<M>(...); N is deduced from y0. `t_out` must be
// non-decreasing; outputs at or before t0 get y0.
//   rhs(double t, const Vec& y, Vec& dydt)
//   scale(const Vec& y_old, const Vec& y_new, Eigen::Matrix<double, M, 1>& sk): positive weights of
//     the first M components (the only ones under error control).
// Throws NumericalError on step-size underflow, non-finite values that no step reduction cures,
// or more than options.max_steps steps.
template <int M, int N, class Rhs, class Scale, class Observer>
Dop853Statistics integrate_dop853(Rhs&& rhs, const Scale& scale, double t0, const Eigen::Matrix<double, N, 1>& y0,
                                  std::span<const double> t_out, Observer&& observer,
                                  const Dop853Options& options = {}) {
  static_assert(M >= 1 && M <= N, "error-controlled block must be a leading part of the state");
  using Vec = Eigen::Matrix<double, N, 1>;
  using Weights = Eigen::Matrix<double, M, 1>;
  using namespace dop853;

  Dop853Statistics stats;
  std::size_t next_out = 0;
  while (next_out < t_out.size() && t_out[next_out] <= t0) {
    observer(next_out, t_out[next_out], y0);
    ++next_out;
  }
  if (next_out == t_out.size()) return stats;
  const double t_end = t_out.back();

  Vec y = y0, y_new, y_stage, f1, f_new;
  Vec k2, k3, k4, k5, k6, k7, k8, k9, k10, k11, k12, k14, k15, k16;
  Weights sk;
  rhs(t0, y, f1);
  ++stats.rhs_evaluations;
  if (!std::isfinite(f1.sum())) throw NumericalError("DOP853: non-finite derivative at the initial state");

  // Error-weighted RMS over the controlled block.
  auto weighted_rms = [&](const auto& v) {
    double s = 0;
    for (int i = 0; i < M; ++i) s += (v[i] / sk[i]) * (v[i] / sk[i]);
    return std::sqrt(s / M);
  };

  const double h_max = options.max_step > 0 ? options.max_step : (t_end - t0);
  double h = options.initial_step;
  if (!(h > 0)) {
    // Hairer's starting step: an explicit Euler probe and a local-error estimate of order 8.
    scale(y, y, sk);
    const double d0 = weighted_rms(y), d1 = weighted_rms(f1);
    double h0 = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 : 0.01 * d0 / d1;
    h0 = std::min(h0, h_max);
    y_stage = y + h0 * f1;
    rhs(t0 + h0, y_stage, k2);
    ++stats.rhs_evaluations;
    const double d2 = weighted_rms(k2 - f1) / h0;
    const double dm = std::max(d1, d2);
    const double h1 = dm <= 1e-15 ? std::max(1e-6, h0 * 1e-3) : std::pow(0.01 / dm, 1.0 / 8.0);
    h = std::min({100 * h0, h1, h_max});
  }

  double t = t0;
  bool last_rejected = false;
  std::int64_t steps = 0;
  while (true) {
    if (++steps > options.max_steps)
      throw NumericalError("DOP853: more than " + std::to_string(options.max_steps) +
                           " steps (t = " + std::to_string(t) + ")");
    bool last = false;
    if (t + 1.01 * h >= t_end) {  // land exactly on the last output time
      h = t_end - t;
      last = true;
    }
    if (h <= 16 * std::numeric_limits<double>::epsilon() * std::max(1.0, std::abs(t)))
      throw NumericalError("DOP853: step size underflow at t = " + std::to_string(t));

    // The twelve stages of the step (f1 is the FSAL stage).
    dop853_detail::combine(y_stage, y, h, {a21}, {&f1});
    rhs(t + c2 * h, y_stage, k2);
    dop853_detail::combine(y_stage, y, h, {a31, a32}, {&f1, &k2});
    rhs(t + c3 * h, y_stage, k3);
    dop853_detail::combine(y_stage, y, h, {a41, a43}, {&f1, &k3});
    rhs(t + c4 * h, y_stage, k4);
    dop853_detail::combine(y_stage, y, h, {a51, a53, a54}, {&f1, &k3, &k4});
    rhs(t + c5 * h, y_stage, k5);
    dop853_detail::combine(y_stage, y, h, {a61, a64, a65}, {&f1, &k4, &k5});
    rhs(t + c6 * h, y_stage, k6);
    dop853_detail::combine(y_stage, y, h, {a71, a74, a75, a76}, {&f1, &k4, &k5, &k6});
    rhs(t + c7 * h, y_stage, k7);
    dop853_detail::combine(y_stage, y, h, {a81, a84, a85, a86, a87}, {&f1, &k4, &k5, &k6, &k7});
    rhs(t + c8 * h, y_stage, k8);
    dop853_detail::combine(y_stage, y, h, {a91, a94, a95, a96, a97, a98}, {&f1, &k4, &k5, &k6, &k7, &k8});
    rhs(t + c9 * h, y_stage, k9);
    dop853_detail::combine(y_stage, y, h, {a101, a104, a105, a106, a107, a108, a109},
                           {&f1, &k4, &k5, &k6, &k7, &k8, &k9});
    rhs(t + c10 * h, y_stage, k10);
    dop853_detail::combine(y_stage, y, h, {a111, a114, a115, a116, a117, a118, a119, a1110},
                           {&f1, &k4, &k5, &k6, &k7, &k8, &k9, &k10});
    rhs(t + c11 * h, y_stage, k11);
    dop853_detail::combine(y_stage, y, h, {a121, a124, a125, a126, a127, a128, a129, a1210, a1211},
                           {&f1, &k4, &k5, &k6, &k7, &k8, &k9, &k10, &k11});
    const double t_new = last ? t_end : t + h;
    rhs(t + c12 * h, y_stage, k12);
    stats.rhs_evaluations += 11;
    dop853_detail::combine(y_new, y, h, {b1, b6, b7, b8, b9, b10, b11, b12},
                           {&f1, &k6, &k7, &k8, &k9, &k10, &k11, &k12});

    // Error estimate on the controlled block.
    scale(y, y_new, sk);
    double err5 = 0, err3 = 0;
    for (int i = 0; i < M; ++i) {
      const double e5 = e5_1 * f1[i] + e5_6 * k6[i] + e5_7 * k7[i] + e5_8 * k8[i] + e5_9 * k9[i] + e5_10 * k10[i] +
                        e5_11 * k11[i] + e5_12 * k12[i];
      const double e3 = (b1 - bhh1) * f1[i] + b6 * k6[i] + b7 * k7[i] + b8 * k8[i] + (b9 - bhh9) * k9[i] +
                        b10 * k10[i] + b11 * k11[i] + (b12 - bhh12) * k12[i];
      err5 += (e5 / sk[i]) * (e5 / sk[i]);
      err3 += (e3 / sk[i]) * (e3 / sk[i]);
    }
    double err = 0;
    if (err5 > 0 || err3 > 0) err = h * err5 / std::sqrt(M * (err5 + 0.01 * err3));
    const bool finite =
        std::isfinite(err) && std::isfinite(y_new.sum());  // finite sum ⇒ all finite (overflow counts as divergence)
    if (!finite) err = std::numeric_limits<double>::infinity();

    const double factor = err == 0 ? 6.0 : std::clamp(0.9 * std::pow(err, -1.0 / 8.0), 1.0 / 3.0, 6.0);
    if (err > 1) {  // reject
      ++stats.rejected_steps;
      h *= finite ? std::min(1.0, factor) : 0.25;
      last_rejected = true;
      continue;
    }

    ++stats.accepted_steps;
    rhs(t_new, y_new, f_new);
    ++stats.rhs_evaluations;
    if (!std::isfinite(f_new.sum()))
      throw NumericalError("DOP853: non-finite derivative at t = " + std::to_string(t_new));

    // Outputs inside (t, t_new]: exactly y_new at the step end, the dense output inside. The
    // interpolant y + s(F0 + (1-s)(F1 + s(F2 + ...))) (see dop853_tableau.hpp) is linear in the
    // stages, so it is evaluated as y + h Σ_j w_j(s) k_j with scalar weights w_j(s): one 12-term
    // combination per output instead of forming the seven F vectors.
    bool dense_ready = false;
    while (next_out < t_out.size() && t_out[next_out] <= t_new) {
      const double tk = t_out[next_out];
      if (tk >= t_new) {
        observer(next_out, tk, y_new);
      } else {
        if (!dense_ready) {
          dop853_detail::combine(y_stage, y, h, {a141, a147, a148, a149, a1410, a1411, a1412, a1413},
                                 {&f1, &k7, &k8, &k9, &k10, &k11, &k12, &f_new});
          rhs(t + c14 * h, y_stage, k14);
          dop853_detail::combine(y_stage, y, h, {a151, a156, a157, a158, a1511, a1512, a1513, a1514},
                                 {&f1, &k6, &k7, &k8, &k11, &k12, &f_new, &k14});
          rhs(t + c15 * h, y_stage, k15);
          dop853_detail::combine(y_stage, y, h, {a161, a166, a167, a168, a169, a1613, a1614, a1615},
                                 {&f1, &k6, &k7, &k8, &k9, &f_new, &k14, &k15});
          rhs(t + c16 * h, y_stage, k16);
          stats.rhs_evaluations += 3;
          dense_ready = true;
        }
        const double s = (tk - t) / h, s1 = 1 - s;
        // Weights of F0..F6 in the nested form, then of the stages (F0 = h Σ b k, F1 = h k1 − F0,
        // F2 = 2 F0 − h (k1 + k13), F_{3+r} = h Σ d_r k).
        const double p0 = s, p1 = p0 * s1, p2 = p1 * s, p3 = p2 * s1, p4 = p3 * s, p5 = p4 * s1, p6 = p5 * s;
        const double wb = p0 - p1 + 2 * p2;
        double w[16];
        for (int j = 0; j < 16; ++j) w[j] = p3 * d[0][j] + p4 * d[1][j] + p5 * d[2][j] + p6 * d[3][j];
        w[0] += wb * b1 + p1 - p2;
        w[5] += wb * b6;
        w[6] += wb * b7;
        w[7] += wb * b8;
        w[8] += wb * b9;
        w[9] += wb * b10;
        w[10] += wb * b11;
        w[11] += wb * b12;
        w[12] -= p2;
        dop853_detail::combine(y_stage, y, h,
                               {w[0], w[5], w[6], w[7], w[8], w[9], w[10], w[11], w[12], w[13], w[14], w[15]},
                               {&f1, &k6, &k7, &k8, &k9, &k10, &k11, &k12, &f_new, &k14, &k15, &k16});
        observer(next_out, tk, y_stage);
      }
      ++next_out;
    }
    if (last || next_out == t_out.size()) return stats;

    y = y_new;
    f1 = f_new;
    t = t_new;
    h = std::min(h * (last_rejected ? std::min(1.0, factor) : factor), h_max);
    last_rejected = false;
  }
}

}  // namespace magrec
