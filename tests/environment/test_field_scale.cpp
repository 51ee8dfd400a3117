// The scale-error warning (field_scale.hpp) on readings built from IGRF's magnitude along a real
// SGP4 orbit (the tests' synthetic Aist-like TLE, 30 min at 5 s): an exact sensor with a hard-iron
// offset spinning about one axis with the field 40° from it draws no warning (the mean-removed
// ratio alone reads sin 40° = 0.64, the old false alarm on SUCHAI-3-like data), while a sensor
// reading twice the field, tumbling or spinning, is warned of.
#include <gtest/gtest.h>

#include <cmath>

#include "magrec/environment/field_scale.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {
namespace field_scale_test {

struct Readings {
  std::shared_ptr<SessionEnvironment> environment;
  std::vector<double> t_s;
  Eigen::Matrix3Xd h_nT;
};

// h_n = offset + scale |B_n| u_n, u_n a spin about device z at 56 deg/s with the field 40° off the
// axis (`spin`), or directions that tumble over the sphere.
Readings readings(double scale, bool spin) {
  const std::vector<Tle> sets =
      read_tle_file(std::string(MAGREC_TEST_DATA_DIR) + "/estimate/aist-2013-05-16-synthetic.tle");
  Readings r;
  for (double t = 0.0; t <= 1800.0; t += 5.0) r.t_s.push_back(t);
  r.environment = std::make_shared<SessionEnvironment>(Sgp4(sets.front()), IgrfModel::igrf14(),
                                                       UtcInstant::parse("2013-05-16T20:25:29Z"), 1800.0);
  const Eigen::Vector3d offset(1.0e5, -3.0e4, -3.0e4);
  r.h_nT.resize(3, static_cast<Eigen::Index>(r.t_s.size()));
  for (std::size_t k = 0; k < r.t_s.size(); ++k) {
    Eigen::Vector3d pos, b;
    r.environment->evaluate(r.t_s[k], pos, b);
    const double t = r.t_s[k], beta = 40.0 * M_PI / 180.0, phi = 56.0 * M_PI / 180.0 * t;
    const Eigen::Vector3d u =
        spin ? Eigen::Vector3d(std::sin(beta) * std::cos(phi), std::sin(beta) * std::sin(phi), std::cos(beta))
             : Eigen::Vector3d(std::cos(0.05 * t) * std::cos(0.031 * t), std::sin(0.05 * t) * std::cos(0.031 * t),
                               std::sin(0.031 * t));
    r.h_nT.col(static_cast<Eigen::Index>(k)) = offset + scale * b.norm() * u;
  }
  return r;
}

TEST(FieldScale, SpinnerWithAHardIronOffsetIsNotAScaleError) {
  const Readings r = readings(1.0, true);
  const FieldScale s = measure_field_scale(r.h_nT, *r.environment, r.t_s);
  EXPECT_NEAR(s.centered_ratio, std::sin(40.0 * M_PI / 180.0), 0.02);  // the old test's reading
  EXPECT_NEAR(s.offset_ratio, 1.0, 0.01);
  EXPECT_FALSE(field_scale_warning(s, "spin.csv").has_value());
}

TEST(FieldScale, TwiceTheFieldIsWarnedOfTumblingOrSpinning) {
  for (const bool spin : {false, true}) {
    const Readings r = readings(2.0, spin);
    const FieldScale s = measure_field_scale(r.h_nT, *r.environment, r.t_s);
    EXPECT_GT(s.offset_ratio, 1.25) << spin;
    const std::optional<std::string> w = field_scale_warning(s, "x2.csv");
    ASSERT_TRUE(w.has_value()) << spin << " " << s.ratio << " " << s.centered_ratio << " " << s.offset_ratio;
    EXPECT_NE(w->find("a scale error of the data"), std::string::npos) << *w;
  }
}

}  // namespace field_scale_test
}  // namespace magrec
