// The degree: conversion factors between degrees (files, options, printouts) and radians (all
// computation), defined once for the library, the program and the tests.
#pragma once

#include <numbers>

namespace magrec {

inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;

}  // namespace magrec
