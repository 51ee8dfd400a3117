# One GoogleTest executable per layer folder (tests/<layer>/*.cpp -> test_<layer>), each test case
# registered with CTest. Python cross-checks against independent implementations are added by the
# folder's own tests.cmake, when present.
find_package(GTest REQUIRED)
include(GoogleTest)

set(MAGREC_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
file(GLOB MAGREC_TEST_LAYERS LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(layer IN LISTS MAGREC_TEST_LAYERS)
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${layer} OR layer STREQUAL "data")
    continue()
  endif()
  file(GLOB layer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*.cpp)
  if(layer_sources)
    add_executable(test_${layer} ${layer_sources})
    target_compile_options(test_${layer} PRIVATE ${MAGREC_WARNINGS})
    target_include_directories(test_${layer} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(test_${layer} PRIVATE
      MAGREC_TEST_DATA_DIR="${MAGREC_TEST_DATA_DIR}"
      MAGREC_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
      MAGREC_CLI_PATH="$<TARGET_FILE:magrec_cli>")
    target_link_libraries(test_${layer} PRIVATE magrec GTest::gtest GTest::gtest_main Ceres::ceres
                          tomlplusplus::tomlplusplus Boost::boost)
    add_dependencies(test_${layer} magrec_cli)
    # The recovery sessions first under `ctest -j` (a clean tree has no timing history to order
    # by): 20-170 s each under the sanitizers, so one started last would leave the other cores idle.
    set(cost 0)
    if(layer STREQUAL "recovery")
      set(cost 100)
    endif()
    gtest_discover_tests(test_${layer} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${layer} COST ${cost})
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/tests.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${layer}/tests.cmake)
  endif()
endforeach()

# The tree stays formatted by its .clang-format (clang-format 14, Debian's clang-format package):
# every C++ file of the repository, checked without changing it.
find_program(MAGREC_CLANG_FORMAT NAMES clang-format-14 clang-format)
if(MAGREC_CLANG_FORMAT)
  add_test(NAME style.clang_format
           COMMAND sh -c "git ls-files -z '*.cpp' '*.hpp' '*.h' | xargs -0 '${MAGREC_CLANG_FORMAT}' --dry-run -Werror"
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(style.clang_format PROPERTIES LABELS style)
endif()
