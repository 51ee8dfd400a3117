// Test doubles for the estimation layer: a linear forward model with a known Jacobian, a
// synthetic inertial field history, and helpers for simulated measurements (nT, device frame D;
// times in s since t1).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "magrec/estimate/forward_model.hpp"
#include "magrec/estimate/parameters.hpp"

namespace magrec::test {

// ĥ_n = c_n + G_n x, x = the 11 non-attitude degrees of freedom (ω, p, λ, μ, γ, α, β), the
// attitude ignored (its columns zero; tests fix it) and ε too (its column zero: the toy has no
// torque axis, so fits hold ε). G and c are random but fixed by the seed.
class LinearToyModel final : public ForwardModel {
 public:
  LinearToyModel(int n, std::uint64_t seed) : times_(static_cast<std::size_t>(n)) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int k = 0; k < n; ++k) times_[static_cast<std::size_t>(k)] = 10.0 * k;
    g_.resize(3 * n, kNumFitParameters);
    g_.setZero();
    c_.resize(3, n);
    for (int r = 0; r < 3 * n; ++r) {
      for (int j = 3; j < kNumFitParameters; ++j)
        if (j != kEpsilon && j != kEpsilonRate) g_(r, j) = 1000.0 * normal(rng) * column_scale(j);
    }
    for (int k = 0; k < n; ++k) {
      for (int i = 0; i < 3; ++i) c_(i, k) = 20000.0 * normal(rng);
    }
  }
  // Makes the parameter magnitudes realistic: a unit change of column j moves ĥ by ~1000 nT/scale.
  static double column_scale(int j) {
    if (j >= kOmega1 && j <= kOmega3) return 1e2;
    if (j >= kP1 && j <= kP3) return 1e4;
    return 1.0;
  }
  UtcInstant t1() const override { return UtcInstant::from_ns_since_2000(0); }
  const std::vector<double>& times_s() const override { return times_; }
  void predict(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h,
               Eigen::MatrixXd* jacobian) const override {
    const Eigen::Matrix<double, kNumFitParameters, 1> x = pack_parameters(initial, params);
    const Eigen::VectorXd flat = g_ * x;
    h = c_ + Eigen::Map<const Eigen::Matrix3Xd>(flat.data(), 3, c_.cols());
    if (jacobian) *jacobian = g_;
  }
  Eigen::MatrixXd& g() { return g_; }
  const Eigen::Matrix3Xd& c() const { return c_; }

 private:
  std::vector<double> times_;
  Eigen::MatrixXd g_;
  Eigen::Matrix3Xd c_;
};

// A smooth inertial field history [nT]: a 30 000-nT vector turning about a tilted axis twice per
// 96-minute orbit, plus a slow 10 000-nT wobble (enough variation to fix an attitude).
inline Eigen::Vector3d toy_field_teme_nT(double t_s) {
  const double n = 2.0 * std::numbers::pi / 5760.0;
  const double a = 2.0 * n * t_s;
  const Eigen::Vector3d base(30000.0 * std::cos(a), 30000.0 * std::sin(a) * 0.8, 30000.0 * std::sin(a) * 0.6);
  const Eigen::Vector3d wobble(0.0, 10000.0 * std::cos(n * t_s), -10000.0 * std::sin(0.7 * n * t_s));
  return base + wobble;
}

inline Eigen::Matrix3Xd toy_field_samples(const std::vector<double>& times) {
  Eigen::Matrix3Xd h(3, static_cast<Eigen::Index>(times.size()));
  for (std::size_t k = 0; k < times.size(); ++k) h.col(static_cast<Eigen::Index>(k)) = toy_field_teme_nT(times[k]);
  return h;
}

// model + bias + N(0, σ²) noise, fixed seed.
inline Eigen::Matrix3Xd simulate(const ForwardModel& model, const RotationalState& state, const ModelParameters& params,
                                 const Eigen::Vector3d& bias_nT, double sigma_nT, std::uint64_t seed) {
  Eigen::Matrix3Xd h;
  model.predict(state, params, h, nullptr);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma_nT);
  for (Eigen::Index k = 0; k < h.cols(); ++k) {
    for (int i = 0; i < 3; ++i) h(i, k) += bias_nT[i] + normal(rng);
  }
  return h;
}

}  // namespace magrec::test
