// Physical and structural properties of the IGRF-14 synthesis that need no reference values:
// B = -∇V outside the sources is divergence-free and curl-free (its Cartesian Jacobian from
// central differences is symmetric and traceless); the field is continuous through the poles;
// geocentric, geodetic and Greenwich-Cartesian entry points agree; the degree follows the table.
// Units: km, nT, decimal years.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "common/angles.hpp"
#include "common/random_vector.hpp"
#include "magrec/field/igrf.hpp"

namespace {
using Eigen::Matrix3d;
using Eigen::Vector3d;
using magrec::GeodeticPoint;
using magrec::IgrfModel;
using magrec::test::kPi;

TEST(IgrfProperties, DivergenceAndCurlVanish) {
  const auto snap = IgrfModel::igrf14().at(2013.37);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double h = 1e-3;  // km
  for (int i = 0; i < 100; ++i) {
    Vector3d r = magrec::test::random_vector<3>(u, rng);
    r = r.normalized() * (6400.0 + 2000.0 * std::abs(u(rng)));
    if (i == 0) r = Vector3d(0.0, 0.0, 6800.0);  // on the axis
    Matrix3d j;
    for (int k = 0; k < 3; ++k) {
      Vector3d dr = Vector3d::Zero();
      dr[k] = h;
      j.col(k) = (snap.field_greenwich_nT(r + dr) - snap.field_greenwich_nT(r - dr)) / (2.0 * h);
    }
    // Gradients are ~10-30 nT/km; central differences with h = 1 m are good to ~1e-6 nT/km.
    EXPECT_NEAR(j.trace(), 0.0, 1e-5) << r.transpose();
    EXPECT_NEAR(j(0, 1), j(1, 0), 1e-5) << r.transpose();
    EXPECT_NEAR(j(0, 2), j(2, 0), 1e-5) << r.transpose();
    EXPECT_NEAR(j(1, 2), j(2, 1), 1e-5) << r.transpose();
  }
}

TEST(IgrfProperties, ContinuousThroughThePoles) {
  const auto snap = IgrfModel::igrf14().at(2024.5);
  for (double z_sign : {1.0, -1.0}) {
    const Vector3d axis(0.0, 0.0, z_sign * 6900.0);
    const Vector3d b_axis = snap.field_greenwich_nT(axis);
    for (double eps : {1e-9, 1e-6, 1e-3}) {
      for (double lon : {0.0, 1.0, 2.0, -2.5}) {
        const Vector3d off = axis + Vector3d(eps * std::cos(lon), eps * std::sin(lon), 0.0);
        // The field gradient is < 40 nT/km, so a displacement of eps km changes B by < 40 eps nT.
        EXPECT_LT((snap.field_greenwich_nT(off) - b_axis).norm(), 40.0 * eps + 1e-9) << eps << " " << lon;
      }
    }
    // In spherical form at θ = 0 or π the local frame turns with the longitude, the vector does not.
    for (double lon : {0.0, 0.7, 3.0}) {
      const double theta = z_sign > 0 ? 0.0 : kPi;
      const auto local = snap.field_geocentric(6900.0, theta, lon);
      const double c = std::cos(theta);
      const Vector3d north(-c * std::cos(lon), -c * std::sin(lon), 0.0);  // -θ̂ at sin θ = 0
      const Vector3d east(-std::sin(lon), std::cos(lon), 0.0);
      const Vector3d down(0.0, 0.0, -c);
      const Vector3d b = local.x_nT * north + local.y_nT * east + local.z_nT * down;
      EXPECT_LT((b - b_axis).norm(), 1e-9 * b_axis.norm()) << lon;
    }
  }
}

TEST(IgrfProperties, EntryPointsAgree) {
  const auto snap = IgrfModel::igrf14().at(2021.0);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 50; ++i) {
    const GeodeticPoint p{std::asin(2.0 * u(rng) - 1.0), 2.0 * kPi * u(rng) - kPi, 2000.0 * u(rng)};
    const auto geodetic = snap.field_geodetic(p);
    // Rebuild the geodetic north/east/down axes from the ellipsoid normal and compare with the
    // Greenwich-Cartesian vector at the same point.
    const double sl = std::sin(p.latitude_rad), cl = std::cos(p.latitude_rad);
    const double so = std::sin(p.longitude_rad), co = std::cos(p.longitude_rad);
    const Vector3d north(-sl * co, -sl * so, cl), east(-so, co, 0.0), down(-cl * co, -cl * so, -sl);
    const Vector3d b = snap.field_greenwich_nT(magrec::geodetic_to_greenwich_km(p));
    EXPECT_NEAR(geodetic.x_nT, b.dot(north), 1e-8);
    EXPECT_NEAR(geodetic.y_nT, b.dot(east), 1e-8);
    EXPECT_NEAR(geodetic.z_nT, b.dot(down), 1e-8);
    EXPECT_NEAR(geodetic.total_nT(), b.norm(), 1e-8);
  }
}

TEST(IgrfProperties, DegreeFollowsTheTable) {
  const IgrfModel& m = IgrfModel::igrf14();
  ASSERT_EQ(m.epochs().size(), 26u);
  EXPECT_DOUBLE_EQ(m.epochs().front(), 1900.0);
  EXPECT_DOUBLE_EQ(m.epochs().back(), 2025.0);
  EXPECT_EQ(m.max_degree(), 13);
  EXPECT_EQ(m.degree_at_epoch(0), 10);   // 1900.0
  EXPECT_EQ(m.degree_at_epoch(19), 10);  // 1995.0
  EXPECT_EQ(m.degree_at_epoch(20), 13);  // 2000.0
  EXPECT_EQ(m.at(1990.0).degree(), 10);
  EXPECT_EQ(m.at(1997.5).degree(), 13);  // between a degree-10 and a degree-13 epoch
  EXPECT_EQ(m.at(2027.0).degree(), 13);
  // The value of the table at an epoch is returned exactly; half-way is the mean.
  EXPECT_DOUBLE_EQ(m.at(2025.0).g(1, 0), -29350.0);
  EXPECT_DOUBLE_EQ(m.at(2000.0).h(13, 13), -0.9);
  EXPECT_NEAR(m.at(2022.5).g(1, 0), 0.5 * (-29403.41 + -29350.0), 1e-9);
  EXPECT_NEAR(m.at(2030.0).g(1, 0), -29350.0 + 5.0 * 12.6, 1e-9);
  EXPECT_NEAR(m.at(1997.5).g(11, 0), 0.5 * m.at(2000.0).g(11, 0), 1e-12);
}

}  // namespace
