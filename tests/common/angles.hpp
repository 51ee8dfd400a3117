// π and the degree in radians, defined once for every test (a unity build compiles several test
// files as one translation unit, where file-local copies of the same constant would collide).
#pragma once

#include <numbers>

namespace magrec::test {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDeg = std::numbers::pi / 180.0;  // rad per degree

}  // namespace magrec::test
