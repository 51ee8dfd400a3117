// Building the session environment (SGP4 + IGRF on the 20-s grid) and one interpolated
// evaluation, for the Aist-like orbit.
#include <benchmark/benchmark.h>

#include "magrec/environment/session_environment.hpp"
#include "magrec/orbit/tle.hpp"

namespace {

magrec::Tle aist_tle() {
  return magrec::parse_tle("1 39133U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9992",
                           "2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109");
}

void BM_EnvironmentBuild6h(benchmark::State& state) {
  const magrec::Sgp4 orbit(aist_tle());
  const magrec::UtcInstant t1 = magrec::UtcInstant::parse("2013-05-16T20:25:29Z");
  for (auto _ : state) {
    magrec::SessionEnvironment env(orbit, magrec::IgrfModel::igrf14(), t1, 6 * 3600.0);
    benchmark::DoNotOptimize(&env);
  }
}
BENCHMARK(BM_EnvironmentBuild6h)->Unit(benchmark::kMillisecond);

void BM_EnvironmentEvaluate(benchmark::State& state) {
  const magrec::SessionEnvironment env(magrec::Sgp4(aist_tle()), magrec::IgrfModel::igrf14(),
                                       magrec::UtcInstant::parse("2013-05-16T20:25:29Z"), 6 * 3600.0);
  Eigen::Vector3d r, h;
  double t = 0.0;
  for (auto _ : state) {
    env.evaluate(t, r, h);
    benchmark::DoNotOptimize(h);
    t = t > 21000.0 ? 0.0 : t + 0.37;
  }
}
BENCHMARK(BM_EnvironmentEvaluate);

}  // namespace
