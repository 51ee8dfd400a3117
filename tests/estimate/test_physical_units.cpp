// The SI quantities of a fit (estimate/physical_units.hpp): the inertia, dipole and torque against
// Euler's equations written directly in SI (the seed-unit equations must give the same angular
// acceleration), their σ against a finite-difference Jacobian of the conversion with a random
// covariance, and the input checks (--inertia-kg-m2, the SI dipole names of --fix).
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "common/random_vector.hpp"
#include "magrec/core/error.hpp"
#include "magrec/dynamics/rotational_equations.hpp"
#include "magrec/dynamics/seed_units.hpp"
#include "magrec/estimate/physical_units.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
namespace {

// A fit result holding (λ, μ, p, ε about `axis`) with the given free parameters and covariance.
FitResult fake_fit(double lambda, double mu, const Eigen::Vector3d& p_seed, double epsilon, int axis,
                   const std::vector<int>& free_indices, const Eigen::MatrixXd& covariance) {
  FitResult f;
  f.parameters.lambda = lambda;
  f.parameters.mu = mu;
  f.parameters.p_seed = p_seed;
  f.parameters.epsilon_rad_s2 = epsilon;
  f.parameters.torque_axis = axis;
  f.free_indices = free_indices;
  f.covariance = covariance;
  f.sigma.fill(std::numeric_limits<double>::quiet_NaN());
  for (std::size_t r = 0; r < free_indices.size(); ++r) {
    f.free[static_cast<std::size_t>(free_indices[r])] = true;
    f.sigma[static_cast<std::size_t>(free_indices[r])] =
        std::sqrt(covariance(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(r)));
  }
  return f;
}

const PhysicalQuantity& find(const std::vector<PhysicalQuantity>& q, const std::string& name) {
  for (const PhysicalQuantity& x : q)
    if (x.name == name) return x;
  throw std::runtime_error("no quantity " + name);
}

// I ω' = −ω × Iω + 3μ_E/r⁵ r × I r + m × B + M e_k in SI, with I, m, M from physical_quantities(),
// against the seed-unit equations (RotationalEquations) at the same state.
TEST(PhysicalUnits, InertiaDipoleAndTorqueSatisfyEulersEquationsInSI) {
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.5, 1.5);
  constexpr double kMuSI = 3.986004418e14;  // m³/s²
  double worst = 0.0;
  for (int trial = 0; trial < 100; ++trial) {
    double i1, i2, i3;
    do {
      i1 = 0.01 * pos(rng), i2 = 0.01 * pos(rng), i3 = 0.01 * pos(rng);
    } while (i1 + i2 <= i3 || i2 + i3 <= i1 || i1 + i3 <= i2);
    const auto [lambda, mu] = inertia_ratios_of(Eigen::Vector3d(i1, i2, i3));
    const Eigen::Vector3d p = magrec::test::random_vector<3>(u, rng) * 2e-4;
    const int axis = 1 + trial % 3;
    const double epsilon_rad_s2 = 1e-6 * u(rng);
    const InertiaInput inertia = inertia_from_values({i1}, "test");  // I1 only: I2, I3 from λ, μ
    const auto q = physical_quantities(fake_fit(lambda, mu, p, epsilon_rad_s2, axis, {}, Eigen::MatrixXd()), inertia);
    const Eigen::Vector3d I(find(q, "I1").value, find(q, "I2").value, find(q, "I3").value);
    EXPECT_NEAR(I[1], i2, 1e-14) << trial;
    EXPECT_NEAR(I[2], i3, 1e-14) << trial;
    const Eigen::Vector3d m_Am2(find(q, "m1").value, find(q, "m2").value, find(q, "m3").value);
    const double torque_Nm = find(q, "torque").value;

    RotationalVector y;
    y.head<3>() = magrec::test::random_vector<3>(u, rng) * (0.05 / seed_units::kRate_rad_s);
    y.tail<4>() = magrec::test::random_vector<4>(u, rng).normalized();
    const Eigen::Vector3d x_Mm = magrec::test::random_vector<3>(u, rng).normalized() * 6.9;
    const Eigen::Vector3d h_nT = magrec::test::random_vector<3>(u, rng) * 40000.0;
    const RotationalEquations eq(lambda, mu, p, true, axis, epsilon_rad_s2 / seed_units::kAcceleration_rad_s2);
    const Eigen::Vector3d dw_si = eq.rhs(y, x_Mm, h_nT).head<3>() * 1e-6;  // rad/s²

    const Eigen::Matrix3d c = quaternion_to_matrix(y.tail<4>());
    const Eigen::Vector3d r_m = c.transpose() * x_Mm * 1e6, b_T = c.transpose() * h_nT * 1e-9;
    const Eigen::Vector3d w = y.head<3>() * seed_units::kRate_rad_s;
    const Eigen::Vector3d rhs = -w.cross(I.cwiseProduct(w)) +
                                3 * kMuSI / std::pow(r_m.norm(), 5) * r_m.cross(I.cwiseProduct(r_m)) +
                                m_Am2.cross(b_T) + torque_Nm * Eigen::Vector3d::Unit(axis - 1);
    const Eigen::Vector3d lhs = I.cwiseProduct(dw_si);
    const double scale = rhs.cwiseAbs().maxCoeff() + (m_Am2.cross(b_T)).norm();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(lhs[i], rhs[i], 1e-11 * scale) << "trial " << trial << " axis " << i;
    worst = std::max(worst, (lhs - rhs).cwiseAbs().maxCoeff() / scale);
  }
  std::cout << "[ info ] SI quantities in Euler's equations: worst relative difference " << worst << "\n";
}

