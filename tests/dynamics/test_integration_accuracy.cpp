// Integration accuracy of MeasurementModel at its default options: the model measurements at
// fixed parameters against a run with 100x tighter tolerances, in the analytic environment
// (|B| 32 000..64 000 nT, gravity gradient and a residual dipole on): ≤ 0.01 nT on 3.6-h sessions
// at a few deg/s and ≤ 0.1 nT on 12-h sessions at rates up to 100 deg/s (issue 4, item 2).
#include <cmath>
#include <iostream>
#include <memory>
#include <numbers>

#include <gtest/gtest.h>

#include "analytic_environment.hpp"
#include "common/angles.hpp"
#include "magrec/dynamics/measurement_model.hpp"

namespace magrec {
namespace {

using magrec::test::kDeg;

IntegratorOptions tighter_by_100() {
  IntegratorOptions o;
  o.relative_tolerance = IntegratorOptions{}.relative_tolerance / 100;
  o.absolute_tolerance = IntegratorOptions{}.absolute_tolerance / 100;
  return o;
}

// Max |ĥ_default − ĥ_tight| [nT] over the session.
double model_error_nT(double span_s, double step_s, double rate_deg_s) {
  auto env = std::make_shared<test::AnalyticEnvironment>();
  const std::vector<double> times = test::uniform_times(span_s, step_s);
  const RotationalState s0{Eigen::Vector3d(0.6, -0.5, 0.62).normalized() * rate_deg_s * kDeg,
                           Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized()};
  Eigen::Matrix3Xd h_default, h_tight;
  MeasurementModel(env, times).predict(s0, test::seed_like_parameters(), h_default);
  MeasurementModel(env, times, tighter_by_100()).predict(s0, test::seed_like_parameters(), h_tight);
  const double err = (h_default - h_tight).cwiseAbs().maxCoeff();
  std::cout << "[ info ] span " << span_s / 3600 << " h, " << rate_deg_s << " deg/s: max |dh| " << err
            << " nT (|h| max " << h_tight.colwise().norm().maxCoeff() << " nT)\n";
  return err;
}

TEST(IntegrationAccuracy, ThreePointSixHoursAtAFewDegreesPerSecond) {
  for (double rate : {0.5, 3.0, 8.0}) EXPECT_LE(model_error_nT(3.6 * 3600, 5.0, rate), 0.01) << rate << " deg/s";
}

TEST(IntegrationAccuracy, TwelveHoursUpTo100DegreesPerSecond) {
  for (double rate : {0.01, 1.0, 30.0, 100.0})
    EXPECT_LE(model_error_nT(12 * 3600, 10.0, rate), 0.1) << rate << " deg/s";
}

}  // namespace
}  // namespace magrec
