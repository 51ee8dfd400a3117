// Tests of the device matrix A = Ry(α) Rz(β) Rx(γ): orthonormality, the closed-form entries of
// docs/design.md §2.2, the independent reference matrices, and the angle derivatives by central differences.
#include <cmath>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "magrec/dynamics/device_matrix.hpp"

namespace magrec {
namespace {

TEST(DeviceMatrix, OrthonormalWithClosedFormFirstColumn) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 100; ++trial) {
    const double g = u(rng), a = u(rng), b = u(rng);
    const Eigen::Matrix3d m = device_matrix(g, a, b);
    const Eigen::Matrix3d e = m * m.transpose() - Eigen::Matrix3d::Identity();
    EXPECT_LE(e.cwiseAbs().maxCoeff(), 1e-15 * 4);
    EXPECT_NEAR(m.determinant(), 1.0, 1e-14);
    EXPECT_NEAR(m(0, 0), std::cos(a) * std::cos(b), 1e-15);
    EXPECT_NEAR(m(1, 0), std::sin(b), 1e-15);
    EXPECT_NEAR(m(2, 0), -std::sin(a) * std::cos(b), 1e-15);
  }
}

TEST(DeviceMatrix, MatchesSeedReferenceMatrices) {
  std::ifstream in(MAGREC_TEST_DATA_DIR "/dynamics/seed_model_vectors.json");
  ASSERT_TRUE(in);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_GE(j.at("device_matrix").size(), 3u);
  for (const auto& c : j.at("device_matrix")) {
    const Eigen::Matrix3d m =
        device_matrix(c.at("gamma").get<double>(), c.at("alpha").get<double>(), c.at("beta").get<double>());
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(m(r, k), c.at("A")[r][k].get<double>(), 1e-12) << r << "," << k;
  }
}

TEST(DeviceMatrix, PartialsMatchFiniteDifferences) {
  const double g = 0.024, a = 0.160, b = -0.191, d = 1e-6;
  const DeviceMatrixPartials p = device_matrix_partials(g, a, b);
  const Eigen::Matrix3d fg = (device_matrix(g + d, a, b) - device_matrix(g - d, a, b)) / (2 * d);
  const Eigen::Matrix3d fa = (device_matrix(g, a + d, b) - device_matrix(g, a - d, b)) / (2 * d);
  const Eigen::Matrix3d fb = (device_matrix(g, a, b + d) - device_matrix(g, a, b - d)) / (2 * d);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(p.d_gamma(r, k), fg(r, k), 1e-9);
      EXPECT_NEAR(p.d_alpha(r, k), fa(r, k), 1e-9);
      EXPECT_NEAR(p.d_beta(r, k), fb(r, k), 1e-9);
    }
}

}  // namespace
}  // namespace magrec
