// An outside user of the installed magrec: one IGRF-14 value and one SGP4 state, each compared
// with an independent published reference; also checks that the data file came from the install.
// Usage: magrec_consumer <install prefix>. Exit 0 when all agree, 1 otherwise.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>

#include "magrec/core/data_path.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/version.hpp"

namespace {

int failures = 0;

void check(const char* what, double got, double expected, double tolerance, const char* unit) {
  const bool ok = std::abs(got - expected) <= tolerance;
  std::printf("%-8s %18.9f %-4s (reference %18.9f, tolerance %g) %s\n", what, got, unit, expected, tolerance,
              ok ? "ok" : "MISMATCH");
  if (!ok) ++failures;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: magrec_consumer <install prefix>\n");
    return 2;
  }
  namespace fs = std::filesystem;
  std::printf("magrec %s\n", magrec::kVersionString);

  // The IGRF table must be the installed one (not the source tree's data/).
  const fs::path table = fs::weakly_canonical(magrec::data_file(magrec::kIgrf14DataFile));
  const fs::path prefix = fs::weakly_canonical(argv[1]);
  std::printf("IGRF table %s\n", table.c_str());
  if (table.string().rfind(prefix.string(), 0) != 0) {
    std::printf("IGRF table is not under the install prefix %s: MISMATCH\n", prefix.c_str());
    ++failures;
  }

  // IGRF-14, geocentric input: tests/data/field/IGRF14_test_geocentric.txt line 20 (official
  // Fortran igrf14syn): 2027.0, r = 6480.13 km, colatitude 68.54 deg, east longitude 277.27 deg.
  // Tolerance 0.05 nT, that of tests/field/test_igrf_reference.cpp for the same file (this row
  // agrees to 0.006 nT).
  constexpr double kRad = std::numbers::pi / 180.0;
  const magrec::LocalField b = magrec::IgrfModel::igrf14().field_geocentric(
      2027.0, magrec::GeocentricSpherical{6480.13, 68.54 * kRad, 277.27 * kRad});
  check("IGRF X", b.x_nT, 24526.15584, 0.05, "nT");
  check("IGRF Y", b.y_nT, -2284.08774, 0.05, "nT");
  check("IGRF Z", b.z_nT, 29399.38466, 0.05, "nT");

  // SGP4: satellite 00005 of Vallado's SGP4-VER.TLE, 360 min after epoch (tcppver.out).
  const magrec::Tle tle =
      magrec::parse_tle("1 00005U 58002B   00179.78495062  .00000023  00000-0  28098-4 0  4753",
                        "2 00005  34.2682 348.7242 1859667 331.7664  19.3264 10.82419157413667", "SGP4-VER.TLE", 3);
  const magrec::TemeState s = magrec::Sgp4(tle).propagate_minutes(360.0);
  check("TEME x", s.r_km.x(), -7154.03120202, 1e-6, "km");
  check("TEME y", s.r_km.y(), -3783.17682504, 1e-6, "km");
  check("TEME z", s.r_km.z(), -3536.19412294, 1e-6, "km");
  check("TEME vx", s.v_km_s.x(), 4.741887409, 1e-8, "km/s");
  check("TEME vy", s.v_km_s.y(), -4.151817765, 1e-8, "km/s");
  check("TEME vz", s.v_km_s.z(), -2.093935425, 1e-8, "km/s");

  std::printf("%s\n", failures == 0 ? "all agree" : "FAILED");
  return failures == 0 ? 0 : 1;
}
