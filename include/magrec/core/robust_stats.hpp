// Robust statistics used across the estimator: the median (the upper of the two middle elements
// for an even count, as every caller has always used it) and the constants that turn medians into
// the standard deviation of Gaussian noise.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace magrec {

// σ of Gaussian noise from the median absolute deviation: 1 / Φ⁻¹(3/4).
inline constexpr double kMadToSigma = 1.482602218505602;
// The median of a χ distribution with 3 degrees of freedom (|r| of a 3-vector of unit Gaussian
// noise): σ per component = median |r_n| / kChi3Median.
inline constexpr double kChi3Median = 1.5382;

// The element that would be at position n/2 in sorted order; 0 for an empty vector.
inline double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace magrec
