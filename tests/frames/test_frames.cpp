// Frames against independent references: skyfield's TEME->ITRS (same IAU-82 GMST model, no polar
// motion), the analytic orbit-frame axes of a Keplerian orbit, and rotation/quaternion identities.
#include <cmath>
#include <numbers>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "common/angles.hpp"
#include "common/python_runner.hpp"
#include "common/random_vector.hpp"
#include "magrec/core/error.hpp"
#include "magrec/frames/orbit_frame.hpp"
#include "magrec/frames/rotations.hpp"
#include "magrec/frames/teme_greenwich.hpp"
#include "magrec/time/sidereal.hpp"

using namespace magrec;
using magrec::test::kPi;

TEST(TemeGreenwich, MatchesSkyfieldTemeToItrf) {
  std::mt19937_64 rng(20130516);
  std::uniform_real_distribution<double> day(0.0, 365.25 * 40), unit(-1.0, 1.0);
  std::vector<UtcInstant> times;
  std::vector<Eigen::Vector3d> r_teme, v_teme;
  std::string cases;
  for (int i = 0; i < 50; ++i) {
    const UtcInstant t = UtcInstant::parse("1990-01-01T00:00:00Z").plus_seconds(day(rng) * 86400.0);
    const Eigen::Vector3d r = magrec::test::random_vector<3>(unit, rng) * 7000,
                          v = magrec::test::random_vector<3>(unit, rng) * 7;
    times.push_back(t);
    r_teme.push_back(r);
    v_teme.push_back(v);
    const JulianDate jd = t.julian_date();
    cases += fmt::format("({:.1f},{:.17g},[{:.17g},{:.17g},{:.17g}],[{:.17g},{:.17g},{:.17g}]),\n", jd.whole,
                         jd.fraction, r[0], r[1], r[2], v[0], v[1], v[2]);
  }
  const std::string script =
      "import numpy as np\nfrom skyfield.sgp4lib import TEME_to_ITRF, theta_GMST1982\ncases=[\n" + cases +
      "]\nfor w,f,r,v in cases:\n"
      "    rg,vg=TEME_to_ITRF(w,np.array(r),np.array(v)*86400.0,0.0,0.0,f)\n"
      "    th,_=theta_GMST1982(w,f)\n"
      "    print(th,*rg,*(vg/86400.0))\n";
  const std::vector<double> ref = test::parse_numbers(test::run_python(script));
  ASSERT_EQ(ref.size(), 7 * times.size());
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double* row = &ref[7 * i];
    EXPECT_NEAR(std::remainder(gmst_iau82_rad(times[i]) - row[0], 2 * kPi), 0.0, 1e-12) << i;
    const Eigen::Matrix3d m = greenwich_to_teme(times[i]);
    const Eigen::Vector3d r_g = m.transpose() * r_teme[i];
    const Eigen::Vector3d v_g = teme_velocity_to_greenwich_km_s(r_teme[i], v_teme[i], m);
    // What the 1e-12-rad agreement of the angles allows: |r| 1e-12 ≈ 7e-9 km, and for v,
    // (|v| + |ω⊕ × r|) 1e-12 ≈ 8.4e-12 km/s plus rounding (clang's build differs by 1.19e-11 on
    // case 33, so 1e-11 was too tight): 2e-11 km/s = 2e-8 m/s.
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(r_g[k], row[1 + k], 1e-8) << "case " << i << " component " << k;
      EXPECT_NEAR(v_g[k], row[4 + k], 2e-11) << "case " << i << " component " << k;
    }
  }
}

TEST(TemeGreenwich, MatrixFormOfDesign) {
  const double theta = 1.234;
  const Eigen::Matrix3d m = greenwich_to_teme_from_gmst(theta);
  EXPECT_DOUBLE_EQ(m(0, 0), std::cos(theta));
  EXPECT_DOUBLE_EQ(m(0, 1), -std::sin(theta));
  EXPECT_DOUBLE_EQ(m(1, 0), std::sin(theta));
  EXPECT_DOUBLE_EQ(m(2, 2), 1.0);
  // A point on the Greenwich meridian at GMST 90 deg lies on TEME +Y.
  const Eigen::Vector3d y = greenwich_to_teme_from_gmst(kPi / 2) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(y[0], 0.0, 1e-15);
  EXPECT_NEAR(y[1], 1.0, 1e-15);
}

