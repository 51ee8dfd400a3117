# Frames layer extras: the driver of teme_to_gcrf and the Sun's direction, and its cross-check
# against astropy (Debian's python3-astropy, offline: no IERS download; UT1 − UTC given).
add_executable(celestial_driver ${CMAKE_CURRENT_LIST_DIR}/tools/celestial_driver.cpp)
target_compile_options(celestial_driver PRIVATE ${MAGREC_WARNINGS})
target_link_libraries(celestial_driver PRIVATE magrec)
if(TARGET test_frames)
  add_dependencies(test_frames celestial_driver)
endif()

add_test(NAME frames.teme_gcrf_and_sun_vs_astropy
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/celestial_vs_astropy.py
                 --driver $<TARGET_FILE:celestial_driver>)
set_tests_properties(frames.teme_gcrf_and_sun_vs_astropy PROPERTIES LABELS "frames;environment" TIMEOUT 120)
