# Orbit layer extras: the SGP4 driver used by the Python cross-checks, and those checks (run with
# Debian's /usr/bin/python3 and its python3-sgp4, an independent pure-Python SGP4).
add_executable(sgp4_driver ${CMAKE_CURRENT_LIST_DIR}/tools/sgp4_driver.cpp)
target_compile_options(sgp4_driver PRIVATE ${MAGREC_WARNINGS})
target_link_libraries(sgp4_driver PRIVATE magrec)
if(TARGET test_orbit)
  add_dependencies(test_orbit sgp4_driver)
endif()

add_test(NAME orbit.sgp4_vs_python_sgp4
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/sgp4_vs_python_sgp4.py
                 --driver $<TARGET_FILE:sgp4_driver> --data ${MAGREC_TEST_DATA_DIR}/orbit)
set_tests_properties(orbit.sgp4_vs_python_sgp4 PROPERTIES LABELS orbit TIMEOUT 120)