TEST(OrbitFrame, KeplerianAxes) {
  const double inc = 64.87 * kPi / 180, raan = 123.4567 * kPi / 180;
  for (double u : {0.0, 0.7, 2.5, -1.9}) {  // argument of latitude
    // Position/velocity on a circular orbit: r = R3(-Ω)R1(-i)(cos u, sin u, 0).
    const Eigen::Matrix3d pqw = rotation_z(raan) * rotation_x(inc);
    const Eigen::Vector3d r = pqw * Eigen::Vector3d(std::cos(u), std::sin(u), 0) * 6950.0;
    const Eigen::Vector3d v = pqw * Eigen::Vector3d(-std::sin(u), std::cos(u), 0) * 7.57;
    const Eigen::Matrix3d z = orbit_frame_to_teme(r, v);
    const Eigen::Vector3d z2(std::sin(inc) * std::sin(raan), -std::sin(inc) * std::cos(raan), std::cos(inc));
    const Eigen::Vector3d z3(std::cos(raan), std::sin(raan), 0.0);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(z(k, 1), z2[k], 1e-14);
      EXPECT_NEAR(z(k, 2), z3[k], 1e-14);
    }
    EXPECT_NEAR((z.transpose() * z - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-14);
    EXPECT_NEAR(z.determinant(), 1.0, 1e-14);
  }
  EXPECT_THROW(orbit_frame_to_teme(Eigen::Vector3d(7000, 0, 0), Eigen::Vector3d(0, 7.5, 0)), NumericalError);
}

TEST(Rotations, QuaternionMatchesAxisRotations) {
  for (double a : {0.3, -2.0, 3.1}) {
    const Quaternion4 qz(std::cos(a / 2), 0, 0, std::sin(a / 2));
    const Quaternion4 qx(std::cos(a / 2), std::sin(a / 2), 0, 0);
    const Quaternion4 qy(std::cos(a / 2), 0, std::sin(a / 2), 0);
    EXPECT_NEAR((quaternion_to_matrix(qz) - rotation_z(a)).norm(), 0.0, 1e-15);
    EXPECT_NEAR((quaternion_to_matrix(qx) - rotation_x(a)).norm(), 0.0, 1e-15);
    EXPECT_NEAR((quaternion_to_matrix(qy) - rotation_y(a)).norm(), 0.0, 1e-15);
  }
  // (0,Y) = Q∘(0,x)∘Q⁻¹ agrees with Y = C(Q) x.
  const Quaternion4 q =
      Quaternion4(0.7012634122382534, -0.10018048746260763, 0.4007219498504305, 0.5810468272831242).normalized();
  const Eigen::Vector3d x(0.3, -1.2, 2.0);
  const Quaternion4 y =
      quaternion_multiply(quaternion_multiply(q, Quaternion4(0, x[0], x[1], x[2])), quaternion_conjugate(q));
  const Eigen::Vector3d cx = quaternion_to_matrix(q) * x;
  EXPECT_NEAR(y[0], 0.0, 1e-15);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(y[1 + k], cx[k], 1e-14);
}

TEST(Rotations, RoundTrips) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  for (int i = 0; i < 200; ++i) {
    Quaternion4 q = magrec::test::random_vector<4>(g, rng);
    q.normalize();
    if (q[0] < 0) q = -q;
    const Eigen::Matrix3d c = quaternion_to_matrix(q);
    EXPECT_NEAR((matrix_to_quaternion(c) - q).norm(), 0.0, 1e-14);
    const Eigen::Vector3d e = euler313_from_matrix(c);
    EXPECT_NEAR((matrix_from_euler313(e[0], e[1], e[2]) - c).norm(), 0.0, 1e-12);
    EXPECT_GE(e[1], 0.0);
    EXPECT_LE(e[1], kPi);
  }
  // Gimbal lock: θ = 0 and θ = π keep the matrix.
  for (double theta : {0.0, kPi}) {
    const Eigen::Matrix3d m = matrix_from_euler313(0.4, theta, 0.9);
    const Eigen::Vector3d e = euler313_from_matrix(m);
    EXPECT_NEAR((matrix_from_euler313(e[0], e[1], e[2]) - m).norm(), 0.0, 1e-12);
  }
  // Rotation vector: exp(φ) is the rotation by |φ| about φ.
  const Eigen::Vector3d phi(0.2, -0.5, 0.9);
  const Eigen::Matrix3d r = quaternion_to_matrix(quaternion_from_rotation_vector(phi));
  EXPECT_NEAR((r * phi - phi).norm(), 0.0, 1e-14);
  EXPECT_NEAR(std::acos((r.trace() - 1) / 2), phi.norm(), 1e-12);
  EXPECT_NEAR((quaternion_from_rotation_vector(Eigen::Vector3d(1e-9, 0, 0)) - Quaternion4(1, 5e-10, 0, 0)).norm(), 0,
              1e-18);
}
