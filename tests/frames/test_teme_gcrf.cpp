// TEME -> GCRF (frames/teme_gcrf.hpp) against independent references: the published TAI − UTC
// steps, the classical IAU 1976/1980 chain (other ERFA routines: eraPnm80, eraEqeq94, eraBp00)
// within the size of the celestial pole offsets it omits, and the rotation's properties. The
// comparison with astropy is tests/frames/celestial_vs_astropy.py.
#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "magrec/core/error.hpp"
#include "magrec/frames/orbit_frame.hpp"
#include "magrec/frames/teme_gcrf.hpp"

using namespace magrec;

TEST(TemeGcrf, TtMinusUtcFollowsThePublishedLeapSeconds) {
  // IERS Bulletin C: TAI − UTC = 29 s from 1995-01-01, 32 s from 1999-01-01, 37 s from 2017-01-01.
  EXPECT_DOUBLE_EQ(tt_minus_utc_s(UtcInstant::parse("1995-03-21T06:00:00Z")), 29.0 + 32.184);
  EXPECT_DOUBLE_EQ(tt_minus_utc_s(UtcInstant::parse("2000-01-01T12:00:00Z")), 32.0 + 32.184);
  EXPECT_DOUBLE_EQ(tt_minus_utc_s(UtcInstant::parse("2016-12-31T23:59:59Z")), 36.0 + 32.184);
  EXPECT_DOUBLE_EQ(tt_minus_utc_s(UtcInstant::parse("2017-01-01T00:00:00Z")), 37.0 + 32.184);
  EXPECT_DOUBLE_EQ(tt_minus_utc_s(UtcInstant::parse("2023-09-04T15:00:00Z")), 37.0 + 32.184);
}

TEST(TemeGcrf, ProperRotationCloseToTheClassicalChain) {
  // The two chains differ by the IAU 1980 nutation's error (the celestial pole offsets dψ, dε it
  // omits, tens of mas) and by the precession models: a fraction of a microradian in 1990-2035.
  double worst = 0.0;
  for (int year = 1990; year <= 2035; year += 3) {
    const UtcInstant t = UtcInstant::from_calendar(year, 1 + year % 12, 1 + year % 28, year % 24, 17, 3.25);
    const Eigen::Matrix3d m = teme_to_gcrf(t), c = teme_to_gcrf_iau76_80(t);
    EXPECT_NEAR((m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 0.0, 1e-15);
    EXPECT_NEAR(m.determinant(), 1.0, 1e-15);
    const double d = (m - c).cwiseAbs().maxCoeff();
    worst = std::max(worst, d);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(m(i, j), c(i, j), 5e-7) << year << " element " << i << j;
  }
  std::printf("max |M_IAU2006/2000A - M_IAU1976/1980| over 1990-2035: %.3g rad\n", worst);
}

TEST(TemeGcrf, NearlyIndependentOfUt1) {
  // GMST and the Earth rotation angle turn together: a 0.9-s UT1 error moves R by < 1e-11 rad.
  const UtcInstant t = UtcInstant::parse("2023-09-04T15:00:00Z");
  EXPECT_LT((teme_to_gcrf(t, 0.9) - teme_to_gcrf(t, 0.0)).cwiseAbs().maxCoeff(), 1e-11);
}

TEST(Lvlh, AxesOfACircularOrbit) {
  // r along x, v along y: z to nadir (−x), y opposite the orbit normal (−z), x along v (+y).
  const Eigen::Matrix3d m = lvlh_to_inertial(Eigen::Vector3d(7000, 0, 0), Eigen::Vector3d(0, 7.5, 0));
  const Eigen::Matrix3d expected = (Eigen::Matrix3d() << 0, 0, -1, 1, 0, 0, 0, -1, 0).finished();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(m(i, j), expected(i, j), 1e-15) << i << j;
  EXPECT_THROW(lvlh_to_inertial(Eigen::Vector3d(7000, 0, 0), Eigen::Vector3d(1, 0, 0)), NumericalError);
}
