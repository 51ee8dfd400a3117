// Synthetic sessions with known truth: the measurement times of a SessionCase, the true motion and
// the noisy magnetometer readings h = S A h°(t_n) + Δ + Δ' t_n + noise (docs/design.md §3; S = I and
// Δ' = 0 unless the case gives a sensor calibration and a bias drift), deterministic for a seed.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/session_case.hpp"

namespace magrec {

struct SimulatedSession {
  std::vector<UtcInstant> time;
  std::vector<double> t_s;              // seconds since t1
  Eigen::Matrix3Xd h_device_nT;         // the simulated readings (D, nT)
  Eigen::Matrix3Xd h_model_device_nT;   // noise-free A h° (no calibration, no bias)
  std::vector<RotationalState> states;  // true state at each time
  std::vector<bool> outlier;            // which samples received a gross error
};

// The sampling times of a case, in seconds since t1 (sorted, first 0).
std::vector<double> session_sample_times(const SessionCase& c);

// Integrates the truth with `model` (built on the case's environment and session_sample_times())
// and adds bias, Gaussian noise and outliers from the case's seed.
SimulatedSession simulate_session(const SessionCase& c, const MeasurementModel& model);

// A case simulated as `magrec simulate` makes it (the CLI and the Python module call this): the
// element set of the case nearest the middle of the session (an InputError beyond 30 days, as
// `fit` would refuse it), SGP4 with its default constants, the bundled IGRF-14.
struct SimulatedCase {
  Tle tle;  // the element set used
  SimulatedSession session;
};
SimulatedCase simulate_case(const SessionCase& c);

}  // namespace magrec
