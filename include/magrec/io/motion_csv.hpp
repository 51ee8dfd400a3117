// motion.csv (docs/design.md §4.4): the reconstructed motion at every measurement time, and
// motion-grid.csv: the same motion on a uniform time grid (`magrec fit --step`).
//
// Columns: time, q0..q3 (B -> TEME, scalar first), omega1..omega3 (deg/s, body frame B), psi,
// theta, phi (deg, 3-1-3 Euler angles of B relative to the orbit frame Z), delta (deg, angle
// between the field and the dipole; empty when the dipole is zero), h1_model..h3_model (nT, device
// frame D, bias included), res1..res3 (nT, measured − model), then q_gcrf0..q_gcrf3 (B -> GCRF,
// scalar first: Y_gcrf = C(q) x_body, frames/teme_gcrf.hpp) and q_lvlh0..q_lvlh3 (B -> LVLH,
// frames/orbit_frame.hpp). motion-grid.csv has the same columns without h*_model and res*.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magrec/core/error.hpp"
#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/frames/rotations.hpp"
#include "magrec/io/aem.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {

struct MotionRecord {
  UtcInstant time;
  Quaternion4 q_body_to_teme;
  Quaternion4 q_body_to_gcrf;  // = matrix_to_quaternion(R_teme→gcrf C(q_body_to_teme)), q0 >= 0
  Quaternion4 q_body_to_lvlh;  // = matrix_to_quaternion(M_lvlh→temeᵀ C(q_body_to_teme)), q0 >= 0
  Eigen::Vector3d omega_body_rad_s;
  Eigen::Vector3d euler313_rad;       // ψ, θ, φ of B relative to Z
  double delta_rad = 0.0;             // NaN when p = 0
  Eigen::Vector3d h_model_device_nT;  // A h° + Δ (NaN on a grid: no measurement there)
  Eigen::Vector3d residual_nT;        // measured − model (NaN on a grid)
};

// The fitted motion with the orbit frame at every measurement time of `model`; `states` are the
// fitted states there (model.propagate() of the solution, integrated once by the caller).
std::vector<MotionRecord> reconstruct_motion(const SessionEnvironment& environment, const MeasurementModel& model,
                                             const std::vector<RotationalState>& states, const FitResult& result);

// The fitted motion at t1 + k step_s, k = 0, 1, ... while ≤ `end_s` (seconds since t1, normally
// the last measurement), from the integrator's dense output (a MeasurementModel on the grid
// times with `options`, the fit's integrator options). At a grid time that is also a measurement
// time the state equals reconstruct_motion's to ~1e-12 (same step sequence and interpolant).
// h_model_device_nT and residual_nT are NaN. Throws InputError when step_s is not positive and
// finite or gives more than 10^7 points.
std::vector<MotionRecord> reconstruct_motion_on_grid(std::shared_ptr<const SessionEnvironment> environment,
                                                     const FitResult& result, double step_s, double end_s,
                                                     const IntegratorOptions& options);

// The fitted motion at any times (seconds since t1, strictly increasing, within [0, span of the
// environment]) from the integrator's dense output, as on the grid above (the Python module's
// attitude_at). h_model_device_nT and residual_nT are NaN. Throws InputError naming `where` for
// times that are not finite, not increasing or outside the session.
std::vector<MotionRecord> reconstruct_motion_at(std::shared_ptr<const SessionEnvironment> environment,
                                                const FitResult& result, const std::vector<double>& times_s,
                                                const IntegratorOptions& options, const InputLocation& where);

// The CSV text; `measurement_columns` false drops h*_model and res* (motion-grid.csv).
std::string format_motion_csv(const std::vector<MotionRecord>& records, bool measurement_columns = true);
// The same text written to `path` atomically (core/atomic_file.hpp), 1 MB at a time: a table of
// 200 000 rows (~180 MB) is never held whole. Throws InputError naming `path` on a write error.
void write_motion_csv(const std::string& path, const std::vector<MotionRecord>& records,
                      bool measurement_columns = true);

// The AEM export of the records: the attitude relative to `frame` (TEME or GCRF), the body
// angular velocity (the same for both frames to ~1e-11 rad/s: TEME turns relative to GCRF only by
// precession and nutation), object name and id from the TLE.
AemExport aem_export(const std::vector<MotionRecord>& records, AemReferenceFrame frame, const Tle& tle);

}  // namespace magrec
