// Driver for tests/frames/celestial_vs_astropy.py: reads lines `ISO-UTC dut1_s` on stdin and
// prints, per line, the 9 elements (row by row) of teme_to_gcrf, the 9 of teme_to_gcrf_iau76_80,
// the Sun's apparent unit vector in GCRF and in TEME, and its distance [km], all with 17 digits.
#include <iostream>
#include <string>

#include <fmt/format.h>

#include "magrec/environment/sun_shadow.hpp"
#include "magrec/frames/teme_gcrf.hpp"

int main() {
  std::string iso;
  double dut1_s = 0.0;
  while (std::cin >> iso >> dut1_s) {
    const magrec::UtcInstant t = magrec::UtcInstant::parse(iso);
    const Eigen::Matrix3d m = magrec::teme_to_gcrf(t, dut1_s), c = magrec::teme_to_gcrf_iau76_80(t);
    const magrec::SunDirection sun = magrec::sun_direction(t, dut1_s);
    std::string line;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) line += fmt::format("{:.17g} ", m(i, j));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) line += fmt::format("{:.17g} ", c(i, j));
    for (int i = 0; i < 3; ++i) line += fmt::format("{:.17g} ", sun.unit_gcrf[i]);
    for (int i = 0; i < 3; ++i) line += fmt::format("{:.17g} ", sun.unit_teme[i]);
    fmt::print("{}{:.17g}\n", line, sun.distance_km);
  }
  return 0;
}
