// Benchmarks of the joint fit against the number of sessions K (5, 10, 20): missions of the
// bundled example's satellite (examples/mission/case.toml: 30-min sessions at 10 s, ~175 samples
// each, σ 300 nT, 3 days apart), λ, μ, γ, α, β shared, each session started off its truth (attitude
// 1.4°, ω 3e-4, λ and μ 0.005, device angles at 0, p at 0.8 of the truth). Variants: the default
// (sparse Cholesky, 2 threads), 1 thread, 1 thread without the statistics (covariance etc.), dense QR (the O(K³) linear
// algebra the block structure avoids), and the K single-session fits from the same starts (what the joint fit costs on
// top of fitting every session alone). Counters: iterations, time per iteration and per session. Times are wall-clock.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "magrec/estimate/joint_fit.hpp"
#include "magrec/frames/rotations.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/simulate/mission.hpp"

namespace {

struct BenchMission {
  std::vector<magrec::SimulatedMissionSession> sims;
  std::vector<magrec::JointSession> sessions;
};

const BenchMission& bench_mission(int k) {
  static std::map<int, BenchMission> cache;
  auto it = cache.find(k);
  if (it != cache.end()) return it->second;
  BenchMission m;
  const magrec::MissionCase mission =
      magrec::read_mission_case(std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/mission/case.toml");
  m.sims = magrec::simulate_mission(mission, k);
  for (const magrec::SimulatedMissionSession& s : m.sims) {
    const magrec::SessionCase& c = s.plan.session_case;
    magrec::InitialGuess start{c.initial, c.truth};
    start.state.q_body_to_teme = magrec::quaternion_multiply(
        c.initial.q_body_to_teme, magrec::quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.01, 0.02)));
    start.state.omega_body_rad_s *= 1.0003;
    start.parameters.lambda += 0.005;
    start.parameters.mu -= 0.005;
    start.parameters.gamma_rad = start.parameters.alpha_rad = start.parameters.beta_rad = 0.0;
    start.parameters.p_seed *= 0.8;
    m.sessions.push_back(magrec::JointSession{
        s.plan.id, std::make_shared<magrec::MeasurementForwardModel>(*s.model), s.data.h_device_nT, start, {}, {}});
  }
  return cache.emplace(k, std::move(m)).first->second;
}

void run_joint(benchmark::State& state, magrec::JointLinearSolver solver, int threads, bool covariance = true) {
  const BenchMission& m = bench_mission(static_cast<int>(state.range(0)));
  magrec::JointFitOptions options;
  options.linear_solver = solver;
  options.threads = threads;
  options.fit.compute_covariance = covariance;
  int iterations = 0;
  for (auto _ : state) {
    const magrec::JointFitResult r = magrec::joint_fit(m.sessions, options);
    if (!r.converged) state.SkipWithError("the joint fit did not converge");
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.phi_nT2);
  }
  state.counters["iterations"] = iterations;
  state.counters["s_per_iteration"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * std::max(iterations, 1),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["s_per_session"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(state.range(0)),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_JointFit(benchmark::State& state) { run_joint(state, magrec::JointLinearSolver::kSparseNormalCholesky, 2); }
void BM_JointFit_OneThread(benchmark::State& state) {
  run_joint(state, magrec::JointLinearSolver::kSparseNormalCholesky, 1);
}
void BM_JointFit_OneThreadNoCovariance(benchmark::State& state) {
  run_joint(state, magrec::JointLinearSolver::kSparseNormalCholesky, 1, false);
}
void BM_JointFit_DenseQr(benchmark::State& state) { run_joint(state, magrec::JointLinearSolver::kDenseQr, 2); }

// The K sessions fitted one by one from the same starts (one thread, as fit() always is).
void BM_JointFit_SingleSessionFits(benchmark::State& state) {
  const BenchMission& m = bench_mission(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    for (const magrec::JointSession& s : m.sessions) {
      const magrec::FitResult r = magrec::fit(*s.model, s.h_measured_nT, s.initial);
      benchmark::DoNotOptimize(r.phi_nT2);
    }
  }
}

BENCHMARK(BM_JointFit)->Arg(5)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JointFit_OneThread)->Arg(5)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JointFit_OneThreadNoCovariance)->Arg(5)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JointFit_DenseQr)->Arg(5)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JointFit_SingleSessionFits)->Arg(5)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);

}  // namespace
