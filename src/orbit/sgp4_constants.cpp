// Earth gravity constants for SGP4 (km, km³/s², unnormalised zonal harmonics), and the wording of
// the SGP4 error conditions.
//
// Values: STR#3 (WGS-72 "old": xke given to 10 digits), WGS-72 and WGS-84 as tabulated in
// Vallado et al. 2006, AIAA 2006-6753, §"Gravitational constants".
#include <cmath>
#include <sstream>

#include "orbit/sgp4_internal.hpp"

namespace magrec::sgp4_detail {

GravityConstants gravity_constants(GravityModel model) {
  GravityConstants c;
  switch (model) {
    case GravityModel::kWgs72Old:
      c.mu_km3_s2 = 398600.79964;
      c.radius_km = 6378.135;
      c.xke = 0.0743669161;  // STR#3 value of k_e
      c.j2 = 0.001082616;
      c.j3 = -0.00000253881;
      c.j4 = -0.00000165597;
      break;
    case GravityModel::kWgs72:
      c.mu_km3_s2 = 398600.8;
      c.radius_km = 6378.135;
      c.j2 = 0.001082616;
      c.j3 = -0.00000253881;
      c.j4 = -0.00000165597;
      break;
    case GravityModel::kWgs84:
      c.mu_km3_s2 = 398600.5;
      c.radius_km = 6378.137;
      c.j2 = 0.00108262998905;
      c.j3 = -0.00000253215306;
      c.j4 = -0.00000161098761;
      break;
  }
  if (model != GravityModel::kWgs72Old) {
    // k_e = 60 / sqrt(aE³ / μ): sqrt(μ) in Earth radii^1.5 per minute.
    c.xke = 60.0 / std::sqrt(c.radius_km * c.radius_km * c.radius_km / c.mu_km3_s2);
  }
  c.minutes_per_unit = 1.0 / c.xke;
  c.j3_over_j2 = c.j3 / c.j2;
  return c;
}

std::string describe_error(int code, double offending_value) {
  std::ostringstream out;
  out.precision(6);
  out << std::fixed;
  switch (code) {
    case kSgp4MeanEccentricity:
      out << "mean eccentricity " << offending_value << " not within range -0.001 <= e < 1";
      break;
    case kSgp4NegativeMeanMotion:
      out << "mean motion " << offending_value << " rad/min is not positive";
      break;
    case kSgp4PerturbedEccentricity:
      out << "perturbed eccentricity " << offending_value << " not within range 0 <= e <= 1";
      break;
    case kSgp4NegativeSemiLatusRectum:
      out << "semi-latus rectum " << offending_value << " Earth radii is less than zero";
      break;
    case kSgp4SubOrbitalEpoch:
      out << "epoch elements are sub-orbital";
      break;
    case kSgp4Decayed:
      out << "radius " << offending_value << " Earth radii is less than 1: the satellite has decayed";
      break;
    default:
      out << "unknown SGP4 error";
      break;
  }
  return out.str();
}

}  // namespace magrec::sgp4_detail
