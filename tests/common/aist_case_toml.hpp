// The `magrec simulate` case of the CLI tests: the bundled example's synthetic Aist-like TLE and
// truth (λ 1.226, μ 0.306, the seed's device angles and a small dipole, |ω| 3.7 deg/s), 10 min
// sampled every 5 s from 2013-05-16T20:25:29Z, with the given noise seed and σ [nT].
#pragma once

#include <string>

namespace magrec::test {

inline std::string aist_case_toml(int seed, double sigma_nT = 30.0) {
  return R"(
[satellite]
tle_file = ")" +
         std::string(MAGREC_SOURCE_DATA_DIR) +
         R"(/../examples/aist-2013-05-16/satellite-synthetic.tle"
[session]
t1 = "2013-05-16T20:25:29Z"
span_min = 10.0
steps_s = [5.0]
seed = )" +
         std::to_string(seed) +
         R"(
[truth]
lambda = 1.226
mu = 0.306
gamma = 0.024
alpha = 0.160
beta = -0.191
p1 = 4.0e-5
p2 = -2.5e-5
p3 = 6.0e-5
omega_rad_s = [0.020, -0.035, 0.050]
quaternion = [0.502519, 0.301511, -0.703526, 0.402015]
[noise]
sigma_nT = )" +
         std::to_string(sigma_nT) + "\n";
}

}  // namespace magrec::test
