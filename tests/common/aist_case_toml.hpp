// The `magrec simulate` case of the CLI and pipeline tests: the bundled example's synthetic
// Aist-like TLE and truth (λ 1.226, μ 0.306, the seed's device angles and a small dipole, |ω| 3.7
// deg/s) from 2013-05-16T20:25:29Z, by default 10 min sampled every 5 s with 30 nT of noise. The
// fields of AistCase change what a test needs (the session, the noise, the body and its spin).
#pragma once

#include <fmt/format.h>

#include <string>

namespace magrec::test {

struct AistCase {
  int seed = 3;
  double sigma_nT = 30.0;
  double span_min = 10.0, step_s = 5.0;
  double lambda = 1.226, mu = 0.306;
  std::string omega_rad_s = "[0.020, -0.035, 0.050]";  // TOML array, body frame
  std::string bias_nT;                                 // TOML array, or "" for the simulator's default
};

// A TOML float (always with a decimal point or an exponent: "5.0", not the integer "5").
inline std::string toml_float(double x) {
  std::string text = fmt::format("{}", x);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

inline std::string aist_case_toml(const AistCase& c) {
  return fmt::format(R"(
[satellite]
tle_file = "{}/../examples/aist-2013-05-16/satellite-synthetic.tle"
[session]
t1 = "2013-05-16T20:25:29Z"
span_min = {}
steps_s = [{}]
seed = {}
[truth]
lambda = {}
mu = {}
gamma = 0.024
alpha = 0.160
beta = -0.191
p1 = 4.0e-5
p2 = -2.5e-5
p3 = 6.0e-5
omega_rad_s = {}
quaternion = [0.502519, 0.301511, -0.703526, 0.402015]
[noise]
sigma_nT = {}
{})",
                     MAGREC_SOURCE_DATA_DIR, toml_float(c.span_min), toml_float(c.step_s), c.seed, toml_float(c.lambda),
                     toml_float(c.mu), c.omega_rad_s, toml_float(c.sigma_nT),
                     c.bias_nT.empty() ? std::string() : "bias_nT = " + c.bias_nT + "\n");
}

inline std::string aist_case_toml(int seed, double sigma_nT = 30.0) {
  AistCase c;
  c.seed = seed;
  c.sigma_nT = sigma_nT;
  return aist_case_toml(c);
}

}  // namespace magrec::test
