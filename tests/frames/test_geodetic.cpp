// WGS-84 geodetic conversions against analytic facts: points on the axes, the ellipsoid's
// meridian radius of curvature, round trips from below the surface to beyond GEO including the
// poles, geocentric latitude of surface points (tan ψ = (1-e²) tan φ), and the local-frame tilt.
// Units: km, rad.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "common/angles.hpp"
#include "common/random_vector.hpp"
#include "magrec/core/error.hpp"
#include "magrec/frames/geodetic.hpp"

namespace {
using Eigen::Vector3d;
using magrec::GeodeticPoint;
namespace wgs84 = magrec::wgs84;
using magrec::test::kDeg;
using magrec::test::kPi;

TEST(Geodetic, ConstantsAreWgs84) {
  EXPECT_NEAR(wgs84::kSemiMinorAxis_km, 6356.752314245, 1e-9);  // NIMA TR8350.2 table 3.1
  EXPECT_NEAR(wgs84::kFirstEccentricitySquared, 6.69437999014e-3, 1e-14);
}

TEST(Geodetic, PointsOnTheAxes) {
  const double a = wgs84::kSemiMajorAxis_km, b = wgs84::kSemiMinorAxis_km;
  for (double h : {-5.0, 0.0, 400.0, 35786.0}) {
    const Vector3d eq = magrec::geodetic_to_greenwich_km({0.0, 0.0, h});
    EXPECT_NEAR(eq.x(), a + h, 1e-9);
    EXPECT_NEAR(eq.y(), 0.0, 1e-12);
    EXPECT_NEAR(eq.z(), 0.0, 1e-12);
    const Vector3d east = magrec::geodetic_to_greenwich_km({0.0, kPi / 2, h});
    EXPECT_NEAR(east.y(), a + h, 1e-9);
    const Vector3d north = magrec::geodetic_to_greenwich_km({kPi / 2, 1.234, h});
    EXPECT_NEAR(std::hypot(north.x(), north.y()), 0.0, 1e-9);
    EXPECT_NEAR(north.z(), b + h, 1e-9);
    const Vector3d south = magrec::geodetic_to_greenwich_km({-kPi / 2, 0.0, h});
    EXPECT_NEAR(south.z(), -(b + h), 1e-9);

    // Inverse on the axes, including exactly on the polar axis.
    const GeodeticPoint gn = magrec::greenwich_to_geodetic(Vector3d(0.0, 0.0, b + h));
    EXPECT_NEAR(gn.latitude_rad, kPi / 2, 1e-15);
    EXPECT_NEAR(gn.height_km, h, 1e-9);
    EXPECT_EQ(gn.longitude_rad, 0.0);
    const GeodeticPoint gs = magrec::greenwich_to_geodetic(Vector3d(0.0, 0.0, -(b + h)));
    EXPECT_NEAR(gs.latitude_rad, -kPi / 2, 1e-15);
    EXPECT_NEAR(gs.height_km, h, 1e-9);
    const GeodeticPoint ge = magrec::greenwich_to_geodetic(Vector3d(0.0, -(a + h), 0.0));
    EXPECT_NEAR(ge.latitude_rad, 0.0, 1e-15);
    EXPECT_NEAR(ge.longitude_rad, -kPi / 2, 1e-15);
    EXPECT_NEAR(ge.height_km, h, 1e-9);
  }
}

TEST(Geodetic, SurfacePointsFollowTheEllipseEquation) {
  const double a = wgs84::kSemiMajorAxis_km, b = wgs84::kSemiMinorAxis_km, e2 = wgs84::kFirstEccentricitySquared;
  for (double lat_deg = -90.0; lat_deg <= 90.0; lat_deg += 7.5) {
    const double lat = lat_deg * kDeg;
    const Vector3d r = magrec::geodetic_to_greenwich_km({lat, 0.3, 0.0});
    const double rho = std::hypot(r.x(), r.y());
    EXPECT_NEAR(rho * rho / (a * a) + r.z() * r.z() / (b * b), 1.0, 1e-14) << lat_deg;
    // Geocentric latitude ψ of a surface point: tan ψ = (1 - e²) tan φ.
    if (std::abs(lat_deg) < 90.0) {
      EXPECT_NEAR(std::atan2(r.z(), rho), std::atan((1.0 - e2) * std::tan(lat)), 1e-14) << lat_deg;
    }
    // The height direction is the ellipsoid normal: moving 1 km up moves along (cos φ cos λ, cos φ sin λ, sin φ).
    const Vector3d up = magrec::geodetic_to_greenwich_km({lat, 0.3, 1.0}) - r;
    EXPECT_NEAR(up.x(), std::cos(lat) * std::cos(0.3), 1e-12);
    EXPECT_NEAR(up.z(), std::sin(lat), 1e-12);
  }
}

TEST(Geodetic, RoundTripsFromBelowTheSurfaceToBeyondGeo) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst_lat = 0.0, worst_h = 0.0;
  for (int i = 0; i < 20000; ++i) {
    GeodeticPoint p{(180.0 * u(rng) - 90.0) * kDeg, (360.0 * u(rng) - 180.0) * kDeg, -10.0 + 50000.0 * u(rng) * u(rng)};
    if (i % 10 == 0) p.latitude_rad = (i % 20 == 0 ? 1.0 : -1.0) * (kPi / 2 - 1e-9 * u(rng));  // at the poles
    if (i % 10 == 1) p.latitude_rad = 1e-10 * (u(rng) - 0.5);                                  // at the equator
    const GeodeticPoint q = magrec::greenwich_to_geodetic(magrec::geodetic_to_greenwich_km(p));
    worst_lat = std::max(worst_lat, std::abs(q.latitude_rad - p.latitude_rad));
    worst_h = std::max(worst_h, std::abs(q.height_km - p.height_km));
    ASSERT_NEAR(q.latitude_rad / kDeg, p.latitude_rad / kDeg, 1e-9) << i;
    ASSERT_NEAR(q.height_km, p.height_km, 1e-6) << i;
    ASSERT_NEAR(std::remainder(q.longitude_rad - p.longitude_rad, 2 * kPi) / kDeg, 0.0, 1e-9) << i;
  }
  RecordProperty("worst_lat_rad", std::to_string(worst_lat));
  RecordProperty("worst_height_km", std::to_string(worst_h));
  EXPECT_LT(worst_lat, 1e-13);
  EXPECT_LT(worst_h, 1e-8);
}

