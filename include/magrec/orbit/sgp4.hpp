// SGP4/SDP4: the analytical orbit propagator that goes with two-line element sets.
//
// Written for magrec from the published algorithm: Hoots & Roehrich 1980, Spacetrack Report #3
// (STR#3), as revised by Vallado, Crawford, Hujsak & Kelso 2006, "Revisiting Spacetrack Report
// #3", AIAA 2006-6753. Near-earth orbits (period < 225 min) use SGP4 with its drag terms; deep-space
// orbits use SDP4 with the lunar-solar secular and long-period terms and, for 12-hour and 24-hour
// orbits, the resonance integrator.
//
// Output frame and units: TEME (true equator, mean equinox of date), position in km, velocity in
// km/s. Time is given as minutes since the TLE epoch or as a UTC instant (UT1 = UTC, as TLEs assume).
//
// An Sgp4 object is immutable after construction: propagate() is const and may be called from
// several threads at once. The deep-space resonance integrator, which the reference code keeps as
// mutable state between calls, is re-run from the epoch in fixed 720-minute steps on every call;
// because the steps are the same, the result is identical to the stateful version.
#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>

#include "magrec/core/error.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

// Earth gravity constants used by SGP4. TLEs are fitted with WGS-72, which is the default.
//   kWgs72Old: STR#3 constants (xke given directly), kWgs72: WGS-72 with xke derived from μ and
//   the radius, kWgs84: WGS-84 μ, radius and zonal harmonics.
enum class GravityModel { kWgs72Old, kWgs72, kWgs84 };

// kImproved ('i', default): Vallado 2006 improvements. kAfspc ('a'): reproduce the AFSPC
// operational code (older sidereal-time formula at epoch and its node quadrant handling in the
// Lyddane modification).
enum class OpsMode { kImproved, kAfspc };

// Position and velocity in TEME.
struct TemeState {
  Eigen::Vector3d r_km = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_km_s = Eigen::Vector3d::Zero();
};

// The six SGP4 error conditions (Vallado et al. 2006). Code 5 is defined for completeness but
// never raised: since 2006 a sub-orbital element set is propagated until it actually decays (6).
enum Sgp4ErrorCode : int {
  kSgp4MeanEccentricity = 1,       // mean eccentricity outside [-0.001, 1)
  kSgp4NegativeMeanMotion = 2,     // mean motion <= 0
  kSgp4PerturbedEccentricity = 3,  // eccentricity after lunar-solar periodics outside [0, 1]
  kSgp4NegativeSemiLatusRectum = 4,
  kSgp4SubOrbitalEpoch = 5,  // not raised (see above)
  kSgp4Decayed = 6,          // osculating radius below one Earth radius
};

// A propagation that cannot be carried out. code() is one of Sgp4ErrorCode.
class Sgp4Error : public NumericalError {
 public:
  Sgp4Error(int code, double minutes_since_epoch, const std::string& what)
      : NumericalError(what), code_(code), minutes_since_epoch_(minutes_since_epoch) {}
  int code() const noexcept { return code_; }
  double minutes_since_epoch() const noexcept { return minutes_since_epoch_; }

 private:
  int code_;
  double minutes_since_epoch_;
};

namespace sgp4_detail {
struct Model;  // the initialised coefficients (src/orbit/sgp4_internal.hpp)
}

class Sgp4 {
 public:
  // About 1900 years: beyond the range of UtcInstant, and a bound on the resonance integrator's
  // work (it steps 720 minutes at a time from the epoch).
  static constexpr double kMaxMinutesFromEpoch = 1.0e9;

  // Initialises the propagator from the mean elements of `tle`. Throws Sgp4Error when the
  // elements cannot be propagated even at the epoch (the reference code's call at t = 0), and
  // InputError when an element is not a finite number (possible only for a hand-built Tle).
  explicit Sgp4(const Tle& tle, GravityModel gravity = GravityModel::kWgs72, OpsMode mode = OpsMode::kImproved);

  // TEME state `minutes_since_epoch` minutes after (negative: before) the TLE epoch.
  // Throws Sgp4Error (with the code and the time) when the model fails at that time, and
  // InputError for a time that is not finite or more than kMaxMinutesFromEpoch from the epoch.
  TemeState propagate_minutes(double minutes_since_epoch) const;
  // TEME state at a UTC instant: minutes = (t - epoch) / 60 s.
  TemeState propagate(const UtcInstant& t) const;

  const Tle& tle() const noexcept { return tle_; }
  // True for SDP4 (orbital period >= 225 min).
  bool deep_space() const noexcept;
  GravityModel gravity() const noexcept { return gravity_; }
  OpsMode mode() const noexcept { return mode_; }

 private:
  Tle tle_;
  GravityModel gravity_;
  OpsMode mode_;
  std::shared_ptr<const sgp4_detail::Model> model_;
};

}  // namespace magrec
