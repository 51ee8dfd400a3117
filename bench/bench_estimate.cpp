// Benchmarks of the estimation layer on the example geometry (synthetic Aist-like TLE, t1
// 2013-05-16T20:25:29Z, 214.4 min at 5-10 s, σ 817 nT, |ω| 3.7 deg/s; tests/estimate/
// example_session.hpp): the local fit from a truth-perturbed start (target ≤ 50 ms; the global
// search is in bench_global_search.cpp). Two perturbed starts: every parameter
// moved by 2 marginal σ with alternating signs, ignoring the correlations (Φ about 750 times its
// minimum: a far start), and a displacement of 1σ along each principal axis of the covariance
// ellipsoid, δ = L z with L Lᵀ = Cov and z = (±1, ...) (χ² = 14: a start as good as a previous
// fit's estimate); and the far start with a torque axis, ε held at 0 (the cost of its sensitivity
// column) or free. Times are wall-clock.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "../tests/estimate/example_session.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/io/report_json.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace {

using magrec::test::ExampleSession;

const ExampleSession& example() {
  static const ExampleSession session = magrec::test::make_example_session();
  return session;
}

// The truth moved by ±2 formal σ per free parameter (σ from the fit started at the truth).
magrec::InitialGuess perturbed_start(const ExampleSession& s) {
  const magrec::FitResult at_truth = magrec::fit(*s.model, s.h_nT, s.truth);
  Eigen::VectorXd delta(static_cast<Eigen::Index>(at_truth.free_indices.size()));
  for (std::size_t c = 0; c < at_truth.free_indices.size(); ++c) {  // the signs alternate over them
    const auto j = static_cast<std::size_t>(at_truth.free_indices[c]);
    delta[static_cast<Eigen::Index>(c)] = (c % 2 == 0 ? 2.0 : -2.0) * at_truth.sigma[j];
  }
  magrec::InitialGuess g = s.truth;
  magrec::displace_parameters(at_truth.free_indices, delta, g.state, g.parameters);
  return g;
}

// The truth displaced by δ = L z, L the Cholesky factor of the formal covariance, z = (±1, ...).
magrec::InitialGuess ellipsoid_start(const ExampleSession& s) {
  const magrec::FitResult at_truth = magrec::fit(*s.model, s.h_nT, s.truth);
  const Eigen::MatrixXd l = at_truth.covariance.llt().matrixL();
  Eigen::VectorXd z(l.rows());
  for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = i % 2 == 0 ? 1.0 : -1.0;
  magrec::InitialGuess g = s.truth;
  magrec::displace_parameters(at_truth.free_indices, l * z, g.state, g.parameters);
  return g;
}

void run_local_fit(benchmark::State& state, const magrec::InitialGuess& start, const magrec::FitOptions& options = {}) {
  const ExampleSession& s = example();
  int iterations = 0;
  for (auto _ : state) {
    const magrec::FitResult r = magrec::fit(*s.model, s.h_nT, start, options);
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.phi_nT2);
  }
  state.counters["N"] = static_cast<double>(s.times_s.size());
  state.counters["solver_iterations"] = iterations;
}

void BM_LocalFitExampleEllipsoidStart(benchmark::State& state) { run_local_fit(state, ellipsoid_start(example())); }
BENCHMARK(BM_LocalFitExampleEllipsoidStart)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LocalFitExample(benchmark::State& state) { run_local_fit(state, perturbed_start(example())); }
BENCHMARK(BM_LocalFitExample)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same with a torque axis but ε held at 0: the same fit bit for bit (ε = 0 adds nothing), with
// the 12-column variational equations instead of 11 — the cost of integrating the ε column.
void BM_LocalFitExampleTorqueColumn(benchmark::State& state) {
  magrec::FitOptions options;
  options.torque_axis = 3;
  options.fixed.by_name["epsilon"] = 0.0;
  run_local_fit(state, perturbed_start(example()), options);
}
BENCHMARK(BM_LocalFitExampleTorqueColumn)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same with ε about x3 free as well (its truth, 0, as the start): one more parameter.
void BM_LocalFitExampleTorqueFree(benchmark::State& state) {
  magrec::FitOptions options;
  options.torque_axis = 3;
  run_local_fit(state, perturbed_start(example()), options);
}
BENCHMARK(BM_LocalFitExampleTorqueFree)->Unit(benchmark::kMillisecond)->UseRealTime();

