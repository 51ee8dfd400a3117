# Blind fits of REAL SUCHAI-3 telemetry (examples/suchai3-2023-09-04) through the command line,
# checked by run_realdata_window.py against issue 14's targets: exit 0 with a good verdict,
# sigma <= 500 nT and <= 1.5 x the noise measured from the data, the reconstructed omega within
# 0.5 deg/s RMS of the onboard gyro (not in the fit) on every axis, physical inertia ratios.
# One window, the 30 minutes across the eclipse entry (the step, its relaxation from the history
# before the window, the spin-axis torque, the bias drift: ~2 min on one core in Release), with
# the options of `make demo-real`; the other 30-min parts are in docs/validation.md. Label
# `realdata`; like the trust cases it is left out of the sanitized run (a whole blind search,
# 10-20x slower there; its code is the recovery suite's).
add_test(NAME realdata.suchai3_14h50_30min_eclipse_entry_blind
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/run_realdata_window.py
                 --magrec $<TARGET_FILE:magrec_cli> --threads 1
                 --work ${CMAKE_CURRENT_BINARY_DIR}/realdata/suchai3_14h50_30min_eclipse_entry_blind --
                 --from 2023-09-04T14:50:00Z --to 2023-09-04T15:20:00Z --torque-axis 2 --bias-eclipse
                 --bias-eclipse-relax 1800 --bias-drift)
set_tests_properties(realdata.suchai3_14h50_30min_eclipse_entry_blind PROPERTIES LABELS realdata TIMEOUT 900 PROCESSORS 1 COST 200)
