// WGS-84 geodetic coordinates and their relation to the Earth-fixed (Greenwich) Cartesian frame
// and to geocentric spherical coordinates.
//
// Frames and units: Greenwich Cartesian (x towards lon 0 on the equator, z to the north pole),
// kilometres; angles in radians; heights in kilometres above the WGS-84 ellipsoid
// (a = 6378.137 km, f = 1/298.257223563). Geocentric spherical coordinates are (r km,
// colatitude rad in [0, π], east longitude rad). Everything is exact at the poles: no function
// divides by the distance from the polar axis.
//
// The local frames at a point: geodetic north/east/down (down along the ellipsoid normal) and
// geocentric north/east/down (north = -θ̂, east = φ̂, down = -r̂). They differ by a rotation about
// the common east axis by δ = geodetic latitude - geocentric latitude (δ > 0 in the northern
// hemisphere, |δ| < 0.2°), see LocalFrameTilt.
#pragma once

#include <Eigen/Core>

namespace magrec {

namespace wgs84 {
inline constexpr double kSemiMajorAxis_km = 6378.137;
inline constexpr double kFlattening = 1.0 / 298.257223563;
inline constexpr double kSemiMinorAxis_km = kSemiMajorAxis_km * (1.0 - kFlattening);
inline constexpr double kFirstEccentricitySquared = kFlattening * (2.0 - kFlattening);
}  // namespace wgs84

// A point given by WGS-84 geodetic latitude [-π/2, π/2], east longitude and height.
struct GeodeticPoint {
  double latitude_rad = 0.0;
  double longitude_rad = 0.0;
  double height_km = 0.0;
};

// A point in geocentric spherical coordinates.
struct GeocentricSpherical {
  double radius_km = 0.0;
  double colatitude_rad = 0.0;  // 0 at the north pole, π at the south pole
  double longitude_rad = 0.0;   // east
};

// Rotation about the east axis that takes local geocentric components to local geodetic ones:
//   north_geodetic =  cos δ · north_geocentric + sin δ · down_geocentric
//   down_geodetic  = -sin δ · north_geocentric + cos δ · down_geocentric
// (east is common). δ = geodetic latitude - geocentric latitude.
struct LocalFrameTilt {
  double cos_delta = 1.0;
  double sin_delta = 0.0;
  // Apply to a (north, east, down) vector given in the geocentric frame.
  Eigen::Vector3d geocentric_to_geodetic(const Eigen::Vector3d& ned_geocentric) const;
  Eigen::Vector3d geodetic_to_geocentric(const Eigen::Vector3d& ned_geodetic) const;
};

// Geodetic -> Greenwich Cartesian (km). Exact closed form.
Eigen::Vector3d geodetic_to_greenwich_km(const GeodeticPoint& p);

// Greenwich Cartesian (km) -> geodetic. Closed form (Vermeille 2002) valid for every point outside
// a small region (radius < ~43 km) around the Earth's centre, i.e. from well below the surface
// to beyond GEO; accuracy ~1e-15 rad and ~1e-9 km. On the polar axis the longitude is 0.
// Throws InputError for a non-finite input or a point within 100 km of the centre.
GeodeticPoint greenwich_to_geodetic(const Eigen::Vector3d& r_greenwich_km);

// Geodetic -> geocentric spherical.
GeocentricSpherical geodetic_to_geocentric(const GeodeticPoint& p);

// Greenwich Cartesian (km) -> geocentric spherical (on the polar axis the longitude is 0).
GeocentricSpherical greenwich_to_spherical(const Eigen::Vector3d& r_greenwich_km);
// Geocentric spherical -> Greenwich Cartesian (km).
Eigen::Vector3d spherical_to_greenwich_km(const GeocentricSpherical& s);

// The tilt between the local geocentric and geodetic frames at a geodetic point:
// sin δ = N e² sin φ cos φ / r (N the prime-vertical radius of curvature, r the geocentric distance).
LocalFrameTilt local_frame_tilt(const GeodeticPoint& p);

}  // namespace magrec
