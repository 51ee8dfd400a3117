// Random vectors for the property tests, drawn component by component, first to last. An argument
// list such as Vector3d(u(rng), u(rng), u(rng)) is evaluated in an order the compiler chooses (GCC
// right to left, clang left to right), so the same seed would give each compiler other test points.
#pragma once

#include <Eigen/Core>

namespace magrec::test {

template <int N, class Distribution, class Engine>
Eigen::Matrix<double, N, 1> random_vector(Distribution& distribution, Engine& rng) {
  Eigen::Matrix<double, N, 1> v;
  for (int k = 0; k < N; ++k) v[k] = distribution(rng);
  return v;
}

}  // namespace magrec::test
