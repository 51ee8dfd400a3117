// SessionCase: the description of a synthetic measurement session (the CASE.toml of
// `magrec simulate`), and its reader.
//
// Keys (all documented in docs/cli.md):
//   [satellite] tle = "..." (inline, 2 or 3 lines) or tle_file = "path" (relative to the TOML file)
//   [session]   t1 = "2013-05-16T20:25:29Z", span_min = 214.4, steps_s = [5.0, 10.0],
//               N = 2098 (optional), gaps = 3 (optional), seed = 1 (optional)
//   [truth]     lambda, mu, gamma, alpha, beta (rad), p1, p2, p3 (seed units),
//               omega_rad_s = [3] (body frame), quaternion = [4] (B -> TEME, scalar first),
//               epsilon (rad/s², optional) with torque_axis = 1|2|3: a constant body torque / I_k
//   [noise]     sigma_nT = 817.0, bias_nT = [3], outlier_fraction = 0.0 (all optional, default 0),
//               seed (optional: the noise alone; default the session seed),
//               bias_drift_nT_s = [3] (optional: the bias grows by Δ' t, t in s since t1)
//   [sensor]    calibration = [[3], [3], [3]] (optional: S, rows; readings S A h° + Δ + Δ' t + noise)
// Invalid values (non-physical λ, μ; zero quaternion; span ≤ 0; ...) are InputErrors naming the key.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

struct SessionCase {
  std::string tle_text;       // the element set(s), as text
  std::string tle_source;     // where they came from, for messages
  UtcInstant t1;
  double span_s = 0.0;
  // Sampling: the session is cut into 10-minute segments, each sampled at a step drawn from
  // steps_s; `gaps` telemetry gaps (each 1-4 % of the span) are then removed; finally, when N is
  // given, the samples are thinned at random to N (first and last kept).
  std::vector<double> steps_s;
  std::optional<int> n_samples;
  int gaps = 0;
  unsigned long long seed = 1;
  // Seed of the noise and outliers alone ([noise] seed); unset: the session's seed. Changing it
  // keeps the sample times and the truth, so Monte-Carlo runs differ only in their noise.
  std::optional<unsigned long long> noise_seed;
  ModelParameters truth;
  RotationalState initial;    // at t1
  double sigma_nT = 0.0;
  Eigen::Vector3d bias_nT = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_drift_nT_s = Eigen::Vector3d::Zero();     // Δ' [nT/s]
  Eigen::Matrix3d calibration = Eigen::Matrix3d::Identity();     // S (dimensionless), device frame
  double outlier_fraction = 0.0;  // share of samples given a gross error (20 σ, or 20 000 nT if σ = 0)
};

// Reads and validates a CASE.toml. Throws InputError (file, line where known, key).
SessionCase read_session_case(const std::string& path);
SessionCase parse_session_case(const std::string& toml_text, const std::string& source, const std::string& base_dir = ".");

}  // namespace magrec
