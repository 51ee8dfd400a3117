// The measured field magnitude against IGRF's, and the scale-error warning (field_scale.hpp).
#include "magrec/environment/field_scale.hpp"

#include "magrec/core/robust_stats.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include <fmt/format.h>

namespace magrec {
namespace {

constexpr double kLow = 0.8, kHigh = 1.25;

// The offset c minimising Σ (|h_n − c| − |B_n|)², by damped Gauss–Newton from the mean (3
// unknowns; a few iterations, each O(N)).
Eigen::Vector3d magnitude_matching_offset(const Eigen::Matrix3Xd& h, const std::vector<double>& b_norm) {
  Eigen::Vector3d c = h.rowwise().mean();
  const auto cost = [&](const Eigen::Vector3d& at) {
    double sum = 0.0;
    for (Eigen::Index k = 0; k < h.cols(); ++k) {
      const double r = (h.col(k) - at).norm() - b_norm[static_cast<std::size_t>(k)];
      sum += r * r;
    }
    return sum;
  };
  double current = cost(c), damping = 1e-3;
  for (int iteration = 0; iteration < 50; ++iteration) {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
    for (Eigen::Index k = 0; k < h.cols(); ++k) {
      const Eigen::Vector3d d = h.col(k) - c;
      const double n = d.norm();
      if (!(n > 0.0)) continue;
      const Eigen::Vector3d j = -d / n;  // ∂|h − c|/∂c
      const double r = n - b_norm[static_cast<std::size_t>(k)];
      normal += j * j.transpose();
      gradient += j * r;
    }
    const Eigen::Matrix3d damped = normal + damping * Eigen::Matrix3d(normal.diagonal().asDiagonal());
    const Eigen::Vector3d step = -damped.ldlt().solve(gradient);
    const double next = cost(c + step);
    if (next < current) {
      const bool small = current - next <= 1e-12 * current;
      c += step;
      current = next;
      damping = std::max(damping / 10.0, 1e-9);
      if (small) break;
    } else {
      damping *= 10.0;
      if (damping > 1e6) break;
    }
  }
  return c;
}

}  // namespace

FieldScale measure_field_scale(const Eigen::Matrix3Xd& h_device_nT, const SessionEnvironment& environment,
                               const std::vector<double>& t_s) {
  FieldScale s;
  const auto n = std::min<Eigen::Index>(h_device_nT.cols(), static_cast<Eigen::Index>(t_s.size()));
  if (n == 0) return s;
  const Eigen::Vector3d mean = h_device_nT.leftCols(n).rowwise().mean();
  std::vector<double> measured, centered, model;
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Vector3d r, b;
    environment.evaluate(t_s[static_cast<std::size_t>(k)], r, b);
    measured.push_back(h_device_nT.col(k).norm());
    centered.push_back((h_device_nT.col(k) - mean).norm());
    model.push_back(b.norm());
  }
  const Eigen::Vector3d offset = magnitude_matching_offset(h_device_nT.leftCols(n), model);
  std::vector<double> offset_removed;
  for (Eigen::Index k = 0; k < n; ++k) offset_removed.push_back((h_device_nT.col(k) - offset).norm());
  s.measured_median_nT = median_of(measured);
  s.model_median_nT = median_of(model);
  if (s.model_median_nT > 0) {
    s.ratio = s.measured_median_nT / s.model_median_nT;
    s.centered_ratio = median_of(centered) / s.model_median_nT;
    s.offset_ratio = median_of(offset_removed) / s.model_median_nT;
  }
  return s;
}

std::optional<std::string> field_scale_warning(const FieldScale& s, const std::string& source) {
  const auto inside = [](double r) { return r >= kLow && r <= kHigh; };
  if (!(s.ratio > 0.1 && s.ratio < 10.0) || inside(s.ratio) || inside(s.centered_ratio) || inside(s.offset_ratio))
    return std::nullopt;
  return fmt::format(
      "{}: the measured field magnitude is {:.2f} times IGRF's along the orbit (median {:.0f} nT "
      "against {:.0f} nT): a scale error of the data by a factor {:.2f} is likely (check the unit, "
      "--units, and the magnetometer's calibration)",
      source, s.ratio, s.measured_median_nT, s.model_median_nT, s.ratio);
}

}  // namespace magrec
