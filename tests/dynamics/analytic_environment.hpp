// Test-only environments for the dynamics tests and benchmarks (TEME, km, nT, seconds since t1).
//
// AnalyticEnvironment: a circular Keplerian orbit (μ_E = 398600.4418 km³/s²) and a centred
// tilted dipole field that turns with the Earth (sidereal rate), |B| ≈ 32 000 nT at the magnetic
// equator and ≈ 64 000 nT over the magnetic poles at 500 km altitude — realistic in size and
// time scales, cheap, smooth and exactly known. ConstantEnvironment: a fixed position and field.
// CountingEnvironment: wraps another and counts evaluate() calls (= right-hand-side evaluations).
// seed_like_parameters(): the model parameters these tests and benchmarks share (the seed's λ, μ,
// γ, α, β and a residual dipole of our choice, seed units).
#pragma once

#include <atomic>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/environment.hpp"

namespace magrec::test {

class AnalyticEnvironment : public Environment {
 public:
  struct Config {
    double radius_km = 6871.0;  // 500 km altitude
    double inclination_rad = 97.4 * std::numbers::pi / 180;
    double raan_rad = 0.6;
    double argument_of_latitude0_rad = 0.3;
    double dipole_equator_surface_nT = 40000.0;  // B0 at R = 6371.2 km
    double dipole_tilt_rad = 10.0 * std::numbers::pi / 180;
    double dipole_longitude0_rad = 1.1;
    double span_s = 43200.0;
  };

  AnalyticEnvironment() : AnalyticEnvironment(Config{}) {}
  explicit AnalyticEnvironment(const Config& c) : c_(c) {
    const double ci = std::cos(c.inclination_rad), si = std::sin(c.inclination_rad);
    const double cw = std::cos(c.raan_rad), sw = std::sin(c.raan_rad);
    p_ << cw, sw, 0;
    q_ << -ci * sw, ci * cw, si;
    n_rad_s_ = std::sqrt(398600.4418 / (c.radius_km * c.radius_km * c.radius_km));
  }

  UtcInstant t1() const override { return UtcInstant::from_calendar(2013, 5, 16, 20, 25, 29.0); }
  double span_s() const override { return c_.span_s; }

  void evaluate(double t_s, Eigen::Vector3d& r_teme_km, Eigen::Vector3d& h_teme_nT) const override {
    const double u = c_.argument_of_latitude0_rad + n_rad_s_ * t_s;
    r_teme_km = c_.radius_km * (std::cos(u) * p_ + std::sin(u) * q_);
    // Dipole axis (unit, pointing to the southern magnetic pole as the Earth's does), rotating.
    const double lon = c_.dipole_longitude0_rad + 7.292115e-5 * t_s;
    const double st = std::sin(c_.dipole_tilt_rad), ct = std::cos(c_.dipole_tilt_rad);
    const Eigen::Vector3d m(st * std::cos(lon), st * std::sin(lon), -ct);
    const double r = r_teme_km.norm();
    const Eigen::Vector3d rhat = r_teme_km / r;
    const double ratio = 6371.2 / r;
    const double k = c_.dipole_equator_surface_nT * ratio * ratio * ratio;
    h_teme_nT = k * (3.0 * m.dot(rhat) * rhat - m);
  }

 private:
  Config c_;
  Eigen::Vector3d p_, q_;
  double n_rad_s_;
};

class ConstantEnvironment : public Environment {
 public:
  ConstantEnvironment(const Eigen::Vector3d& r_teme_km, const Eigen::Vector3d& h_teme_nT, double span_s = 43200.0)
      : r_(r_teme_km), h_(h_teme_nT), span_(span_s) {}
  UtcInstant t1() const override { return UtcInstant::from_calendar(2013, 5, 16, 20, 25, 29.0); }
  double span_s() const override { return span_; }
  void evaluate(double, Eigen::Vector3d& r_teme_km, Eigen::Vector3d& h_teme_nT) const override {
    r_teme_km = r_;
    h_teme_nT = h_;
  }

 private:
  Eigen::Vector3d r_, h_;
  double span_;
};

class CountingEnvironment : public Environment {
 public:
  explicit CountingEnvironment(std::shared_ptr<const Environment> inner) : inner_(std::move(inner)) {}
  UtcInstant t1() const override { return inner_->t1(); }
  double span_s() const override { return inner_->span_s(); }
  void evaluate(double t_s, Eigen::Vector3d& r, Eigen::Vector3d& h) const override {
    count_.fetch_add(1, std::memory_order_relaxed);
    inner_->evaluate(t_s, r, h);
  }
  long count() const { return count_.load(); }
  void reset() const { count_.store(0); }

 private:
  std::shared_ptr<const Environment> inner_;
  mutable std::atomic<long> count_{0};
};

// Measurement times 0, step, 2 step, ... up to span (inclusive if it falls on the grid).
inline std::vector<double> uniform_times(double span_s, double step_s) {
  std::vector<double> t;
  for (long k = 0; k * step_s <= span_s + 1e-9; ++k) t.push_back(static_cast<double>(k) * step_s);
  return t;
}

inline ModelParameters seed_like_parameters() {
  ModelParameters p;
  p.lambda = 1.226;
  p.mu = 0.306;
  p.p_seed = Eigen::Vector3d(3e-5, -2e-5, 4e-5);
  p.gamma_rad = 0.024;
  p.alpha_rad = 0.160;
  p.beta_rad = -0.191;
  return p;
}

}  // namespace magrec::test
