// SessionCase: the description of a synthetic measurement session, what `magrec simulate` makes
// readings from. Its file form, CASE.toml, is read by io/case_toml.hpp (keys there and in
// docs/cli.md).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

struct SessionCase {
  std::string tle_text;    // the element set(s), as text
  std::string tle_source;  // where they came from, for messages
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
  RotationalState initial;  // at t1
  double sigma_nT = 0.0;
  Eigen::Vector3d bias_nT = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_drift_nT_s = Eigen::Vector3d::Zero();  // Δ' [nT/s]
  Eigen::Matrix3d calibration = Eigen::Matrix3d::Identity();  // S (dimensionless), device frame
  double outlier_fraction = 0.0;  // share of samples given a gross error (20 σ, or 20 000 nT if σ = 0)
};

}  // namespace magrec
