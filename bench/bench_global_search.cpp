// Benchmarks of the global search from no prior (wall-clock, 2 and 1 threads): on the bundled
// example examples/aist-2013-05-16/session/ (simulated Aist-like session, 214 min, N = 2098,
// σ = 817 nT; target ≤ 5 s on 2 cores) and on a simulated 6-hour session sampled every 1 s at
// 30 deg/s (N = 21601, σ = 100 nT, made with the simulator as in tests/recovery/). Counters: the
// search's Φ over Φ of the fit started at the truth (1 means the global minimum was found), N.
// Units: s since t1, nT (device frame D), rad/s.
#include <benchmark/benchmark.h>

#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/global_search.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/io/report_json.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/simulate_session.hpp"

#include "../tests/recovery/random_axis_and_attitude.hpp"

namespace {

// A session ready for the search: environment, times, readings and the truth.
struct BenchSession {
  std::shared_ptr<const magrec::SessionEnvironment> environment;
  std::vector<double> times_s;
  Eigen::Matrix3Xd h_nT;
  magrec::InitialGuess truth;
};

// The bundled example, loaded as `magrec fit` does (t1 = first measurement, nearest TLE).
const BenchSession& example_session() {
  static const BenchSession session = [] {
    const std::string dir = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16/session/";
    const magrec::MeasurementSeries m = magrec::read_measurements_csv(dir + "measurements.csv");
    BenchSession s;
    const magrec::UtcInstant t1 = m.time.front();
    for (const magrec::UtcInstant& t : m.time) s.times_s.push_back(t.seconds_since(t1));
    s.h_nT = m.h_device_nT;
    const std::vector<magrec::Tle> sets = magrec::read_tle_file(dir + "satellite.tle");
    const magrec::Tle& tle = magrec::nearest_tle(sets, t1.plus_seconds(0.5 * s.times_s.back()));
    s.environment = std::make_shared<magrec::SessionEnvironment>(magrec::Sgp4(tle), magrec::IgrfModel::igrf14(), t1,
                                                                 s.times_s.back());
    s.truth = magrec::read_initial_json(dir + "truth.json").guess;
    return s;
  }();
  return session;
}

// `hours` at 1 s, |ω| = `rate_deg_s` about a random axis, ISS-like orbit, bias ~2e4 nT, σ = 100 nT.
BenchSession simulated_session(double hours, double rate_deg_s) {
  magrec::SessionCase c;
  c.tle_text =
      "1 90001U 24001A   24100.50000000  .00001000  00000-0  20000-4 0  9996\n"
      "2 90001  51.6400 200.0000 0005000  80.0000 280.0000 15.50000000    15\n";
  c.tle_source = "bench";
  c.t1 = magrec::UtcInstant::parse("2024-04-09T14:00:00Z");
  c.span_s = hours * 3600.0;
  c.steps_s = {1.0};
  c.seed = 30;
  std::mt19937_64 rng(c.seed);
  const magrec::test::AxisAndAttitude draw = magrec::test::random_axis_and_attitude(rng);
  c.initial.omega_body_rad_s = draw.unit_axis * rate_deg_s * std::numbers::pi / 180.0;
  c.initial.q_body_to_teme = draw.q_body_to_teme;
  c.truth.lambda = 1.3;
  c.truth.mu = 0.25;
  c.truth.gamma_rad = 0.03;
  c.truth.alpha_rad = -0.05;
  c.truth.beta_rad = 0.08;
  c.truth.p_seed = Eigen::Vector3d(4e-5, -3e-5, 5e-5);
  c.sigma_nT = 100.0;
  c.bias_nT = Eigen::Vector3d(2.0e4, -1.5e4, 8.0e3);
  const magrec::Tle tle = magrec::parse_tle_text(c.tle_text, c.tle_source).front();
  BenchSession s;
  s.times_s = magrec::session_sample_times(c);
  s.environment = std::make_shared<magrec::SessionEnvironment>(magrec::Sgp4(tle), magrec::IgrfModel::igrf14(), c.t1,
                                                               s.times_s.back());
  const magrec::MeasurementModel model(s.environment, s.times_s);
  s.h_nT = magrec::simulate_session(c, model).h_device_nT;
  s.truth = {c.initial, c.truth};
  return s;
}

const BenchSession& fast_long_session() {
  static const BenchSession session = simulated_session(6.0, 30.0);
  return session;
}

void run_search(benchmark::State& state, const BenchSession& s, int threads) {
  magrec::GlobalSearchOptions options;
  options.threads = threads;
  double phi = 0.0;
  for (auto _ : state) {
    const magrec::GlobalSearchResult r = magrec::global_search(
        *s.environment, s.times_s, s.h_nT, magrec::measurement_model_factory(s.environment), options);
    phi = r.phi_nT2;
  }
  const magrec::MeasurementModel model(s.environment, s.times_s);
  const double phi_truth_fit = magrec::fit(model, s.h_nT, s.truth).phi_nT2;
  state.counters["phi_over_truth_fit"] = phi / phi_truth_fit;
  state.counters["N"] = static_cast<double>(s.times_s.size());
}

void BM_GlobalSearchBundledExample(benchmark::State& state) {
  run_search(state, example_session(), static_cast<int>(state.range(0)));
}
BENCHMARK(BM_GlobalSearchBundledExample)->Arg(2)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_GlobalSearch6h1s30dps(benchmark::State& state) {
  run_search(state, fast_long_session(), static_cast<int>(state.range(0)));
}
BENCHMARK(BM_GlobalSearch6h1s30dps)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// The search's growth with the session's length (1, 2, 4, 8 h at 30 deg/s) and rate (1, 10, 30,
// 100 deg/s over 2 h), all at 1 s and on 2 threads. Args: hours, deg/s.
// scripts/plot-search-growth.py runs these and plots them.
void BM_GlobalSearchGrowth(benchmark::State& state) {
  const double hours = static_cast<double>(state.range(0)), rate = static_cast<double>(state.range(1));
  run_search(state, simulated_session(hours, rate), 2);
  state.counters["hours"] = hours;
  state.counters["rate_deg_s"] = rate;
}
BENCHMARK(BM_GlobalSearchGrowth)
    ->Args({1, 30})
    ->Args({2, 30})
    ->Args({4, 30})
    ->Args({8, 30})
    ->Args({2, 1})
    ->Args({2, 10})
    ->Args({2, 100})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace
