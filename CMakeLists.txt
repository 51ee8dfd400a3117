# magrec: reconstruction of uncontrolled satellite rotation from magnetometer data.
# One library (`magrec`, sources under src/, public headers under include/magrec/), the command-line
# program `magrec` (apps/magrec/), one GoogleTest executable per tests/<layer>/ folder, and the
# Google Benchmark executable `magrec_bench` (bench/). `cmake --install` installs the library, its
# headers, data and CLI as a CMake package (`find_package(magrec)` -> magrec::magrec) with a
# pkg-config file (docs/design.md §7).
cmake_minimum_required(VERSION 3.25)
# The one place the version is written: magrec/version.hpp, magrec-config-version.cmake and
# magrec.pc are generated from it.
project(magrec VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Tests, benchmarks and install rules default to off when magrec is another project's
# subdirectory (add_subdirectory / FetchContent), which then only gets the magrec::magrec target.
option(MAGREC_BUILD_TESTS "Build the unit tests" ${PROJECT_IS_TOP_LEVEL})
option(MAGREC_BUILD_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(MAGREC_INSTALL "Generate the install rules and package files" ${PROJECT_IS_TOP_LEVEL})
option(MAGREC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
# OpenSSL's libcrypto (Debian libssl-dev): SHA-256 of the input files recorded in report.json.
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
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

include(GNUInstallDirs)
# Installed data (IGRF coefficients) and Python files: <prefix>/share/magrec. Its absolute path is
# compiled into the library, so a program linked against an installed magrec finds the data by
# itself; $MAGREC_DATA_DIR overrides it (e.g. after moving the installed tree).
set(MAGREC_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/magrec)
set(MAGREC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/magrec)

# magrec/version.hpp, generated into the build tree (and installed).
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/magrec/version.hpp @ONLY)

# The library: every .cpp under src/, grouped by layer folder. Position-independent even when
# static, so that the Python module (a shared object) can link it.
file(GLOB_RECURSE MAGREC_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(magrec ${MAGREC_SOURCES})
add_library(magrec::magrec ALIAS magrec)
set_target_properties(magrec PROPERTIES POSITION_INDEPENDENT_CODE ON VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(magrec
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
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
  MAGREC_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/magrec")
target_link_libraries(magrec PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
                      PRIVATE Ceres::ceres tomlplusplus::tomlplusplus Boost::boost Threads::Threads
                              # Installed, the static library's users link -lerfa from the system paths.
                              $<BUILD_INTERFACE:magrec_erfa> $<INSTALL_INTERFACE:erfa>
                              $<BUILD_INTERFACE:OpenSSL::Crypto> $<INSTALL_INTERFACE:crypto>)

# The command-line program, built as build/bin/magrec.
file(GLOB MAGREC_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/magrec/*.cpp)
add_executable(magrec_cli ${MAGREC_APP_SOURCES})
set_target_properties(magrec_cli PROPERTIES OUTPUT_NAME magrec RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_compile_options(magrec_cli PRIVATE ${MAGREC_WARNINGS})
target_link_libraries(magrec_cli PRIVATE magrec CLI11::CLI11 tomlplusplus::tomlplusplus ${CMAKE_DL_LIBS})

# `magrec batch` over MPI ranks (the sessions, and the joint fit's integrations): a plugin the CLI
# loads with dlopen only when started by mpirun, so that magrec itself never needs MPI at run time. Built when Open MPI's development files
# (libopenmpi-dev) are found; without them `mpirun magrec batch` says how to get it.
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  add_library(magrec_mpi MODULE ${PROJECT_SOURCE_DIR}/apps/magrec-mpi/mpi_batch.cpp
                                ${PROJECT_SOURCE_DIR}/apps/magrec-mpi/mpi_joint.cpp)
  set_target_properties(magrec_mpi PROPERTIES OUTPUT_NAME magrec_mpi LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin
                                              CXX_VISIBILITY_PRESET hidden)
  target_compile_options(magrec_mpi PRIVATE ${MAGREC_WARNINGS})
  target_link_libraries(magrec_mpi PRIVATE magrec MPI::MPI_CXX)
  add_dependencies(magrec_cli magrec_mpi)
  set(MAGREC_HAVE_MPI ON)
else()
  message(STATUS "magrec: Open MPI not found (libopenmpi-dev): magrec batch runs on threads only")
  set(MAGREC_HAVE_MPI OFF)
endif()

if(MAGREC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MAGREC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# The Python module (python/): needs pybind11-dev and python3-dev. Not in the sanitizer tree (an
# instrumented module cannot be loaded by an uninstrumented python3).
option(MAGREC_BUILD_PYTHON "Build the Python module magrec (pybind11)" ${PROJECT_IS_TOP_LEVEL})
if(MAGREC_BUILD_PYTHON AND NOT MAGREC_SANITIZE)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The python3 the module is built for")
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG REQUIRED)
  add_subdirectory(python)
endif()
option(MAGREC_BUILD_FUZZ "Build the libFuzzer harnesses in fuzz/ (needs clang)" OFF)
if(MAGREC_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

if(MAGREC_INSTALL)
  include(CMakePackageConfigHelpers)
  install(TARGETS magrec EXPORT magrec-targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(TARGETS magrec_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  if(MAGREC_HAVE_MPI)
    install(TARGETS magrec_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/magrec)
  endif()
  install(DIRECTORY include/magrec ${PROJECT_BINARY_DIR}/include/magrec DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY data/ DESTINATION ${MAGREC_INSTALL_DATADIR})
  install(FILES python/magrec_plot.py DESTINATION ${MAGREC_INSTALL_DATADIR}/python)
  install(EXPORT magrec-targets NAMESPACE magrec:: DESTINATION ${MAGREC_INSTALL_CMAKEDIR})

  # A static libmagrec.a carries its private dependencies (Ceres, toml++, ...) into the link
  # of every user: the package file and magrec.pc then name them too.
  get_target_property(magrec_type magrec TYPE)
  if(magrec_type STREQUAL "STATIC_LIBRARY")
    set(MAGREC_STATIC_LIBRARY TRUE)
    set(MAGREC_PC_REQUIRES_PRIVATE "tomlplusplus erfa libcrypto")
    set(MAGREC_PC_LIBS_PRIVATE "-lceres -lglog -lgflags -pthread")
  else()
    set(MAGREC_STATIC_LIBRARY FALSE)
    set(MAGREC_PC_REQUIRES_PRIVATE "")
    set(MAGREC_PC_LIBS_PRIVATE "")
  endif()
  configure_package_config_file(cmake/magrec-config.cmake.in ${PROJECT_BINARY_DIR}/magrec-config.cmake
                                INSTALL_DESTINATION ${MAGREC_INSTALL_CMAKEDIR} PATH_VARS MAGREC_INSTALL_DATADIR)
  # 0.x: a minor version may break the interface, so only the same MAJOR.MINOR is compatible.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/magrec-config-version.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/magrec-config.cmake ${PROJECT_BINARY_DIR}/magrec-config-version.cmake
          DESTINATION ${MAGREC_INSTALL_CMAKEDIR})

  # magrec.pc, relocatable: its prefix is found from the .pc file's own folder.
  file(RELATIVE_PATH magrec_pc_to_prefix ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
  string(REGEX REPLACE "/$" "" magrec_pc_to_prefix "${magrec_pc_to_prefix}")
  set(MAGREC_PC_PREFIX "\${pcfiledir}/${magrec_pc_to_prefix}")
  set(MAGREC_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
  set(MAGREC_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
  set(MAGREC_PC_DATADIR "\${prefix}/${MAGREC_INSTALL_DATADIR}")
  configure_file(cmake/magrec.pc.in ${PROJECT_BINARY_DIR}/magrec.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/magrec.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
