// The measured field magnitude against IGRF's, and the scale-error warning (field_scale.hpp).
#include "magrec/environment/field_scale.hpp"

#include "magrec/core/robust_stats.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace magrec {
namespace {

constexpr double kLow = 0.8, kHigh = 1.25;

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
  s.measured_median_nT = median_of(measured);
  s.model_median_nT = median_of(model);
  if (s.model_median_nT > 0) {
    s.ratio = s.measured_median_nT / s.model_median_nT;
    s.centered_ratio = median_of(centered) / s.model_median_nT;
  }
  return s;
}

std::optional<std::string> field_scale_warning(const FieldScale& s, const std::string& source) {
  const auto inside = [](double r) { return r >= kLow && r <= kHigh; };
  if (!(s.ratio > 0.1 && s.ratio < 10.0) || inside(s.ratio) || inside(s.centered_ratio)) return std::nullopt;
  return fmt::format(
      "{}: the measured field magnitude is {:.2f} times IGRF's along the orbit (median {:.0f} nT "
      "against {:.0f} nT): a scale error of the data by a factor {:.2f} is likely (check the unit, "
      "--units, and the magnetometer's calibration)",
      source, s.ratio, s.measured_median_nT, s.model_median_nT, s.ratio);
}

}  // namespace magrec
