// Amplitude spectrum of the measured components on a log grid of rotation rates, and its peaks
// (rad/s, nT; see rate_spectrum.hpp).
#include "magrec/estimate/rate_spectrum.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

#include "magrec/core/error.hpp"
#include "magrec/core/robust_stats.hpp"

namespace magrec {

RateSpectrum rate_spectrum(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_nT, double min_rate,
                           double max_rate, double step) {
  const std::size_t n = times_s.size();
  if (n < 4 || h_nT.cols() != static_cast<Eigen::Index>(n)) throw InputError("rate_spectrum: need >= 4 samples");
  std::vector<double> dt(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) dt[k] = times_s[k + 1] - times_s[k];
  const double dt_median = median_of(std::move(dt));
  max_rate = std::min(max_rate, std::numbers::pi / dt_median);
  RateSpectrum out;
  if (!(min_rate > 0.0) || !(max_rate > min_rate)) return out;
  const double span = times_s.back() - times_s.front();
  for (double rate = min_rate; rate <= max_rate; rate *= step) {
    const double period = 2.0 * std::numbers::pi / rate;
    const double window = std::min(span, 24.0 * period);
    const std::size_t stride = std::max<std::size_t>(1, static_cast<std::size_t>(period / (8.0 * dt_median)));
    // Hann-tapered DFT of the components minus their (tapered) mean: the taper keeps the strong
    // low-rate power from leaking over the whole spectrum (sidelobes fall as 1/f³, not 1/f).
    const double t0 = times_s[0];
    const double width = std::max(window, 1e-9);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    double weight_sum = 0.0;
    for (std::size_t k = 0; k < n && times_s[k] - t0 <= window; k += stride) {
      const double w = std::pow(std::sin(std::numbers::pi * (times_s[k] - t0) / width), 2);
      mean += w * h_nT.col(static_cast<Eigen::Index>(k));
      weight_sum += w;
    }
    if (!(weight_sum > 0.0)) continue;
    mean /= weight_sum;
    std::complex<double> sum[3] = {};
    for (std::size_t k = 0; k < n && times_s[k] - t0 <= window; k += stride) {
      const double w = std::pow(std::sin(std::numbers::pi * (times_s[k] - t0) / width), 2);
      const double phase = -rate * (times_s[k] - t0);
      const std::complex<double> e(w * std::cos(phase), w * std::sin(phase));
      for (int i = 0; i < 3; ++i) sum[i] += (h_nT(i, static_cast<Eigen::Index>(k)) - mean[i]) * e;
    }
    double power = 0.0;
    for (const auto& c : sum) power += std::norm(c);
    const double m = weight_sum;
    out.rate_rad_s.push_back(rate);
    out.amplitude_nT2.push_back(power / (m * m));
  }
  return out;
}

std::vector<RatePeak> rate_spectrum_peaks(const RateSpectrum& s, int count) {
  std::vector<RatePeak> peaks;
  const std::size_t n = s.rate_rad_s.size();
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const double a = s.amplitude_nT2[k - 1], b = s.amplitude_nT2[k], c = s.amplitude_nT2[k + 1];
    if (!(b > a && b >= c)) continue;
    // Parabola through the three points in log rate.
    const double denom = a - 2.0 * b + c;
    const double offset = denom < 0.0 ? 0.5 * (a - c) / denom : 0.0;
    const double log_step = std::log(s.rate_rad_s[k + 1] / s.rate_rad_s[k]);
    peaks.push_back({s.rate_rad_s[k] * std::exp(std::clamp(offset, -0.5, 0.5) * log_step), b});
  }
  std::stable_sort(peaks.begin(), peaks.end(),
                   [](const RatePeak& x, const RatePeak& y) { return x.amplitude_nT2 > y.amplitude_nT2; });
  if (static_cast<int>(peaks.size()) > count) peaks.resize(static_cast<std::size_t>(std::max(count, 0)));
  return peaks;
}

}  // namespace magrec
