// IGRF synthesis of a degree-1 (tilted dipole) coefficient table against the analytic dipole
// field B = a³ [3 (m·r̂) r̂ - m] / r³ with m = (g11, h11, g10) in Greenwich components, at the
// poles and elsewhere, plus the table's time interpolation and extrapolation (hand arithmetic on
// the numbers written in tests/data/field/dipole_coeffs.txt). Units: km, nT, decimal years.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "common/angles.hpp"
#include "magrec/core/error.hpp"
#include "magrec/field/igrf.hpp"

namespace {
using Eigen::Vector3d;
using magrec::GeocentricSpherical;
using magrec::IgrfModel;
using magrec::InputError;

using magrec::test::kPi;
constexpr double kA = magrec::kIgrfReferenceRadius_km;
const std::string kDipoleFile = std::string(MAGREC_TEST_DATA_DIR) + "/field/dipole_coeffs.txt";

Vector3d analytic_dipole_nT(const Vector3d& m_nT, const Vector3d& r_km) {
  const double r = r_km.norm();
  const Vector3d u = r_km / r;
  return std::pow(kA / r, 3) * (3.0 * m_nT.dot(u) * u - m_nT);
}

// Local geocentric (north, east, down) unit vectors at colatitude θ, longitude φ.
void local_axes(double theta, double phi, Vector3d& north, Vector3d& east, Vector3d& down) {
  const Vector3d r_hat(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
  const Vector3d theta_hat(std::cos(theta) * std::cos(phi), std::cos(theta) * std::sin(phi), -std::sin(theta));
  north = -theta_hat;
  east = Vector3d(-std::sin(phi), std::cos(phi), 0.0);
  down = -r_hat;
}

void expect_relative(const Vector3d& got, const Vector3d& want, double rel, const std::string& what) {
  const double scale = want.norm();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], rel * scale) << what << " component " << i;
}

TEST(IgrfDipole, MatchesAnalyticFieldEverywhereIncludingPoles) {
  const IgrfModel model = IgrfModel::from_file(kDipoleFile);
  EXPECT_EQ(model.max_degree(), 1);
  const auto snap = model.at(2010.0);
  EXPECT_EQ(snap.degree(), 1);
  const Vector3d m(-1600.0, 4900.0, -29500.0);  // (g11, h11, g10) at 2010.0

  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<GeocentricSpherical> points = {
      {6371.2, 0.0, 0.0},   {7000.0, 0.0, 1.0},          {7000.0, kPi, 2.5},     {42164.0, kPi, -1.0},
      {6500.0, 1e-12, 0.3}, {6500.0, kPi - 1e-12, -2.0}, {6778.0, kPi / 2, 0.0}, {6778.0, kPi / 2, kPi / 2}};
  for (int i = 0; i < 200; ++i)
    points.push_back({6371.0 + 40000.0 * u01(rng), std::acos(1.0 - 2.0 * u01(rng)), 2.0 * kPi * u01(rng)});

  for (const auto& p : points) {
    Vector3d north, east, down;
    local_axes(p.colatitude_rad, p.longitude_rad, north, east, down);
    const Vector3d r_km = p.radius_km * -down;
    const Vector3d want = analytic_dipole_nT(m, r_km);
    const std::string where = "r=" + std::to_string(p.radius_km) + " colat=" + std::to_string(p.colatitude_rad);

    const auto local = snap.field_geocentric(p);
    expect_relative(Vector3d(local.x_nT, local.y_nT, local.z_nT),
                    Vector3d(want.dot(north), want.dot(east), want.dot(down)), 1e-9, "local " + where);
    expect_relative(snap.field_greenwich_nT(r_km), want, 1e-9, "greenwich " + where);
  }
  // Exactly on the polar axis the Cartesian input has no longitude; the vector is still exact.
  for (double z : {6371.2, -6371.2, 10000.0, -42164.0}) {
    const Vector3d r_km(0.0, 0.0, z);
    expect_relative(snap.field_greenwich_nT(r_km), analytic_dipole_nT(m, r_km), 1e-12, "axis");
  }
}

TEST(IgrfDipole, AxialDipoleAtThePoleHasTheTextbookValues) {
  // Only g10 matters on the axis for X = 0 ... check Z = -2 g10 (a/r)^3 at the north pole and
  // the horizontal part equals the g11/h11 contribution (a/r)^3 * (g11 cos φ + h11 sin φ, ...).
  const IgrfModel model = IgrfModel::from_file(kDipoleFile);
  const auto snap = model.at(2000.0);
  const double r = 7000.0, k = std::pow(kA / r, 3);
  const auto north_pole = snap.field_geocentric(r, 0.0, 0.0);
  EXPECT_NEAR(north_pole.z_nT, -2.0 * -29600.0 * k, 1e-9 * 60000.0);
  // At θ = 0, longitude 0: north = -θ̂ = -x̂, east = ŷ; B_horizontal = -(a/r)^3 (g11, h11) in x,y.
  EXPECT_NEAR(north_pole.x_nT, -1700.0 * k, 1e-9 * 60000.0);
  EXPECT_NEAR(north_pole.y_nT, -5200.0 * k, 1e-9 * 60000.0);
  const auto south_pole = snap.field_geocentric(r, kPi, 0.0);
  EXPECT_NEAR(south_pole.z_nT, 2.0 * -29600.0 * k, 1e-9 * 60000.0);
}

TEST(IgrfDipole, LinearInterpolationAndSecularVariation) {
  const IgrfModel model = IgrfModel::from_file(kDipoleFile);
  ASSERT_EQ(model.epochs().size(), 3u);
  EXPECT_DOUBLE_EQ(model.valid_from(), 2000.0);
  EXPECT_DOUBLE_EQ(model.valid_until(), 2025.0);
  struct Case {
    double year, g10, g11, h11;
  };
  for (const Case& c : {Case{2000.0, -29600.0, -1700.0, 5200.0}, Case{2005.0, -29550.0, -1650.0, 5050.0},
                        Case{2017.5, -29425.0, -1525.0, 4675.0}, Case{2020.0, -29400.0, -1500.0, 4600.0},
                        Case{2023.0, -29370.0, -1476.0, 4540.0}, Case{2025.0, -29350.0, -1460.0, 4500.0}}) {
    const auto snap = model.at(c.year);
    EXPECT_NEAR(snap.g(1, 0), c.g10, 1e-9) << c.year;
    EXPECT_NEAR(snap.g(1, 1), c.g11, 1e-9) << c.year;
    EXPECT_NEAR(snap.h(1, 1), c.h11, 1e-9) << c.year;
    const Vector3d r_km(3000.0, -4000.0, 5000.0);
    expect_relative(snap.field_greenwich_nT(r_km), analytic_dipole_nT(Vector3d(c.g11, c.h11, c.g10), r_km), 1e-12,
                    "interp");
  }
  EXPECT_THROW(model.at(1999.99), InputError);
  EXPECT_THROW(model.at(2025.01), InputError);
}

}  // namespace
