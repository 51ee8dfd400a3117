# A program outside the magrec tree, built against an installed magrec (find_package) by the
# package.* tests of tests/package/tests.cmake: the install's CMake package file works.
cmake_minimum_required(VERSION 3.25)
project(magrec_consumer LANGUAGES CXX)

find_package(magrec 0.1 REQUIRED)

add_executable(magrec_consumer main.cpp)
target_compile_features(magrec_consumer PRIVATE cxx_std_20)
target_link_libraries(magrec_consumer PRIVATE magrec::magrec)
