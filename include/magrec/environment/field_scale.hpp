// A likely scale error of the measurements, named from the ratio of the measured field magnitude
// to IGRF's along the orbit: a warning (not an error) when the median ratio is outside
// [0.8, 1.25] but not a unit error (those, factors ~1e-9 .. 1e3, are refused by `magrec fit`).
// A constant offset (hard iron, estimated by the fit as the bias) also changes |h|, so the ratio
// is judged on the data raw, with their mean removed, and with the offset c that best matches
// |h − c| to |B_IGRF| removed: only when all three are off is a scale error likely. (The mean alone
// is not enough for a spinner: its samples circle the spin axis, so the mean also removes the
// field along that axis, and an exact sensor read 0.64 on SUCHAI-3-like data.)
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magrec/environment/session_environment.hpp"

namespace magrec {

struct FieldScale {
  double ratio = 1.0;           // median |h| / median |B_IGRF|
  double centered_ratio = 1.0;  // the same with the mean of h removed
  double offset_ratio = 1.0;    // the same with the best-matching offset removed (see above)
  double measured_median_nT = 0.0, model_median_nT = 0.0;
};

// `h_device_nT` at `t_s` (seconds since the environment's t1), nT.
FieldScale measure_field_scale(const Eigen::Matrix3Xd& h_device_nT, const SessionEnvironment& environment,
                               const std::vector<double>& t_s);
// The warning for a likely scale error (all three ratios outside [0.8, 1.25], raw ratio in (0.1, 10)),
// naming the factor; nullopt otherwise.
std::optional<std::string> field_scale_warning(const FieldScale& scale, const std::string& source);

}  // namespace magrec
