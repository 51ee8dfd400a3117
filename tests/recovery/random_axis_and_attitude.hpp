// The random part of a simulated session's initial state (recovery suite, global-search
// benchmark): the body-rate axis and the attitude (body to TEME), uniform, from a seeded generator.
#pragma once

#include <random>

#include <Eigen/Core>

#include "magrec/frames/rotations.hpp"

namespace magrec::test {

struct AxisAndAttitude {
  Eigen::Vector3d unit_axis;   // of the body rate (body frame)
  Quaternion4 q_body_to_teme;  // unit
};

// A uniform unit axis and a uniform attitude from a fresh standard normal distribution over `rng`.
// Every draw is its own statement, last component first: the order GCC gave the former
// unsequenced `axis(g(rng), g(rng), g(rng))`, which the recovery cases and the benchmark figures
// were made with (clang evaluated it left to right and drew other sessions).
inline AxisAndAttitude random_axis_and_attitude(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Eigen::Vector3d axis;
  for (int k = 2; k >= 0; --k) axis[k] = g(rng);
  Quaternion4 q;
  for (int k = 3; k >= 0; --k) q[k] = g(rng);
  return {axis.normalized(), q.normalized()};
}

}  // namespace magrec::test
