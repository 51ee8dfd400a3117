// Benchmarks of MeasurementModel (state + all 77 sensitivities, and state only) in the test-only
// analytic environment (tests/dynamics/analytic_environment.hpp): the example-like session
// (214.4 min, 2098 samples, ~3.9 deg/s; target ≤ 10 ms with sensitivities on one core) and a
// 6-hour session at 30 deg/s sampled every second. Counters: rhs = environment evaluations
// (= right-hand-side evaluations) per integration.
#include <memory>
#include <numbers>

#include <benchmark/benchmark.h>

#include "../tests/dynamics/analytic_environment.hpp"
#include "magrec/dynamics/measurement_model.hpp"

namespace {

using namespace magrec;
constexpr double kDeg = std::numbers::pi / 180;

std::vector<double> spread_times(double span_s, int n) {
  std::vector<double> t(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) t[static_cast<std::size_t>(k)] = span_s * k / (n - 1);
  return t;
}

void run(benchmark::State& state, double span_s, int n_samples, double rate_deg_s, bool with_jacobian) {
  auto counting = std::make_shared<test::CountingEnvironment>(std::make_shared<test::AnalyticEnvironment>());
  const MeasurementModel model(counting, spread_times(span_s, n_samples));
  const RotationalState s0{Eigen::Vector3d(2.0, -3.0, 1.5).normalized() * rate_deg_s * kDeg,
                           Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized()};
  const ModelParameters p = test::seed_like_parameters();
  Eigen::Matrix3Xd h;
  Eigen::MatrixXd jac;
  counting->reset();
  for (auto _ : state) {
    model.predict(s0, p, h, with_jacobian ? &jac : nullptr);
    benchmark::DoNotOptimize(h.data());
  }
  state.counters["rhs"] = static_cast<double>(counting->count()) / static_cast<double>(state.iterations());
}

void BM_Session214min_2098_WithJacobian(benchmark::State& s) { run(s, 214.4 * 60, 2098, 3.905, true); }
void BM_Session214min_2098_StateOnly(benchmark::State& s) { run(s, 214.4 * 60, 2098, 3.905, false); }
void BM_Session6h_30degs_1s_WithJacobian(benchmark::State& s) { run(s, 6 * 3600, 6 * 3600 + 1, 30.0, true); }
void BM_Session6h_30degs_1s_StateOnly(benchmark::State& s) { run(s, 6 * 3600, 6 * 3600 + 1, 30.0, false); }

BENCHMARK(BM_Session214min_2098_WithJacobian)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Session214min_2098_StateOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Session6h_30degs_1s_WithJacobian)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Session6h_30degs_1s_StateOnly)->Unit(benchmark::kMillisecond);

}  // namespace
