// Benchmark: time per SGP4 propagate call (TEME km, km/s) for a near-earth set (ISS-like LEO),
// a deep-space non-resonant set (GPS-like), and resonant deep-space sets (Molniya 12 h, GEO 24 h)
// a few hours and a few days from epoch (the resonance integrator re-runs from epoch each call).
#include <benchmark/benchmark.h>

#include <string>

#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace {

// Element sets written for the benchmark (same shapes as tests/data/orbit/sgp4_extra.tle).
const char* const kIss[2] = {"1 90001U 98067A   24001.50000000  .00016717  00000-0  30270-3 0  9999",
                             "2 90001  51.6416 247.4627 0006703 130.5360 325.0288 15.49815330430005"};
const char* const kGps[2] = {"1 90006U 10022A   20100.50000000  .00000030  00000-0  00000-0 0  9991",
                             "2 90006  55.0000 150.0000 0100000  40.0000 320.0000  2.00560000 70003"};
const char* const kMolniya[2] = {"1 90003U 15030A   21045.12345678 -.00000050  00000-0  10000-3 0  9999",
                                 "2 90003  63.4000 300.0000 7200000 270.0000  10.0000  2.00615000 40007"};
const char* const kGeo[2] = {"1 90004U 17010A   22200.75000000 -.00000260  00000-0  00000-0 0  9999",
                             "2 90004   0.0500  85.0000 0002000 120.0000 200.0000  1.00272000 15008"};

void run(benchmark::State& state, const char* const lines[2], double t0_min) {
  const magrec::Sgp4 sgp4(magrec::parse_tle(lines[0], lines[1]));
  double t = t0_min;
  for (auto _ : state) {
    const magrec::TemeState s = sgp4.propagate_minutes(t);
    benchmark::DoNotOptimize(s);
    t += 0.01;  // vary the time a little so nothing is hoisted
    if (t > t0_min + 60.0) t = t0_min;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Sgp4NearEarth(benchmark::State& state) { run(state, kIss, 100.0); }
void BM_Sgp4DeepSpaceNonResonant(benchmark::State& state) { run(state, kGps, 100.0); }
void BM_Sgp4DeepSpace12hResonant_1h(benchmark::State& state) { run(state, kMolniya, 60.0); }
void BM_Sgp4DeepSpace12hResonant_3d(benchmark::State& state) { run(state, kMolniya, 4320.0); }
void BM_Sgp4DeepSpace24hResonant_1h(benchmark::State& state) { run(state, kGeo, 60.0); }
void BM_Sgp4DeepSpace24hResonant_3d(benchmark::State& state) { run(state, kGeo, 4320.0); }
void BM_Sgp4Initialisation(benchmark::State& state) {
  const magrec::Tle tle = magrec::parse_tle(kMolniya[0], kMolniya[1]);
  for (auto _ : state) {
    magrec::Sgp4 sgp4(tle);
    benchmark::DoNotOptimize(sgp4);
  }
}

BENCHMARK(BM_Sgp4NearEarth);
BENCHMARK(BM_Sgp4DeepSpaceNonResonant);
BENCHMARK(BM_Sgp4DeepSpace12hResonant_1h);
BENCHMARK(BM_Sgp4DeepSpace12hResonant_3d);
BENCHMARK(BM_Sgp4DeepSpace24hResonant_1h);
BENCHMARK(BM_Sgp4DeepSpace24hResonant_3d);
BENCHMARK(BM_Sgp4Initialisation);

}  // namespace
