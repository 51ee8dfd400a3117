// Sampling times and noisy readings of a synthetic session (deterministic for a seed).
#include "magrec/simulate/simulate_session.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/field/igrf.hpp"

namespace magrec {
namespace {
constexpr double kSegment_s = 600.0;  // sampling-step segments
}

std::vector<double> session_sample_times(const SessionCase& c) {
  std::mt19937_64 rng(c.seed);
  std::uniform_int_distribution<std::size_t> pick_step(0, c.steps_s.size() - 1);
  std::vector<double> t;
  long segment = -1;
  double step = c.steps_s.front();
  // Times are built as segment start + k·step so that they do not accumulate rounding.
  double segment_start = 0.0;
  long k = 0;
  for (double now = 0.0; now <= c.span_s + 1e-9;) {
    t.push_back(now);
    const long seg = static_cast<long>(std::floor(now / kSegment_s));
    if (seg != segment) {
      segment = seg;
      step = c.steps_s[pick_step(rng)];
      segment_start = now;
      k = 0;
    }
    now = segment_start + static_cast<double>(++k) * step;
  }
  // Telemetry gaps, each 1-4 % of the span, inside the session (never at the ends).
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int g = 0; g < c.gaps; ++g) {
    const double length = (0.01 + 0.03 * unit(rng)) * c.span_s;
    const double start = 0.05 * c.span_s + unit(rng) * (0.9 * c.span_s - length);
    std::erase_if(t, [&](double x) { return x >= start && x < start + length; });
  }
  if (c.n_samples) {
    const auto n = static_cast<std::size_t>(*c.n_samples);
    if (n > t.size())
      throw InputError(
          InputLocation{"", 0, "session.N"},
          fmt::format("N = {} but the steps and gaps give only {} samples over {} min", n, t.size(), c.span_s / 60.0));
    // Keep the first and the last; choose the rest by a partial Fisher-Yates shuffle.
    std::vector<std::size_t> interior(t.size() - 2);
    for (std::size_t i = 0; i < interior.size(); ++i) interior[i] = i + 1;
    for (std::size_t i = 0; i + 2 < n; ++i) {
      std::uniform_int_distribution<std::size_t> j(i, interior.size() - 1);
      std::swap(interior[i], interior[j(rng)]);
    }
    interior.resize(n - 2);
    std::sort(interior.begin(), interior.end());
    std::vector<double> kept = {t.front()};
    for (std::size_t i : interior) kept.push_back(t[i]);
    kept.push_back(t.back());
    t = std::move(kept);
  }
  if (t.size() < 2) throw InputError(InputLocation{"", 0, "session"}, "the session has fewer than 2 samples");
  return t;
}

SimulatedSession simulate_session(const SessionCase& c, const MeasurementModel& model) {
  SimulatedSession s;
  s.t_s = model.times_s();
  const UtcInstant t1 = model.environment().t1();
  for (double t : s.t_s) s.time.push_back(t1.plus_seconds(t));
  model.predict(c.initial, c.truth, s.h_model_device_nT, nullptr, &s.states);

  // A separate stream from the sampling one, so that changing the noise keeps the times.
  std::mt19937_64 rng(c.noise_seed.value_or(c.seed) ^ 0x9E3779B97F4A7C15ULL);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const auto n = static_cast<Eigen::Index>(s.t_s.size());
  s.h_device_nT.resize(3, n);
  const bool calibrated = c.calibration != Eigen::Matrix3d::Identity();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d sensed = calibrated ? Eigen::Vector3d(c.calibration * s.h_model_device_nT.col(i))
                                              : Eigen::Vector3d(s.h_model_device_nT.col(i));
    const double t = s.t_s[static_cast<std::size_t>(i)];
    for (int k = 0; k < 3; ++k)
      s.h_device_nT(k, i) = sensed[k] + c.bias_nT[k] + c.bias_drift_nT_s[k] * t + c.sigma_nT * gauss(rng);
  }

  s.outlier.assign(s.t_s.size(), false);
  const auto outliers = static_cast<std::size_t>(std::floor(c.outlier_fraction * static_cast<double>(n)));
  const double size_nT = c.sigma_nT > 0.0 ? 20.0 * c.sigma_nT : 20000.0;
  std::uniform_int_distribution<std::size_t> pick(0, s.t_s.size() - 1);
  std::bernoulli_distribution sign;
  for (std::size_t done = 0; done < outliers;) {
    const std::size_t i = pick(rng);
    if (s.outlier[i]) continue;
    s.outlier[i] = true;
    ++done;
    for (int k = 0; k < 3; ++k) s.h_device_nT(k, static_cast<Eigen::Index>(i)) += sign(rng) ? size_nT : -size_nT;
  }
  return s;
}

SimulatedCase simulate_case(const SessionCase& c) {
  const std::vector<Tle> sets = parse_tle_text(c.tle_text, c.tle_source);
  const std::vector<double> times = session_sample_times(c);
  const UtcInstant middle = c.t1.plus_seconds(0.5 * times.back());
  SimulatedCase out;
  out.tle = nearest_tle(sets, middle);
  check_tle_epoch_near(out.tle, middle);
  auto environment =
      std::make_shared<SessionEnvironment>(Sgp4(out.tle), IgrfModel::igrf14(), c.t1, std::max(times.back(), 1.0));
  const MeasurementModel model(environment, times);
  out.session = simulate_session(c, model);
  return out;
}

}  // namespace magrec
