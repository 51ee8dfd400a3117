// The rotation-rate scale of a session from the spectrum of its measured components.
//
// A body rotating at ω sees an inertial field vector turn about ω at |ω|: the field's magnitude
// is rotation-invariant but the components oscillate at the body rates. The amplitude spectrum
// a(ω) = Σ_i |Σ_n w_n (h_in − mean_i) e^{−iω t_n}|² / (Σ w_n)² (a direct DFT, valid for uneven
// sampling and gaps, with a Hann taper w_n so that strong low-rate power does not leak over the
// spectrum) is computed on a logarithmic grid of angular rates; each rate uses the first ~24
// periods of data (the whole session when shorter) decimated to ≥ 8 samples per period, so the
// cost stays near linear in the number of rates. The strongest local maxima are the candidate
// rate magnitudes. Units: rad/s, s, nT (device frame D; the bias drops out with the mean).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace magrec {

struct RateSpectrum {
  std::vector<double> rate_rad_s;  // increasing, ratio `step` between neighbours
  std::vector<double> amplitude_nT2;
};

struct RatePeak {
  double rate_rad_s = 0.0;
  double amplitude_nT2 = 0.0;
};

// Rates from `min_rate_rad_s` to `max_rate_rad_s` (clamped to the median-step Nyquist rate
// π/Δt), neighbours in the ratio `step`.
RateSpectrum rate_spectrum(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_nT, double min_rate_rad_s,
                           double max_rate_rad_s, double step = 1.02);

// The `count` largest local maxima (refined by a parabola in log rate), strongest first.
std::vector<RatePeak> rate_spectrum_peaks(const RateSpectrum& spectrum, int count);

}  // namespace magrec
