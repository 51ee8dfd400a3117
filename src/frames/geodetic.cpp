// WGS-84 geodetic <-> Greenwich Cartesian (km) <-> geocentric spherical, and the tilt between the
// local geodetic and geocentric north/east/down frames. See geodetic.hpp.
#include "magrec/frames/geodetic.hpp"

#include <cmath>

#include "magrec/core/error.hpp"

namespace magrec {
namespace {
using wgs84::kFirstEccentricitySquared;
using wgs84::kSemiMajorAxis_km;

// Prime-vertical radius of curvature N(φ) [km].
double prime_vertical_radius_km(double sin_lat) {
  return kSemiMajorAxis_km / std::sqrt(1.0 - kFirstEccentricitySquared * sin_lat * sin_lat);
}

// Distance from the polar axis and height above the equatorial plane of a geodetic point [km].
struct MeridianPosition {
  double rho_km;
  double z_km;
};
MeridianPosition meridian_position(const GeodeticPoint& p) {
  const double s = std::sin(p.latitude_rad);
  const double c = std::cos(p.latitude_rad);
  const double n = prime_vertical_radius_km(s);
  return {(n + p.height_km) * c, (n * (1.0 - kFirstEccentricitySquared) + p.height_km) * s};
}
}  // namespace

Eigen::Vector3d LocalFrameTilt::geocentric_to_geodetic(const Eigen::Vector3d& ned) const {
  return {cos_delta * ned.x() + sin_delta * ned.z(), ned.y(), -sin_delta * ned.x() + cos_delta * ned.z()};
}

Eigen::Vector3d LocalFrameTilt::geodetic_to_geocentric(const Eigen::Vector3d& ned) const {
  return {cos_delta * ned.x() - sin_delta * ned.z(), ned.y(), sin_delta * ned.x() + cos_delta * ned.z()};
}

Eigen::Vector3d geodetic_to_greenwich_km(const GeodeticPoint& p) {
  const MeridianPosition m = meridian_position(p);
  return {m.rho_km * std::cos(p.longitude_rad), m.rho_km * std::sin(p.longitude_rad), m.z_km};
}

GeodeticPoint greenwich_to_geodetic(const Eigen::Vector3d& r_km) {
  if (!r_km.allFinite()) throw InputError("geodetic conversion: position is not finite");
  if (r_km.norm() < 100.0) throw InputError("geodetic conversion: position within 100 km of the Earth's centre");
  // Vermeille (2002), J. Geodesy 76:451-454, closed form.
  const double a2 = kSemiMajorAxis_km * kSemiMajorAxis_km;
  const double e2 = kFirstEccentricitySquared;
  const double e4 = e2 * e2;
  const double rho = std::hypot(r_km.x(), r_km.y());
  const double z = r_km.z();
  const double p = rho * rho / a2;
  const double q = (1.0 - e2) * z * z / a2;
  const double r = (p + q - e4) / 6.0;
  const double s = e4 * p * q / (4.0 * r * r * r);
  const double t = std::cbrt(1.0 + s + std::sqrt(s * (2.0 + s)));
  const double u = r * (1.0 + t + 1.0 / t);
  const double v = std::sqrt(u * u + e4 * q);
  const double w = e2 * (u + v - q) / (2.0 * v);
  const double k = std::sqrt(u + v + w * w) - w;
  const double d = k * rho / (k + e2);
  const double dz = std::hypot(d, z);
  GeodeticPoint g;
  g.latitude_rad = 2.0 * std::atan2(z, d + dz);
  g.longitude_rad = rho > 0.0 ? std::atan2(r_km.y(), r_km.x()) : 0.0;
  g.height_km = (k + e2 - 1.0) / k * dz;
  return g;
}

GeocentricSpherical geodetic_to_geocentric(const GeodeticPoint& p) {
  const MeridianPosition m = meridian_position(p);
  return {std::hypot(m.rho_km, m.z_km), std::atan2(m.rho_km, m.z_km), p.longitude_rad};
}

GeocentricSpherical greenwich_to_spherical(const Eigen::Vector3d& r_km) {
  const double rho = std::hypot(r_km.x(), r_km.y());
  return {r_km.norm(), std::atan2(rho, r_km.z()), rho > 0.0 ? std::atan2(r_km.y(), r_km.x()) : 0.0};
}

Eigen::Vector3d spherical_to_greenwich_km(const GeocentricSpherical& s) {
  const double st = std::sin(s.colatitude_rad);
  return {s.radius_km * st * std::cos(s.longitude_rad), s.radius_km * st * std::sin(s.longitude_rad),
          s.radius_km * std::cos(s.colatitude_rad)};
}

LocalFrameTilt local_frame_tilt(const GeodeticPoint& p) {
  const double s = std::sin(p.latitude_rad);
  const double c = std::cos(p.latitude_rad);
  const MeridianPosition m = meridian_position(p);
  const double r = std::hypot(m.rho_km, m.z_km);
  const double n = prime_vertical_radius_km(s);
  return {(m.rho_km * c + m.z_km * s) / r, n * kFirstEccentricitySquared * s * c / r};
}

}  // namespace magrec
