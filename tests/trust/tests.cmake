# Trust cases of issue 13 (tests/data/trust/<name>/case.toml): each simulated with `magrec
# simulate`, fitted blind and from the truth through the command line, and classified found /
# flagged / silent miss by run_trust_case.py (a silent miss fails). At most three search rounds:
# the CubeSat at 20 deg/s stays suspect through all eight default rounds (426 s on a loaded
# machine), and three say the same (since session 22 it runs two, its expect.toml: CI's time). One
# CTest test per case, label
# `trust`: `ctest -L trust`. No gtest sources here, so tests/CMakeLists.txt builds no test_trust.
file(GLOB MAGREC_TRUST_CASES LIST_DIRECTORIES true CONFIGURE_DEPENDS ${MAGREC_TEST_DATA_DIR}/trust/*)
foreach(case_dir IN LISTS MAGREC_TRUST_CASES)
  if(NOT EXISTS ${case_dir}/case.toml)
    continue()
  endif()
  get_filename_component(case_name ${case_dir} NAME)
  add_test(NAME trust.${case_name}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/run_trust_case.py
                   --magrec $<TARGET_FILE:magrec_cli> --case ${case_dir} --threads 1 --search-rounds 3
                   --work ${CMAKE_CURRENT_BINARY_DIR}/trust/${case_name})
  # The slow cases first under `ctest -j` (COST), one core each (--threads 1).
  set_tests_properties(trust.${case_name} PROPERTIES LABELS trust TIMEOUT 600 PROCESSORS 1 COST 200)
endforeach()