TEST(Geodetic, GeocentricSphericalAndTilt) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const GeodeticPoint p{(180.0 * u(rng) - 90.0) * kDeg, (360.0 * u(rng) - 180.0) * kDeg, 3000.0 * u(rng)};
    const Vector3d r = magrec::geodetic_to_greenwich_km(p);
    const auto s = magrec::geodetic_to_geocentric(p);
    EXPECT_NEAR(s.radius_km, r.norm(), 1e-9);
    EXPECT_NEAR(s.colatitude_rad, std::acos(r.z() / r.norm()), 1e-12);
    const Vector3d back = magrec::spherical_to_greenwich_km(s);
    EXPECT_NEAR((back - r).norm(), 0.0, 1e-9);
    const auto s2 = magrec::greenwich_to_spherical(r);
    EXPECT_NEAR(s2.colatitude_rad, s.colatitude_rad, 1e-14);
    EXPECT_NEAR(std::remainder(s2.longitude_rad - p.longitude_rad, 2 * kPi), 0.0, 1e-14);
    // The tilt angle is geodetic minus geocentric latitude.
    const auto tilt = magrec::local_frame_tilt(p);
    const double delta = p.latitude_rad - (kPi / 2 - s.colatitude_rad);
    EXPECT_NEAR(tilt.sin_delta, std::sin(delta), 1e-14);
    EXPECT_NEAR(tilt.cos_delta, std::cos(delta), 1e-14);
    EXPECT_NEAR(tilt.sin_delta * tilt.sin_delta + tilt.cos_delta * tilt.cos_delta, 1.0, 1e-15);
    // The tilt maps the components of any vector on the geocentric local axes (built from r̂) to
    // its components on the geodetic local axes (built from the ellipsoid normal), and back.
    const double ct = std::cos(s.colatitude_rad), st = std::sin(s.colatitude_rad);
    const double co = std::cos(p.longitude_rad), so = std::sin(p.longitude_rad);
    const double sl = std::sin(p.latitude_rad), cl = std::cos(p.latitude_rad);
    const Vector3d n_c(-ct * co, -ct * so, st), d_c(-st * co, -st * so, -ct);
    const Vector3d n_d(-sl * co, -sl * so, cl), d_d(-cl * co, -cl * so, -sl), e(-so, co, 0.0);
    const Vector3d v = magrec::test::random_vector<3>(u, rng) - Vector3d::Constant(0.5);
    const Vector3d geodetic = tilt.geocentric_to_geodetic(Vector3d(v.dot(n_c), v.dot(e), v.dot(d_c)));
    EXPECT_NEAR(geodetic.x(), v.dot(n_d), 1e-15);
    EXPECT_NEAR(geodetic.y(), v.dot(e), 1e-15);
    EXPECT_NEAR(geodetic.z(), v.dot(d_d), 1e-15);
    const Vector3d geocentric = tilt.geodetic_to_geocentric(geodetic);
    EXPECT_NEAR(geocentric.x(), v.dot(n_c), 1e-15);
    EXPECT_NEAR(geocentric.z(), v.dot(d_c), 1e-15);
  }
  // Largest tilt ~0.1924° near 45° latitude at the surface; zero at the equator and the poles.
  EXPECT_NEAR(std::asin(magrec::local_frame_tilt({45.0 * kDeg, 0.0, 0.0}).sin_delta) / kDeg, 0.19242, 2e-4);
  EXPECT_NEAR(magrec::local_frame_tilt({kPi / 2, 0.0, 100.0}).sin_delta, 0.0, 1e-18);
  EXPECT_NEAR(magrec::local_frame_tilt({0.0, 0.0, 100.0}).sin_delta, 0.0, 1e-18);
}

TEST(Geodetic, RejectsPointsNearTheCentre) {
  EXPECT_THROW(magrec::greenwich_to_geodetic(Vector3d(1.0, 2.0, 3.0)), magrec::InputError);
  EXPECT_THROW(magrec::greenwich_to_geodetic(Vector3d(std::nan(""), 0.0, 7000.0)), magrec::InputError);
}

}  // namespace