// σ of every quantity = √(J C Jᵀ) with J by central differences of the conversion itself.
TEST(PhysicalUnits, SigmasAreTheCovariancePropagatedThroughTheConversion) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const std::vector<int> free = {kOmega1, kP1, kP2, kP3, kLambda, kMu, kEpsilon, kGamma};
  const auto n = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd a(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) a(i, j) = u(rng);
  const Eigen::MatrixXd covariance = 1e-6 * (a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n));
  const Eigen::Vector3d p(3e-5, -1e-5, 6e-5);
  for (int axis = 1; axis <= 3; ++axis) {
    const InertiaInput inertia = inertia_from_values({0.035}, "test");
    const FitResult fit = fake_fit(1.3, 0.2, p, -4e-7, axis, free, covariance);
    const auto q = physical_quantities(fit, inertia);
    ASSERT_EQ(q.size(), 7u);
    for (const PhysicalQuantity& x : q) {
      Eigen::VectorXd jac(n);
      for (Eigen::Index r = 0; r < n; ++r) {
        const int index = free[static_cast<std::size_t>(r)];
        const double h = 1e-7 * std::max(1e-3, std::abs(pack_parameters(RotationalState{}, fit.parameters)[index]));
        auto at = [&](double delta) {
          FitResult moved = fit;
          auto v = pack_parameters(RotationalState{}, moved.parameters);
          v[index] += delta;
          RotationalState s;
          unpack_parameters(v, s, moved.parameters);
          return find(physical_quantities(moved, inertia), x.name).value;
        };
        jac[r] = (at(h) - at(-h)) / (2 * h);
      }
      const double expected = std::sqrt(jac.dot(covariance * jac));
      if (x.given) {
        EXPECT_EQ(x.sigma, 0.0) << x.name;
      } else {
        EXPECT_NEAR(x.sigma, expected, 1e-6 * expected) << x.name << " axis " << axis;
      }
    }
  }
  // A parameter the fit could not determine (σ NaN) makes what depends on it undetermined only.
  FitResult fit = fake_fit(1.3, 0.2, p, 0.0, 0, free, covariance);
  fit.sigma[kP2] = std::numeric_limits<double>::quiet_NaN();
  const auto q = physical_quantities(fit, inertia_from_values({0.035}, "test"));
  EXPECT_TRUE(std::isnan(find(q, "m2").sigma));
  EXPECT_TRUE(std::isfinite(find(q, "m1").sigma));
  EXPECT_TRUE(std::isfinite(find(q, "I3").sigma));
  EXPECT_THROW(find(q, "torque"), std::runtime_error);  // no torque axis, no torque
  // With the whole inertia given, I2 and I3 are inputs (σ 0) and the torque about axis 2 carries ε's σ only.
  const InertiaInput full = parse_inertia_kg_m2("0.035, 0.04, 0.03", "test");
  const auto [lambda, mu] = inertia_ratios_of(full.moments_kg_m2);
  const auto qf = physical_quantities(fake_fit(lambda, mu, p, -4e-7, 2, free, covariance), full);
  EXPECT_EQ(find(qf, "I2").value, 0.04);
  EXPECT_EQ(find(qf, "I2").sigma, 0.0);
  EXPECT_NEAR(find(qf, "torque").sigma, 0.04 * std::sqrt(covariance(6, 6)), 1e-15);
}

