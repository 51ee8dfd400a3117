// Test driver for the Python cross-checks (tests/orbit/*.py): propagates the element sets of a TLE
// file with magrec's SGP4 at the requested times and prints TEME states (km, km/s).
//
// Usage: sgp4_driver FILE.tle < requests
//   each request line: `<set index (0-based)> <wgs72old|wgs72|wgs84> <i|a> <minutes since epoch>`
//   each output line:  `<index> ok x y z vx vy vz` (17 significant digits) or `<index> error <code>`.
// Checksums are not verified (the verification file has deliberately wrong ones).
#include <cstdio>
#include <exception>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: sgp4_driver FILE.tle < requests\n";
    return 2;
  }
  try {
    magrec::TleParseOptions options;
    options.verify_checksums = false;
    const std::vector<magrec::Tle> sets = magrec::read_tle_file(argv[1], options);
    std::string line;
    while (std::getline(std::cin, line)) {
      if (line.empty()) continue;
      std::istringstream fields(line);
      std::size_t index = 0;
      std::string gravity_name, mode_name;
      double minutes = 0.0;
      if (!(fields >> index >> gravity_name >> mode_name >> minutes) || index >= sets.size()) {
        std::cerr << "bad request: " << line << "\n";
        return 2;
      }
      magrec::GravityModel gravity = magrec::GravityModel::kWgs72;
      if (gravity_name == "wgs72old") gravity = magrec::GravityModel::kWgs72Old;
      else if (gravity_name == "wgs84") gravity = magrec::GravityModel::kWgs84;
      const magrec::OpsMode mode = mode_name == "a" ? magrec::OpsMode::kAfspc : magrec::OpsMode::kImproved;
      try {
        const magrec::Sgp4 sgp4(sets[index], gravity, mode);
        const magrec::TemeState s = sgp4.propagate_minutes(minutes);
        std::printf("%zu ok %.17g %.17g %.17g %.17g %.17g %.17g\n", index, s.r_km.x(), s.r_km.y(), s.r_km.z(),
                    s.v_km_s.x(), s.v_km_s.y(), s.v_km_s.z());
      } catch (const magrec::Sgp4Error& e) {
        std::printf("%zu error %d\n", index, e.code());
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "sgp4_driver: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
