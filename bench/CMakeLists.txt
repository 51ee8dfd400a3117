# Google Benchmark executable: every bench/*.cpp linked into `magrec_bench`.
find_package(benchmark REQUIRED)
file(GLOB MAGREC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(MAGREC_BENCH_SOURCES)
  add_executable(magrec_bench ${MAGREC_BENCH_SOURCES})
  target_compile_options(magrec_bench PRIVATE ${MAGREC_WARNINGS})
  target_include_directories(magrec_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(magrec_bench PRIVATE
    MAGREC_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    MAGREC_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  target_link_libraries(magrec_bench PRIVATE magrec benchmark::benchmark benchmark::benchmark_main)
endif()
