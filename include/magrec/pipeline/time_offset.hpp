// The time-tag offset between the magnetometer and the orbit (`--estimate-time-offset`): onboard
// clocks drift, and a measurement tagged t was taken at t + δt. The attitude is reconstructed from
// the measurements' own sequence, so δt shows only through the pairing of each sample with the
// orbit and the field: the fit at δt uses an environment (SGP4 + IGRF) whose epoch is the first
// tag + δt, with the measurements at the same offsets from it.
//
// δt is estimated by its profile: Φ_min(δt), each point a full local fit (every other parameter
// refitted, warm-started), minimised by parabolic steps; σ_δt = σ √(2 / Φ''), the width at which
// the profile rises by σ² — in the linear regime the marginal σ of δt with every other parameter
// free. The other parameters' σ's are those of the fit at δ̂t, i.e. conditional on δt.
//
// Units: s, nT.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/reconstruct.hpp"
#include "magrec/pipeline/session.hpp"

namespace magrec {

struct SessionFitOptions;

struct TimeOffsetEstimate {
  double value_s = 0.0;                            // δt: true time = tag + δt
  double sigma_s = 0.0;                            // from the profile's curvature (NaN when it has none)
  double sigma_at_zero_nT = 0.0;                   // the fit's σ without the offset
  int fits = 0;                                    // local fits spent on the profile
  std::vector<std::pair<double, double>> profile;  // (δt [s], Φ_min [nT²]) evaluated, in order
  std::string warning;                             // set when the profile did not settle or has no curvature
};

// The session's environment with its epoch moved by `offset_s` (same orbit, field and options).
std::shared_ptr<SessionEnvironment> shifted_environment(const Session& session, const SessionFitOptions& options,
                                                        double offset_s);

// Estimates δt from `rec` (a reconstruction at δt = 0 on `session`) and replaces its fit, model
// and diagnostics by the fit at δ̂t; `environment` receives the shifted environment. The fits keep
// the calibration mode `rec` chose, its samples and the options' fit settings.
TimeOffsetEstimate estimate_time_offset(const Session& session, const SessionFitOptions& options,
                                        const ReconstructOptions& reconstruct_options, Reconstruction& rec,
                                        std::shared_ptr<const SessionEnvironment>& environment);

}  // namespace magrec
