// CASE.toml, the input of `magrec simulate`: a synthetic session (simulate/session_case.hpp) and,
// for `--mission`, the [mission] table of K sessions of one satellite (simulate/mission.hpp).
//
// Keys (all documented in docs/cli.md):
//   [satellite] tle = "..." (inline, 2 or 3 lines) or tle_file = "path" (relative to the TOML file)
//   [session]   t1 = "2013-05-16T20:25:29Z", span_min = 214.4, steps_s = [5.0, 10.0],
//               N = 2098 (optional), gaps = 3 (optional), seed = 1 (optional)
//   [truth]     lambda, mu, gamma, alpha, beta (rad), p1, p2, p3 (seed units),
//               omega_rad_s = [3] (body frame), quaternion = [4] (B -> TEME, scalar first),
//               epsilon (rad/s², optional) with torque_axis = 1|2|3: a constant body torque / I_k
//               (epsilon_rate, rad/s³, optional: its rate of change, a torque ramp)
//   [noise]     sigma_nT = 817.0, bias_nT = [3], outlier_fraction = 0.0 (all optional, default 0),
//               seed (optional: the noise alone; default the session seed),
//               bias_drift_nT_s = [3] (optional: the bias grows by Δ' t, t in s since t1)
//   [sensor]    calibration = [[3], [3], [3]] (optional: S, rows; readings S A h° + Δ + Δ' t + noise)
// Invalid values (non-physical λ, μ; zero quaternion; span ≤ 0; ...) are InputErrors naming the key.
#pragma once

#include <string>

#include "magrec/simulate/mission.hpp"
#include "magrec/simulate/session_case.hpp"

namespace magrec {

// Reads and validates a CASE.toml. Throws InputError (file, line where known, key).
SessionCase read_session_case(const std::string& path);
SessionCase parse_session_case(const std::string& toml_text, const std::string& source,
                               const std::string& base_dir = ".");

// Reads a CASE.toml with an optional [mission] table (its keys in docs/cli.md, "A simulated
// mission"). Throws InputError (file, line, key).
MissionCase read_mission_case(const std::string& path);
MissionCase parse_mission_case(const std::string& toml_text, const std::string& source,
                               const std::string& base_dir = ".");

}  // namespace magrec
