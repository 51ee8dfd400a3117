// IGRF-14 synthesis timing: one full degree-13 evaluation (Greenwich Cartesian in and out, and
// geodetic in, local NED out), the per-date coefficient interpolation IgrfModel::at(), and both
// together. Positions cycle through 1024 LEO points so the branch predictor sees no pattern.
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "../tests/common/random_vector.hpp"
#include "magrec/field/igrf.hpp"

namespace {
using magrec::IgrfModel;

std::vector<Eigen::Vector3d> leo_points() {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> points(1024);
  for (auto& p : points) {
    p = magrec::test::random_vector<3>(u, rng).normalized();
    p *= 6771.0 + 500.0 * std::abs(u(rng));
  }
  return points;
}

void BM_IgrfEvaluateGreenwich(benchmark::State& state) {
  const auto snap = IgrfModel::igrf14().at(2024.3);
  const auto points = leo_points();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(snap.field_greenwich_nT(points[i++ & 1023]));
  }
  state.SetLabel("degree " + std::to_string(snap.degree()));
}
BENCHMARK(BM_IgrfEvaluateGreenwich);

void BM_IgrfEvaluateGeodetic(benchmark::State& state) {
  const auto snap = IgrfModel::igrf14().at(2024.3);
  std::vector<magrec::GeodeticPoint> points;
  for (const auto& r : leo_points()) points.push_back(magrec::greenwich_to_geodetic(r));
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(snap.field_geodetic(points[i++ & 1023]));
}
BENCHMARK(BM_IgrfEvaluateGeodetic);

void BM_IgrfSnapshotAt(benchmark::State& state) {
  const IgrfModel& model = IgrfModel::igrf14();
  double year = 2024.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.at(year));
    year = year < 2029.0 ? year + 1e-6 : 2024.0;
  }
}
BENCHMARK(BM_IgrfSnapshotAt);

void BM_IgrfAtThenEvaluate(benchmark::State& state) {
  const IgrfModel& model = IgrfModel::igrf14();
  const auto points = leo_points();
  double year = 2024.0;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.at(year).field_greenwich_nT(points[i++ & 1023]));
    year = year < 2029.0 ? year + 1e-6 : 2024.0;
  }
}
BENCHMARK(BM_IgrfAtThenEvaluate);

}  // namespace
