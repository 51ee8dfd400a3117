// The bias regressors of a session (issue 14, item 5): the series a real magnetometer's bias
// follows besides a constant — columns of the measurements file (sun-sensor or solar-array
// currents near the sensor), an Earth-shadow indicator (the bias steps at eclipse entry and exit)
// and first-order responses of that indicator (a thermal-like relaxation after each step). Each
// series gets three coefficients (one per device axis), eliminated with the bias in every fit
// (estimate/linear_terms.hpp), so that they cost no search and come with σ's.
//
// Shadow indicator: s(t) = 1 − illumination fraction of the Sun's disc seen from the satellite
// (environment/sun_shadow.hpp: ERFA's Sun, conical shadow of a spherical Earth), so 0 in
// sunlight, 1 in the umbra, between in the penumbra; dimensionless. Response with time constant
// τ: r' = (s − r)/τ, integrated exactly for s linear over sub-steps of at most 1 s where s
// changes (so gaps in the data are bridged with the orbit, not interpolated), from equilibrium
// (r = s) at kResponseHistoryTaus τ before t1: a window that starts soon after a shadow boundary
// carries the relaxation from it (what is forgotten of the state then is at most e^−6 = 0.25 %).
//
// Names: a column's own name; "eclipse"; "eclipse_tau<τ>s" (e.g. eclipse_tau600s).
// Units: s since t1; columns in the file's own unit (coefficients are nT per that unit).
#pragma once

#include <string>
#include <vector>

#include "magrec/estimate/linear_terms.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/pipeline/session.hpp"

namespace magrec {

// One series per requested regressor, one value per sample of the session's window, in the
// order: columns (as named), eclipse, its responses (as the times are given). A regressor
// constant over the window would be the bias itself (a session wholly in sunlight has no eclipse
// step, sun-sensor currents are 0 all through an eclipse): it is left out, with a sentence in
// `warnings` (so that one configuration serves every session of a mission). With the bias drift
// (`bias_drift`), a relaxation response that is a straight line over the window to R² above
// kRelaxationLineR2 is left out likewise: the drift already is that line, and the nearly
// collinear pair (variance inflation 1/(1 − R²) > 33) lets the fit trade their coefficients by
// orders of magnitude (SUCHAI-3, 15:48-16:18, 5 min after an exit with τ = 1800 s: a decay over
// one τ, R² 0.984; relaxation −6.9e5 nT against a drift of −151 nT/s, and a search that lost the
// 365-nT minimum the model contains). A decay over 1.5 τ or a window with the boundary in it is
// below (R² 0.964, 0.75). Throws
// InputError when a column was not read (the session must come from a file read with it as an
// extra column).
inline constexpr double kRelaxationLineR2 = 0.97;
std::vector<BiasRegressor> session_bias_regressors(const Session& session, const BiasRegressorConfig& config,
                                                   double dut1_s, bool bias_drift,
                                                   std::vector<std::string>* warnings = nullptr);

// The shadow indicator s(t1 + t_s) for each of `times_s`.
std::vector<double> shadow_indicator(const Session& session, const std::vector<double>& times_s, double dut1_s);

// How far before t1 a response starts from equilibrium, in units of its τ.
inline constexpr double kResponseHistoryTaus = 6.0;

// The first-order response of the shadow indicator with time constant `tau_s` at the session's
// sample times (as described above; the orbit before t1 from SGP4).
std::vector<double> shadow_response(const Session& session, double tau_s, double dut1_s);

}  // namespace magrec
