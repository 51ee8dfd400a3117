# libFuzzer harnesses, one per parser (fuzz_<parser>.cpp -> executable fuzz_<parser> in bin/).
# Enabled by -DMAGREC_BUILD_FUZZ=ON, which needs clang (-DCMAKE_CXX_COMPILER=clang++). The library
# is built with ASan + UBSan and its parsers are instrumented for coverage (fuzzer-no-link), so that
# the fuzzer sees their branches and memory errors; the harnesses link libFuzzer's main.
# Run: scripts/ci-fuzz.sh.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MAGREC_BUILD_FUZZ needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(MAGREC_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_compile_options(magrec PRIVATE ${MAGREC_FUZZ_SANITIZERS})
# Coverage only in the sources the parsers run (with the headers they instantiate: toml++,
# nlohmann-json). The same tree runs the test suite under the sanitizers, and coverage on the
# dynamics and the estimator, which no harness reaches, made the global-search tests 1.6x slower.
file(GLOB MAGREC_PARSER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/core/*.cpp
     ${PROJECT_SOURCE_DIR}/src/time/*.cpp ${PROJECT_SOURCE_DIR}/src/io/*.cpp)
list(APPEND MAGREC_PARSER_SOURCES ${PROJECT_SOURCE_DIR}/src/orbit/tle.cpp
     ${PROJECT_SOURCE_DIR}/src/estimate/parameters.cpp)
set_source_files_properties(${MAGREC_PARSER_SOURCES} DIRECTORY ${PROJECT_SOURCE_DIR}
                            PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)

file(GLOB MAGREC_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source IN LISTS MAGREC_FUZZ_SOURCES)
  get_filename_component(harness ${source} NAME_WE)
  add_executable(${harness} ${source})
  set_target_properties(${harness} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  target_compile_options(${harness} PRIVATE ${MAGREC_WARNINGS} -fsanitize=fuzzer ${MAGREC_FUZZ_SANITIZERS})
  target_link_options(${harness} PRIVATE -fsanitize=fuzzer ${MAGREC_FUZZ_SANITIZERS})
  target_link_libraries(${harness} PRIVATE magrec)
  list(APPEND MAGREC_FUZZ_TARGETS ${harness})
endforeach()
add_custom_target(magrec_fuzz DEPENDS ${MAGREC_FUZZ_TARGETS})
