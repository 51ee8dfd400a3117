// SessionEnvironment: the orbit (SGP4) and the geomagnetic field (IGRF) along one measurement
// session, computed once and then served to the integrator fast.
//
// At construction SGP4 and IGRF are evaluated on a uniform grid of nodes covering [t1, t1 + span]
// plus a margin; evaluate() then interpolates position and field with an 8-point Lagrange
// polynomial on the nodes around t (error ~ step⁸: with the default 20-s step below 1 mm and
// 1e-4 nT in LEO, far under the 1 m / 0.01 nT the fit needs; see tests/environment).
// Frames: position and field in TEME; the field is IGRF in the Greenwich frame rotated by GMST
// (docs/design.md §2). Units: km, km/s, nT, seconds since t1.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "magrec/environment/environment.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/orbit/sgp4.hpp"

namespace magrec {

struct SessionEnvironmentOptions {
  double node_step_s = 20.0;  // grid spacing of the SGP4/IGRF evaluations
  double dut1_s = 0.0;        // UT1 - UTC for GMST
};

// One direct (not interpolated) evaluation: SGP4 state, field and the Greenwich->TEME matrix.
struct EnvironmentSample {
  Eigen::Vector3d r_teme_km, v_teme_km_s, h_teme_nT;
  Eigen::Matrix3d greenwich_to_teme;
};

class SessionEnvironment final : public Environment {
 public:
  // Throws Sgp4Error if SGP4 fails inside the session, InputError if a date is outside the
  // field model's range or span_s is not positive and finite.
  SessionEnvironment(Sgp4 orbit, const IgrfModel& field, UtcInstant t1, double span_s,
                     SessionEnvironmentOptions options = {});

  UtcInstant t1() const override { return t1_; }
  double span_s() const override { return span_s_; }
  // Interpolated; valid on [-margin, span + margin], margin = 3 node steps.
  void evaluate(double t_s, Eigen::Vector3d& r_teme_km, Eigen::Vector3d& h_teme_nT) const override;

  // Direct SGP4 + IGRF at t1 + t_s (microseconds per call; for outputs and tests).
  EnvironmentSample evaluate_direct(double t_s) const;
  const Sgp4& orbit() const { return orbit_; }
  double node_step_s() const { return step_s_; }
  double dut1_s() const { return dut1_s_; }  // UT1 − UTC used for GMST (and for TEME -> GCRF)

 private:
  Sgp4 orbit_;
  const IgrfModel* field_;
  UtcInstant t1_;
  double span_s_;
  double step_s_;
  double dut1_s_;
  double t_first_node_s_;
  // Node values, 6 per node: r_teme_km (3), h_teme_nT (3).
  std::vector<Eigen::Matrix<double, 6, 1>> nodes_;
};

}  // namespace magrec
