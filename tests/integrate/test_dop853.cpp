// Tests of the DOP853 integrator: the tableau against the Runge–Kutta order conditions, the
// convergence order of the step and of the dense output, accuracy on problems with known
// solutions, output-time handling, leading-block error control, and failure reporting.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "magrec/core/error.hpp"
#include "magrec/integrate/dop853.hpp"

namespace magrec {
namespace {

using namespace dop853;

// The extended tableau as a dense array (stage numbers 1..16 -> indices 0..15).
struct Tableau {
  double a[16][16] = {};
  double c[16] = {};
  double b[16] = {};
  Tableau() {
    const double cs[16] = {0, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, c12, 1.0, c14, c15, c16};
    for (int i = 0; i < 16; ++i) c[i] = cs[i];
    a[1][0] = a21;
    a[2][0] = a31, a[2][1] = a32;
    a[3][0] = a41, a[3][2] = a43;
    a[4][0] = a51, a[4][2] = a53, a[4][3] = a54;
    a[5][0] = a61, a[5][3] = a64, a[5][4] = a65;
    a[6][0] = a71, a[6][3] = a74, a[6][4] = a75, a[6][5] = a76;
    a[7][0] = a81, a[7][3] = a84, a[7][4] = a85, a[7][5] = a86, a[7][6] = a87;
    a[8][0] = a91, a[8][3] = a94, a[8][4] = a95, a[8][5] = a96, a[8][6] = a97, a[8][7] = a98;
    a[9][0] = a101, a[9][3] = a104, a[9][4] = a105, a[9][5] = a106, a[9][6] = a107, a[9][7] = a108, a[9][8] = a109;
    a[10][0] = a111, a[10][3] = a114, a[10][4] = a115, a[10][5] = a116, a[10][6] = a117, a[10][7] = a118,
    a[10][8] = a119, a[10][9] = a1110;
    a[11][0] = a121, a[11][3] = a124, a[11][4] = a125, a[11][5] = a126, a[11][6] = a127, a[11][7] = a128,
    a[11][8] = a129, a[11][9] = a1210, a[11][10] = a1211;
    const double bs[12] = {b1, 0, 0, 0, 0, b6, b7, b8, b9, b10, b11, b12};
    for (int j = 0; j < 12; ++j) b[j] = a[12][j] = bs[j];
    a[13][0] = a141, a[13][6] = a147, a[13][7] = a148, a[13][8] = a149, a[13][9] = a1410, a[13][10] = a1411,
    a[13][11] = a1412, a[13][12] = a1413;
    a[14][0] = a151, a[14][5] = a156, a[14][6] = a157, a[14][7] = a158, a[14][10] = a1511, a[14][11] = a1512,
    a[14][12] = a1513, a[14][13] = a1514;
    a[15][0] = a161, a[15][5] = a166, a[15][6] = a167, a[15][7] = a168, a[15][8] = a169, a[15][12] = a1613,
    a[15][13] = a1614, a[15][14] = a1615;
  }
};

TEST(Dop853Tableau, SatisfiesOrderConditions) {
  const Tableau t;
  for (int i = 1; i < 16; ++i) {
    double row = 0;
    for (int j = 0; j < i; ++j) row += t.a[i][j];
    EXPECT_NEAR(row, t.c[i], 1e-14) << "row sum of stage " << i + 1;
  }
  // Quadrature conditions Σ b c^(k-1) = 1/k up to order 8.
  for (int k = 1; k <= 8; ++k) {
    double s = 0;
    for (int j = 0; j < 12; ++j) s += t.b[j] * std::pow(t.c[j], k - 1);
    EXPECT_NEAR(s, 1.0 / k, 1e-14) << "k = " << k;
  }
  // Some tree conditions: Σ b a c = 1/6, Σ b c a c = 1/8, Σ b a a c = 1/24, Σ b a c^6 = 1/56.
  double s6 = 0, s8 = 0, s24 = 0, s56 = 0;
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) {
      s6 += t.b[i] * t.a[i][j] * t.c[j];
      s8 += t.b[i] * t.c[i] * t.a[i][j] * t.c[j];
      s56 += t.b[i] * t.a[i][j] * std::pow(t.c[j], 6);
      for (int k = 0; k < 12; ++k) s24 += t.b[i] * t.a[i][j] * t.a[j][k] * t.c[k];
    }
  EXPECT_NEAR(s6, 1.0 / 6, 1e-14);
  EXPECT_NEAR(s8, 1.0 / 8, 1e-14);
  EXPECT_NEAR(s24, 1.0 / 24, 1e-14);
  EXPECT_NEAR(s56, 1.0 / 56, 1e-14);
  // Embedded estimators are differences of consistent methods: weights sum to zero.
  EXPECT_NEAR(e5_1 + e5_6 + e5_7 + e5_8 + e5_9 + e5_10 + e5_11 + e5_12, 0.0, 1e-14);
  EXPECT_NEAR(bhh1 + bhh9 + bhh12, 1.0, 1e-14);
  // Dense-output rows: each F_r (r >= 3) must vanish for f ≡ const, i.e. Σ_j d_rj = 0.
  for (int r = 0; r < 4; ++r) {
    double s = 0;
    for (int j = 0; j < 16; ++j) s += d[r][j];
    EXPECT_NEAR(s, 0.0, 1e-11) << "dense row " << r;
  }
}

// y' = A y with a rotation: y = (cos t, sin t) for y0 = (1, 0).
struct Oscillator {
  void operator()(double, const Eigen::Vector2d& y, Eigen::Vector2d& f) const { f << -y[1], y[0]; }
};

double fixed_step_error(double h, bool midpoints) {
  // Huge tolerances and max_step = h: every step is accepted with exactly h.
  const ComponentwiseScale<2> scale{1e6, 1e6};
  Dop853Options opt;
  opt.initial_step = h;
  opt.max_step = h;
  std::vector<double> t_out;
  const int n = static_cast<int>(std::lround(4.0 / h));
  for (int k = 1; k <= n; ++k) t_out.push_back(midpoints ? (k - 0.5) * h : k * h);
  if (midpoints) t_out.push_back(4.0);
  double err = 0;
  integrate_dop853<2>(
      Oscillator{}, scale, 0.0, Eigen::Vector2d(1, 0), t_out,
      [&](std::size_t, double t, const Eigen::Vector2d& y) {
        err = std::max(err, std::hypot(y[0] - std::cos(t), y[1] - std::sin(t)));
      },
      opt);
  return err;
}

TEST(Dop853, ConvergenceOrderOfStepAndDenseOutput) {
  const double e1 = fixed_step_error(0.4, false), e2 = fixed_step_error(0.2, false);
  const double order = std::log2(e1 / e2);
  EXPECT_GT(order, 7.6) << e1 << " " << e2;
  const double d1 = fixed_step_error(0.4, true), d2 = fixed_step_error(0.2, true);
  const double dense_order = std::log2(d1 / d2);
  EXPECT_GT(dense_order, 6.6) << d1 << " " << d2;
}

// Kepler problem, eccentricity 0.6, 20 orbits, dense output at many times vs. the exact orbit.
TEST(Dop853, KeplerOrbitWithDenseOutput) {
  const double e = 0.6;
  auto rhs = [](double, const Eigen::Vector4d& y, Eigen::Vector4d& f) {
    const double r3 = std::pow(y[0] * y[0] + y[1] * y[1], 1.5);
    f << y[2], y[3], -y[0] / r3, -y[1] / r3;
  };
  const Eigen::Vector4d y0(1 - e, 0, 0, std::sqrt((1 + e) / (1 - e)));
  std::vector<double> t_out;
  for (int k = 0; k <= 2000; ++k) t_out.push_back(20 * 2 * std::numbers::pi * k / 2000.0 + 0.001 * (k % 7));
  std::sort(t_out.begin(), t_out.end());
  double max_err = 0;
  const ComponentwiseScale<4> scale{1e-12, 1e-14};
  const Dop853Statistics st =
      integrate_dop853<4>(rhs, scale, 0.0, y0, t_out, [&](std::size_t, double t, const Eigen::Vector4d& y) {
        // Solve Kepler's equation M = E − e sin E (a = 1, period 2π).
        const double m = std::fmod(t, 2 * std::numbers::pi);
        double ea = m;
        for (int it = 0; it < 50; ++it) ea -= (ea - e * std::sin(ea) - m) / (1 - e * std::cos(ea));
        const double x = std::cos(ea) - e, yy = std::sqrt(1 - e * e) * std::sin(ea);
        max_err = std::max(max_err, std::hypot(y[0] - x, y[1] - yy));
      });
  EXPECT_LT(max_err, 1e-8);
  EXPECT_GT(st.accepted_steps, 100);
}

TEST(Dop853, OutputsAtStartRepeatedAndExactEnd) {
  const ComponentwiseScale<2> scale{1e-10, 1e-12};
  const std::vector<double> t_out = {0.0, 0.0, 0.5, 0.5, 3.0};
  std::vector<double> seen_t;
  std::vector<Eigen::Vector2d> seen_y;
  integrate_dop853<2>(Oscillator{}, scale, 0.0, Eigen::Vector2d(1, 0), t_out,
                      [&](std::size_t k, double t, const Eigen::Vector2d& y) {
                        EXPECT_EQ(k, seen_t.size());
                        seen_t.push_back(t);
                        seen_y.push_back(y);
                      });
  ASSERT_EQ(seen_t.size(), t_out.size());
  EXPECT_EQ(seen_y[0], Eigen::Vector2d(1, 0));
  EXPECT_EQ(seen_y[1], Eigen::Vector2d(1, 0));
  EXPECT_EQ(seen_y[2], seen_y[3]);
  EXPECT_NEAR(seen_y[4][0], std::cos(3.0), 1e-9);
  EXPECT_NEAR(seen_y[4][1], std::sin(3.0), 1e-9);
}

// Only the leading block is error-controlled: appending an unrelated, violently oscillating
// component must not change the steps or the leading solution.
TEST(Dop853, ErrorControlOnLeadingBlockOnly) {
  const std::vector<double> t_out = {1.0, 2.0, 10.0};
  const ComponentwiseScale<2> scale{1e-10, 1e-12};
  std::vector<Eigen::Vector2d> small;
  const Dop853Statistics s1 =
      integrate_dop853<2>(Oscillator{}, scale, 0.0, Eigen::Vector2d(1, 0), t_out,
                          [&](std::size_t, double, const Eigen::Vector2d& y) { small.push_back(y); });
  auto rhs3 = [](double t, const Eigen::Vector3d& y, Eigen::Vector3d& f) { f << -y[1], y[0], 1e3 * std::cos(1e3 * t); };
  std::vector<Eigen::Vector3d> big;
  const Dop853Statistics s2 =
      integrate_dop853<2>(rhs3, scale, 0.0, Eigen::Vector3d(1, 0, 0), t_out,
                          [&](std::size_t, double, const Eigen::Vector3d& y) { big.push_back(y); });
  EXPECT_EQ(s1.accepted_steps, s2.accepted_steps);
  EXPECT_EQ(s1.rejected_steps, s2.rejected_steps);
  for (std::size_t k = 0; k < t_out.size(); ++k) {
    EXPECT_EQ(small[k][0], big[k][0]);
    EXPECT_EQ(small[k][1], big[k][1]);
  }
}

TEST(Dop853, BlowUpIsANumericalError) {
  auto rhs = [](double, const Eigen::Matrix<double, 1, 1>& y, Eigen::Matrix<double, 1, 1>& f) { f[0] = y[0] * y[0]; };
  const std::vector<double> t_out = {2.0};
  const ComponentwiseScale<1> scale{1e-10, 1e-12};
  EXPECT_THROW(integrate_dop853<1>(rhs, scale, 0.0, Eigen::Matrix<double, 1, 1>(1.0), t_out,
                                   [](std::size_t, double, const Eigen::Matrix<double, 1, 1>&) {}),
               NumericalError);
}

TEST(Dop853, NonFiniteDerivativeAndTooManyStepsAreNumericalErrors) {
  const ComponentwiseScale<2> scale{1e-10, 1e-12};
  const std::vector<double> t_out = {1000.0};
  auto nan_rhs = [](double t, const Eigen::Vector2d& y, Eigen::Vector2d& f) {
    f << -y[1], y[0];
    if (t > 5) f[0] = std::numeric_limits<double>::quiet_NaN();
  };
  auto ignore = [](std::size_t, double, const Eigen::Vector2d&) {};
  EXPECT_THROW(integrate_dop853<2>(nan_rhs, scale, 0.0, Eigen::Vector2d(1, 0), t_out, ignore), NumericalError);
  Dop853Options opt;
  opt.max_steps = 50;
  EXPECT_THROW(integrate_dop853<2>(Oscillator{}, scale, 0.0, Eigen::Vector2d(1, 0), t_out, ignore, opt),
               NumericalError);
}

}  // namespace
}  // namespace magrec
