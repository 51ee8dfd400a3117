# magrec: reconstruction of uncontrolled satellite rotation from magnetometer data.
# One library (`magrec`, sources under src/, public headers under include/magrec/), the command-line
# program `magrec` (apps/magrec/), one GoogleTest executable per tests/<layer>/ folder, and the
# Google Benchmark executable `magrec_bench` (bench/).
cmake_minimum_required(VERSION 3.25)
project(magrec VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MAGREC_BUILD_TESTS "Build the unit tests" ON)
option(MAGREC_BUILD_BENCH "Build the benchmarks" ON)
option(MAGREC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
# ERFA (Debian liberfa-dev): the IAU precession-nutation, Earth-rotation and ephemeris routines
# behind the TEME -> GCRF rotation and the Sun's position. pkg-config first, a plain search second.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(ERFA QUIET IMPORTED_TARGET erfa)
endif()
if(TARGET PkgConfig::ERFA)
  add_library(magrec_erfa ALIAS PkgConfig::ERFA)
else()
  find_path(ERFA_INCLUDE_DIR erfa.h)
  find_library(ERFA_LIBRARY erfa)
  if(NOT ERFA_INCLUDE_DIR OR NOT ERFA_LIBRARY)
    message(FATAL_ERROR "ERFA not found: install liberfa-dev (scripts/install-deps.sh)")
  endif()
  add_library(magrec_erfa UNKNOWN IMPORTED)
  set_target_properties(magrec_erfa PROPERTIES IMPORTED_LOCATION ${ERFA_LIBRARY}
                        INTERFACE_INCLUDE_DIRECTORIES ${ERFA_INCLUDE_DIR})
endif()

set(MAGREC_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
                    -Wcast-align -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion -Wformat=2)
# GCC 12 reports false -Wrestrict positives inside std::string concatenation (GCC bug 105651).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  list(APPEND MAGREC_WARNINGS -Wno-restrict)
endif()
if(MAGREC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# The library: every .cpp under src/, grouped by layer folder.
file(GLOB_RECURSE MAGREC_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(magrec ${MAGREC_SOURCES})
target_include_directories(magrec PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(magrec PRIVATE ${MAGREC_WARNINGS})
# UBSan's checks are inserted before inlining and make Eigen's small functions look too big to
# inline; ASan then instruments every one of those calls. A higher inlining threshold in the
# library restores most of the optimised code (global-search tests 1.45x faster, measured) without
# dropping a check.
if(MAGREC_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  target_compile_options(magrec PRIVATE "SHELL:-mllvm -inline-threshold=1000")
endif()
target_compile_definitions(magrec PRIVATE
  MAGREC_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  MAGREC_VERSION="${PROJECT_VERSION}")
target_link_libraries(magrec PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
                      PRIVATE Ceres::ceres tomlplusplus::tomlplusplus Boost::boost Threads::Threads magrec_erfa)

# The command-line program, built as build/bin/magrec.
file(GLOB MAGREC_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/magrec/*.cpp)
add_executable(magrec_cli ${MAGREC_APP_SOURCES})
set_target_properties(magrec_cli PROPERTIES OUTPUT_NAME magrec RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_compile_options(magrec_cli PRIVATE ${MAGREC_WARNINGS})
target_compile_definitions(magrec_cli PRIVATE MAGREC_VERSION="${PROJECT_VERSION}")
target_link_libraries(magrec_cli PRIVATE magrec CLI11::CLI11 tomlplusplus::tomlplusplus)

if(MAGREC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MAGREC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
option(MAGREC_BUILD_FUZZ "Build the libFuzzer harnesses in fuzz/ (needs clang)" OFF)
if(MAGREC_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

install(TARGETS magrec_cli RUNTIME DESTINATION bin)
install(DIRECTORY data/ DESTINATION share/magrec)
install(DIRECTORY python/ DESTINATION share/magrec/python)
