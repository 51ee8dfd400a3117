// SessionEnvironment: SGP4 + IGRF on a uniform grid, 8-point Lagrange interpolation between.
#include "magrec/environment/session_environment.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/frames/teme_greenwich.hpp"

namespace magrec {
namespace {

constexpr int kPoints = 8;  // Lagrange interpolation order + 1
constexpr int kMarginNodes = kPoints / 2 - 1 + 3;

// Barycentric-free Lagrange weights for equispaced nodes 0..7 at abscissa u (in node steps).
void lagrange_weights(double u, double (&w)[kPoints]) {
  // Reciprocals of the denominators ∏_{j≠i} (i - j) for i = 0..7, (-1)^(7-i) i! (7-i)!
  // (multiplications: the eight divisions were a third of the interpolation's time).
  static constexpr double kInverseDenominator[kPoints] = {-1.0 / 5040.0, 1.0 / 720.0, -1.0 / 240.0, 1.0 / 144.0,
                                                          -1.0 / 144.0,  1.0 / 240.0, -1.0 / 720.0, 1.0 / 5040.0};
  double prefix[kPoints + 1], suffix[kPoints + 1];
  prefix[0] = 1.0;
  for (int i = 0; i < kPoints; ++i) prefix[i + 1] = prefix[i] * (u - i);
  suffix[kPoints] = 1.0;
  for (int i = kPoints - 1; i >= 0; --i) suffix[i] = suffix[i + 1] * (u - i);
  for (int i = 0; i < kPoints; ++i) w[i] = prefix[i] * suffix[i + 1] * kInverseDenominator[i];
}

}  // namespace

SessionEnvironment::SessionEnvironment(Sgp4 orbit, const IgrfModel& field, UtcInstant t1, double span_s,
                                       SessionEnvironmentOptions options)
    : orbit_(std::move(orbit)),
      field_(&field),
      t1_(t1),
      span_s_(span_s),
      step_s_(options.node_step_s),
      dut1_s_(options.dut1_s) {
  if (!(std::isfinite(span_s) && span_s > 0.0))
    throw InputError(fmt::format("session span must be positive and finite, got {} s", span_s));
  if (!(std::isfinite(step_s_) && step_s_ > 0.0)) throw InputError("environment node step must be positive");
  const auto intervals = static_cast<long>(std::ceil(span_s / step_s_));
  if (intervals > 50'000'000L) throw InputError("session too long for the environment grid");
  t_first_node_s_ = -kMarginNodes * step_s_;
  const long count = intervals + 1 + 2 * kMarginNodes;
  nodes_.resize(static_cast<std::size_t>(count));
  for (long k = 0; k < count; ++k) {
    const EnvironmentSample s = evaluate_direct(t_first_node_s_ + static_cast<double>(k) * step_s_);
    nodes_[static_cast<std::size_t>(k)] << s.r_teme_km, s.h_teme_nT;
  }
}

EnvironmentSample SessionEnvironment::evaluate_direct(double t_s) const {
  const UtcInstant t = t1_.plus_seconds(t_s);
  const TemeState state = orbit_.propagate(t);
  EnvironmentSample out;
  out.r_teme_km = state.r_km;
  out.v_teme_km_s = state.v_km_s;
  out.greenwich_to_teme = greenwich_to_teme(t, dut1_s_);
  const Eigen::Vector3d r_greenwich_km = out.greenwich_to_teme.transpose() * state.r_km;
  out.h_teme_nT = out.greenwich_to_teme * field_->at(t.decimal_year()).field_greenwich_nT(r_greenwich_km);
  return out;
}

void SessionEnvironment::evaluate(double t_s, Eigen::Vector3d& r_teme_km, Eigen::Vector3d& h_teme_nT) const {
  const double x = (t_s - t_first_node_s_) / step_s_;
  const long last_start = static_cast<long>(nodes_.size()) - kPoints;
  const long start = std::clamp(static_cast<long>(std::floor(x)) - (kPoints / 2 - 1), 0L, last_start);
  if (!(std::isfinite(t_s)) || x < -1e-9 || x > static_cast<double>(nodes_.size() - 1) + 1e-9)
    throw NumericalError(fmt::format("environment evaluated at t = {} s, outside the session grid", t_s));
  double w[kPoints];
  lagrange_weights(x - static_cast<double>(start), w);
  Eigen::Matrix<double, 6, 1> v = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i = 0; i < kPoints; ++i) v += w[i] * nodes_[static_cast<std::size_t>(start + i)];
  r_teme_km = v.head<3>();
  h_teme_nT = v.tail<3>();
}

}  // namespace magrec
