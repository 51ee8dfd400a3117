// The magnetometer's time-tag offset by the profile of Φ (pipeline/time_offset.hpp).
#include "magrec/pipeline/time_offset.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "magrec/estimate/fit_diagnostics.hpp"
#include "magrec/pipeline/session_fit.hpp"

namespace magrec {
namespace {

// One point of the profile: the fit at δt with its model and environment.
struct OffsetFit {
  double offset_s = 0.0;
  FitResult fit;
  std::unique_ptr<MeasurementModel> model;
  std::shared_ptr<SessionEnvironment> environment;
};

// The search limits: |δt| beyond kMaxOffset_s is not a clock's offset but a wrong session.
constexpr double kMaxOffset_s = 600.0;
constexpr int kMaxSteps = 10;

}  // namespace

std::shared_ptr<SessionEnvironment> shifted_environment(const Session& session, const SessionFitOptions& options,
                                                        double offset_s) {
  const FitConfig& c = options.config;
  SessionEnvironmentOptions env_options;
  env_options.dut1_s = c.dut1_s;
  return std::make_shared<SessionEnvironment>(Sgp4(session.tle(), c.gravity, c.opsmode), session.field(),
                                              session.t1().plus_seconds(offset_s), std::max(session.t_s().back(), 1.0),
                                              env_options);
}

TimeOffsetEstimate estimate_time_offset(const Session& session, const SessionFitOptions& options,
                                        const ReconstructOptions& reconstruct_options, Reconstruction& rec,
                                        std::shared_ptr<const SessionEnvironment>& environment) {
  const std::vector<std::size_t>& used = rec.used;
  std::vector<double> t_s;
  Eigen::Matrix3Xd h(3, static_cast<Eigen::Index>(used.size()));
  for (std::size_t k = 0; k < used.size(); ++k) {
    t_s.push_back(session.t_s()[used[k]]);
    h.col(static_cast<Eigen::Index>(k)) = session.measurements().h_device_nT.col(static_cast<Eigen::Index>(used[k]));
  }
  FitOptions fit_options = reconstruct_options.fit;
  fit_options.calibration = rec.fit.calibration.mode;
  fit_options.bias_regressors = regressors_at(reconstruct_options.bias_regressors, used);
  TimeOffsetEstimate out;
  out.sigma_at_zero_nT = rec.fit.sigma_nT;
  const auto fit_at = [&](double offset_s, const OffsetFit& from) {
    OffsetFit p;
    p.offset_s = offset_s;
    p.environment = shifted_environment(session, options, offset_s);
    p.model = std::make_unique<MeasurementModel>(p.environment, t_s, options.config.integrator);
    p.fit = fit(*p.model, h, InitialGuess{from.fit.initial_state, from.fit.parameters}, fit_options);
    p.fit.calibration.chosen_by = rec.fit.calibration.chosen_by;
    ++out.fits;
    out.profile.emplace_back(offset_s, p.fit.phi_nT2);
    return p;
  };
  OffsetFit best;
  best.fit = rec.fit;
  out.profile.emplace_back(0.0, rec.fit.phi_nT2);
  double step_s = 1.0, curvature = std::numeric_limits<double>::quiet_NaN();
  bool settled = false;
  for (int iteration = 0; iteration < kMaxSteps && !settled; ++iteration) {
    const double centre = best.offset_s, phi_centre = best.fit.phi_nT2;
    OffsetFit minus = fit_at(centre - step_s, best), plus = fit_at(centre + step_s, best);
    const double a = (plus.fit.phi_nT2 + minus.fit.phi_nT2 - 2.0 * phi_centre) / (step_s * step_s);  // Φ''
    const double slope = (plus.fit.phi_nT2 - minus.fit.phi_nT2) / (2.0 * step_s);
    const auto take_lower = [&](OffsetFit& p) {
      if (p.fit.phi_nT2 < best.fit.phi_nT2) best = std::move(p);
    };
    take_lower(minus);
    take_lower(plus);
    if (!(a > 0.0)) {  // no curvature at this scale: widen
      step_s *= 4.0;
      if (step_s > kMaxOffset_s) break;
      continue;
    }
    curvature = a;
    const double sigma_s = best.fit.sigma_nT * std::sqrt(2.0 / a);
    const double move = std::clamp(-slope / a, -4.0 * step_s, 4.0 * step_s);
    const double target = centre + move;
    if (std::abs(target) > kMaxOffset_s) break;
    if (std::abs(move) > 0.05 * sigma_s) {
      OffsetFit next = fit_at(target, best);
      take_lower(next);
    } else if (best.offset_s == centre) {
      settled = std::abs(step_s - sigma_s) < 0.5 * sigma_s;  // the curvature taken at the σ scale
    }
    step_s = std::clamp(sigma_s, 1e-4, kMaxOffset_s / 4.0);
  }
  out.value_s = best.offset_s;
  out.sigma_s = std::isfinite(curvature) ? best.fit.sigma_nT * std::sqrt(2.0 / curvature)
                                         : std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(curvature))
    out.warning = fmt::format(
        "the time-tag offset is not determined: the profile of Phi has no curvature up to +-{:.0f} s", kMaxOffset_s);
  else if (!settled)
    out.warning =
        fmt::format("the time-tag offset's profile did not settle in {} steps (best {:.4g} s)", kMaxSteps, out.value_s);
  if (best.model) {
    rec.fit = std::move(best.fit);
    rec.model = std::move(best.model);
    rec.diagnostics = diagnose_fit(t_s, h, rec.fit, static_cast<int>(rec.rejected.size()), reconstruct_options.policy);
    environment = best.environment;
  }
  return out;
}

}  // namespace magrec