TEST(PhysicalUnits, InertiaInputIsCheckedAndTheSIDipoleIsConverted) {
  const InertiaInput one = parse_inertia_kg_m2("0.03", "--inertia-kg-m2");
  EXPECT_FALSE(one.full);
  EXPECT_EQ(one.I1_kg_m2(), 0.03);
  const InertiaInput three = parse_inertia_kg_m2("0.03,0.04,0.02", "--inertia-kg-m2");
  EXPECT_TRUE(three.full);
  const auto [lambda, mu] = inertia_ratios_of(three.moments_kg_m2);
  EXPECT_DOUBLE_EQ(lambda, 1.5);
  EXPECT_DOUBLE_EQ(mu, (0.04 - 0.02) / 0.03);
  const Eigen::Vector3d back = principal_moments(lambda, mu) * 0.02;  // I3 = 1 scaled back to kg m²
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], three.moments_kg_m2[i], 1e-16) << i;
  for (const char* bad : {"", "0", "-0.1", "nan", "inf", "1e10", "0.03,0.04", "0.03,0.04,0.02,0.01", "0.03,0.01,0.01",
                          "0.03;0.04;0.02", "x", "+-1"}) {
    try {
      (void)parse_inertia_kg_m2(bad, "--inertia-kg-m2");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--inertia-kg-m2"), std::string::npos) << e.what();
    }
  }
  // m_i [A m²] -> p_i = m_i / (kDipoleSI I1); a bare m follows the initial value; m and p are one parameter.
  const FixedParameters fixed = FixedParameters::parse("m1=0.006,m3,beta=0.1");
  const FixedParameters model = fixed_in_model_units(fixed, one, "--fix");
  EXPECT_DOUBLE_EQ(*model.by_name.at("p1"), 0.006 / (seed_units::kDipoleSI * 0.03));
  EXPECT_FALSE(model.by_name.at("p3").has_value());
  EXPECT_EQ(*model.by_name.at("beta"), 0.1);
  EXPECT_EQ(model.by_name.count("m1"), 0u);
  EXPECT_THROW(FixedParameters::parse("m1=0.006,p1=0.2"), InputError);
  EXPECT_THROW(FixedParameters::parse("m=0.006,p2"), InputError);
  EXPECT_THROW(fixed_in_model_units(fixed, std::nullopt, "--fix"), InputError);  // A m² without I1
  RotationalState state;
  ModelParameters params;
  EXPECT_THROW(fixed.apply(state, params), InputError);  // never applied unconverted
  // The whole inertia fixes λ, μ, and refuses them fixed again.
  const FixedParameters with_full = fixed_in_model_units(FixedParameters::parse("alpha=0"), three, "--fix");
  EXPECT_EQ(*with_full.by_name.at("lambda"), lambda);
  EXPECT_EQ(*with_full.by_name.at("mu"), mu);
  for (const char* clash : {"lambda=1.5", "mu", "inertia=0.2"})
    EXPECT_THROW(fixed_in_model_units(FixedParameters::parse(clash), three, "--fix"), InputError) << clash;
  EXPECT_EQ(fixed_in_model_units(FixedParameters::parse("lambda=1.5"), one, "--fix").by_name.size(), 1u);
}

}  // namespace
}  // namespace magrec
