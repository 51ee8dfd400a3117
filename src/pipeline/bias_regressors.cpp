// The series of the bias regressors of a session: file columns, the Earth-shadow indicator and
// its first-order responses (bias_regressors.hpp).
#include "magrec/pipeline/bias_regressors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "magrec/core/error.hpp"
#include "magrec/environment/sun_shadow.hpp"

namespace magrec {

std::vector<double> shadow_indicator(const Session& session, const std::vector<double>& times_s, double dut1_s) {
  std::vector<double> out;
  out.reserve(times_s.size());
  const auto& environment = *session.environment();
  for (double t : times_s) {
    Eigen::Vector3d r_km, h_nT;
    environment.evaluate(t, r_km, h_nT);
    const SunDirection sun = sun_direction(session.t1().plus_seconds(t), dut1_s);
    out.push_back(1.0 - illumination_fraction(r_km, sun.unit_teme * sun.distance_km));
  }
  return out;
}

namespace {

// s at t1 + t_s from SGP4 directly: for times before the session, outside the interpolation table.
double shadow_indicator_direct(const Session& session, double t_s, double dut1_s) {
  const UtcInstant t = session.t1().plus_seconds(t_s);
  const SunDirection sun = sun_direction(t, dut1_s);
  return 1.0 - illumination_fraction(session.environment()->orbit().propagate(t).r_km, sun.unit_teme * sun.distance_km);
}

// r' = (s − r)/τ over [t0, t1] with s linear from s0 to s1 (exact):
// r1 = s1 + (r0 − s0) e^(−h/τ) − (s1 − s0)(τ/h)(1 − e^(−h/τ)).
double relax(double r, double s0, double s1, double h, double tau_s) {
  const double decay = std::exp(-h / tau_s);
  return s1 + (r - s0) * decay - (s1 - s0) * (tau_s / h) * (1.0 - decay);
}

}  // namespace

std::vector<double> shadow_response(const Session& session, double tau_s, double dut1_s) {
  const std::vector<double>& t = session.t_s();
  std::vector<double> out;
  out.reserve(t.size());
  if (t.empty()) return out;
  // The history: from equilibrium kResponseHistoryTaus τ before the first sample, in steps of
  // 10 s where s is the same at both ends (in the sunlight or the umbra: a shadow passage lasts
  // minutes), of 1 s across a boundary.
  constexpr int kCoarse = 10;
  const int coarse_steps = static_cast<int>(std::ceil(kResponseHistoryTaus * tau_s / kCoarse));
  const double t_start = t.front() - kCoarse * coarse_steps;
  double s_prev = shadow_indicator_direct(session, t_start, dut1_s);
  double r = s_prev;
  for (int j = 1; j <= coarse_steps; ++j) {
    const double t_end = t_start + kCoarse * j;
    const double s_end = j == coarse_steps ? shadow_indicator(session, {t.front()}, dut1_s).front()
                                           : shadow_indicator_direct(session, t_end, dut1_s);
    if (s_end == s_prev) {
      r = relax(r, s_prev, s_end, kCoarse, tau_s);
      continue;
    }
    for (int i = 1; i <= kCoarse; ++i) {
      const double s1 = i == kCoarse ? s_end : shadow_indicator_direct(session, t_end - kCoarse + i, dut1_s);
      r = relax(r, s_prev, s1, 1.0, tau_s);
      s_prev = s1;
    }
  }
  out.push_back(r);
  for (std::size_t k = 1; k < t.size(); ++k) {
    const int steps = std::max(1, static_cast<int>(std::ceil(t[k] - t[k - 1] - 1e-9)));
    const double h = (t[k] - t[k - 1]) / steps;
    std::vector<double> sub(static_cast<std::size_t>(steps));
    for (int j = 0; j < steps; ++j) sub[static_cast<std::size_t>(j)] = t[k - 1] + (j + 1) * h;
    sub.back() = t[k];
    for (double s1 : shadow_indicator(session, sub, dut1_s)) {
      r = relax(r, s_prev, s1, h, tau_s);
      s_prev = s1;
    }
    out.push_back(r);
  }
  return out;
}

namespace {

bool constant(const BiasRegressor& r) {
  const auto [lo, hi] = std::minmax_element(r.values.begin(), r.values.end());
  return r.values.empty() || *hi - *lo <= 1e-9 * std::max(1.0, std::abs(*hi));
}

// R² of the least-squares line a + b t through the values (1: the series is a straight line).
double straight_line_r2(const std::vector<double>& t, const std::vector<double>& v) {
  const auto n = static_cast<double>(v.size());
  double mt = 0.0, mv = 0.0;
  for (std::size_t k = 0; k < v.size(); ++k) mt += t[k] / n, mv += v[k] / n;
  double stt = 0.0, stv = 0.0, svv = 0.0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    stt += (t[k] - mt) * (t[k] - mt);
    stv += (t[k] - mt) * (v[k] - mv);
    svv += (v[k] - mv) * (v[k] - mv);
  }
  return stt > 0.0 && svv > 0.0 ? stv * stv / (stt * svv) : 1.0;
}

}  // namespace

std::vector<BiasRegressor> session_bias_regressors(const Session& session, const BiasRegressorConfig& config,
                                                   double dut1_s, bool bias_drift, std::vector<std::string>* warnings) {
  std::vector<BiasRegressor> out;
  const auto keep_if_varying = [&](BiasRegressor r, const char* why) {
    if (!constant(r)) {
      out.push_back(std::move(r));
    } else if (warnings) {
      warnings->push_back(fmt::format("bias regressor '{}' is constant ({:g}) over the session and was left out: {}",
                                      r.name, r.values.empty() ? 0.0 : r.values.front(), why));
    }
  };
  const MeasurementSeries& m = session.measurements();
  for (const std::string& name : config.columns) {
    const auto it = m.extra.find(name);
    if (it == m.extra.end())
      throw InputError(InputLocation{"", 0, "bias regressors"},
                       fmt::format("column '{}' of the measurements was not read (it must be a column of the "
                                   "measurements file, given to --bias-regressors or [bias] regressors)",
                                   name));
    keep_if_varying(BiasRegressor{name, "unit of the column", it->second},
                    "it cannot be told from the constant bias (a column of sun-sensor currents is 0 all through "
                    "an eclipse)");
  }
  const bool eclipse = config.eclipse || !config.eclipse_relax_s.empty();
  if (eclipse) {
    keep_if_varying(BiasRegressor{"eclipse", "1", shadow_indicator(session, session.t_s(), dut1_s)},
                    "the session does not cross the Earth's shadow, so there is no eclipse step to fit");
  }
  for (double tau : config.eclipse_relax_s) {
    BiasRegressor r{fmt::format("eclipse_tau{:g}s", tau), "1", shadow_response(session, tau, dut1_s)};
    const double r2 = r.values.size() > 2 ? straight_line_r2(session.t_s(), r.values) : 1.0;
    if (bias_drift && !constant(r) && r2 > kRelaxationLineR2) {
      if (warnings)
        warnings->push_back(fmt::format(
            "bias regressor '{}' is a straight line in time over the session to R^2 = {:.4f} (a relaxation long after "
            "its shadow boundary, or slower than the window) and was left out: with the bias drift it would be a "
            "nearly collinear pair whose coefficients trade off by orders of magnitude",
            r.name, r2));
      continue;
    }
    keep_if_varying(std::move(r), "the session does not cross the Earth's shadow");
  }
  return out;
}

}  // namespace magrec