// The anchor of issue 18 item 5 (scripts/anchor-python-stack.py runs it): the bundled example
// examples/aist-2013-05-16/session/ (N = 2098), loaded as `magrec fit` loads it (t1 = the first
// measurement, the TLE nearest mid-session), fitted from the start in the JSON file named by the
// environment variable MAGREC_ANCHOR_START. The script writes that file: the truth moved by ±2
// marginal σ, alternating, as perturbed_start() above, so that the Python stack and magrec fit the
// same data from the same start. Arg 1: the fit as magrec::fit() does it, with the statistics
// at the solution (one more integration with sensitivities and the covariance); 0: without.
struct AnchorSession {
  std::shared_ptr<const magrec::SessionEnvironment> environment;
  std::unique_ptr<magrec::MeasurementModel> model;
  Eigen::Matrix3Xd h_nT;
};

const AnchorSession& anchor_session() {
  static const AnchorSession session = [] {
    const std::string dir = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16/session/";
    const magrec::MeasurementSeries m = magrec::read_measurements_csv(dir + "measurements.csv");
    const magrec::UtcInstant t1 = m.time.front();
    std::vector<double> times_s;
    for (const magrec::UtcInstant& t : m.time) times_s.push_back(t.seconds_since(t1));
    const std::vector<magrec::Tle> sets = magrec::read_tle_file(dir + "satellite.tle");
    const magrec::Tle& tle = magrec::nearest_tle(sets, t1.plus_seconds(0.5 * times_s.back()));
    AnchorSession s;
    s.environment = std::make_shared<magrec::SessionEnvironment>(magrec::Sgp4(tle), magrec::IgrfModel::igrf14(), t1,
                                                                 times_s.back());
    s.model = std::make_unique<magrec::MeasurementModel>(s.environment, times_s);
    s.h_nT = m.h_device_nT;
    return s;
  }();
  return session;
}

// The start file named by MAGREC_ANCHOR_START, or a skipped benchmark without it.
std::optional<magrec::InitialGuess> anchor_start(benchmark::State& state) {
  const char* path = std::getenv("MAGREC_ANCHOR_START");
  if (path == nullptr || *path == '\0') {
    state.SkipWithError("set MAGREC_ANCHOR_START to the start file (scripts/anchor-python-stack.py writes it)");
    return std::nullopt;
  }
  return magrec::read_initial_json(path).guess;
}

void BM_LocalFitBundledExampleAnchorStart(benchmark::State& state) {
  const std::optional<magrec::InitialGuess> start = anchor_start(state);
  if (!start) return;
  const AnchorSession& s = anchor_session();
  magrec::FitOptions options;
  options.compute_covariance = state.range(0) != 0;
  int iterations = 0;
  double phi = 0.0;
  for (auto _ : state) {
    const magrec::FitResult r = magrec::fit(*s.model, s.h_nT, *start, options);
    iterations = r.iterations;
    phi = r.phi_nT2;
    benchmark::DoNotOptimize(r.phi_nT2);
  }
  state.counters["N"] = static_cast<double>(s.h_nT.cols());
  state.counters["solver_iterations"] = iterations;
  state.counters["phi_nT2"] = phi;
}
BENCHMARK(BM_LocalFitBundledExampleAnchorStart)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

// One evaluation of the model at that start: the state alone (Arg 0: what each column of a
// finite-difference Jacobian costs) or with the 3N × 15 Jacobian from the sensitivities (Arg 1:
// what one iteration of magrec's fit costs in the model).
void BM_ModelBundledExampleAnchorStart(benchmark::State& state) {
  const std::optional<magrec::InitialGuess> start = anchor_start(state);
  if (!start) return;
  const AnchorSession& s = anchor_session();
  Eigen::Matrix3Xd h_nT;
  Eigen::MatrixXd jacobian;
  for (auto _ : state) {
    s.model->predict(start->state, start->parameters, h_nT, state.range(0) != 0 ? &jacobian : nullptr);
    benchmark::DoNotOptimize(h_nT.data());
  }
}
BENCHMARK(BM_ModelBundledExampleAnchorStart)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
