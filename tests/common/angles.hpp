// π and the degree in radians, defined once for every test (a unity build compiles several test
// files as one translation unit, where file-local copies of the same constant would collide).
#pragma once

#include <numbers>

#include "magrec/core/angle_units.hpp"

namespace magrec::test {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDeg = kRadPerDeg;  // short name for the tests

}  // namespace magrec::test
