// Environment: what the rotational dynamics needs from the orbit and the geomagnetic field.
//
// At a time `t_s` seconds after the session start t1 it gives the satellite's geocentric position
// and the geomagnetic field vector at that position, both in TEME (the inertial frame I of
// docs/design.md §2). Neither depends on the attitude parameters, so an implementation computes them
// once per session (SessionEnvironment: SGP4 + IGRF, interpolated) or analytically (tests).
// Implementations must be safe to call concurrently from several threads.
#pragma once

#include <Eigen/Core>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

class Environment {
 public:
  virtual ~Environment() = default;
  // The session start; t_s = 0 there.
  virtual UtcInstant t1() const = 0;
  // Evaluation is valid on [0, span_s()] (a small margin beyond is allowed by implementations).
  virtual double span_s() const = 0;
  // Position [km] and field [nT], TEME components, at t1 + t_s.
  virtual void evaluate(double t_s, Eigen::Vector3d& r_teme_km, Eigen::Vector3d& h_teme_nT) const = 0;
};

}  // namespace magrec
