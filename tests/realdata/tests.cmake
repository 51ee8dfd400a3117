# Blind fits of REAL SUCHAI-3 telemetry (examples/suchai3-2023-09-04) through the command line,
# checked by run_realdata_window.py against issue 14's targets: exit 0 with a good verdict,
# sigma <= 500 nT and <= 1.5 x the noise measured from the data, the reconstructed omega within
# 0.5 deg/s RMS of the onboard gyro (not in the fit) on every axis, physical inertia ratios.
# One window, the 30 minutes across the eclipse entry (the step, its relaxation from the history
# before the window, the spin-axis torque, the bias drift), with the options of `make demo-real`:
# two search rounds since session 19, the first ending at 337.3 nT with λ at the edge of the
# inertia domain (2e-6; a steady spin does not determine it), suspect; ~5 min on one core; the other 30-min parts are in docs/validation.md. Label
# `realdata`; like the trust cases it is left out of the sanitized run (a whole blind search,
# 10-20x slower there; its code is the recovery suite's).
add_test(NAME realdata.suchai3_14h50_30min_eclipse_entry_blind
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/run_realdata_window.py
                 --magrec $<TARGET_FILE:magrec_cli> --threads 1
                 --work ${CMAKE_CURRENT_BINARY_DIR}/realdata/suchai3_14h50_30min_eclipse_entry_blind --
                 --from 2023-09-04T14:50:00Z --to 2023-09-04T15:20:00Z --torque-axis 2 --bias-eclipse
                 --bias-eclipse-relax 1800 --bias-drift)
set_tests_properties(realdata.suchai3_14h50_30min_eclipse_entry_blind PROPERTIES LABELS realdata TIMEOUT 900 PROCESSORS 1 COST 200)

# The whole 90 minutes (both shadow boundaries) with the torque ramp (--torque-rate): issue 14's
# target for it, sigma <= 1000 nT and the gyro within 0.5 deg/s RMS, is met (700 nT, ~5 min on one
# core), but the residuals stay 2.5 times the noise and correlated in time, so the fit must be
# flagged suspect (exit 4), not reported as a success. One search round (`--search-rounds 1`):
# the second, which a suspect verdict starts, ends at the same 700.4 nT (clean-clone CI, session
# 17) and cost half of the test's 598 s, the longest item of the Release suite.
add_test(NAME realdata.suchai3_90min_torque_ramp_blind
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/run_realdata_window.py
                 --magrec $<TARGET_FILE:magrec_cli> --threads 1 --expect-verdict suspect
                 --max-sigma-nT 1000 --max-ratio 3
                 --work ${CMAKE_CURRENT_BINARY_DIR}/realdata/suchai3_90min_torque_ramp_blind --
                 --from 2023-09-04T14:48:00Z --to 2023-09-04T16:18:00Z --torque-axis 2 --torque-rate
                 --bias-eclipse --bias-eclipse-relax 1800 --bias-drift --search-rounds 1)
set_tests_properties(realdata.suchai3_90min_torque_ramp_blind PROPERTIES LABELS realdata TIMEOUT 2400 PROCESSORS 1 COST 400)

# The third 30 minutes, 5 min after the eclipse exit, with the options of the first: the
# relaxation response is a decay over one time constant there, a straight line beside the drift
# (R^2 0.984), and is left out with a warning (bias_regressors.hpp); with it in the fit the search
# lost the 365-nT minimum (session 15: 882.9 nT, suspect). ~3.5 min on one core.
add_test(NAME realdata.suchai3_15h48_30min_after_exit_blind
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/run_realdata_window.py
                 --magrec $<TARGET_FILE:magrec_cli> --threads 1
                 --work ${CMAKE_CURRENT_BINARY_DIR}/realdata/suchai3_15h48_30min_after_exit_blind --
                 --from 2023-09-04T15:48:00Z --to 2023-09-04T16:18:00Z --torque-axis 2
                 --bias-eclipse --bias-eclipse-relax 1800 --bias-drift)
set_tests_properties(realdata.suchai3_15h48_30min_after_exit_blind PROPERTIES LABELS realdata TIMEOUT 900 PROCESSORS 1 COST 200)

# A shifted 30 minutes, the eclipse entry 7 min in, with the options of the first: the search's
# continuation used to jump from a 770-s window to the whole 1800 s and lose the motion (1192.9 nT,
# not converged, the gyro 2.3 deg/s RMS away, exit 1); with the step rejection
# (docs/estimation.md §4) the first round reaches 432.1 nT, good (ratio 1.49: near the verdict's
# bound, so the residuals are at the noise but only just), the gyro within 0.17 deg/s RMS. One
# search round: this tests the search, not the escalation. ~2 min on one core.
# Since session 20 (the device axes turned back, the calibration rule's refit given 5x the
# iterations) the search also ends within delta chi2 4.9 of the best at p1 = -0.021 against
# -8e-5 (443 sigma): the same sigma 432.2 nT and gyro agreement, but the dipole across this steady
# spin is not determined, and the fit says so (suspect, exit 4, "the data do not single out one
# solution"). The test requires that verdict with the motion's checks (sigma, noise ratio, gyro).
add_test(NAME realdata.suchai3_15h00_30min_step_rejection_blind
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/run_realdata_window.py
                 --magrec $<TARGET_FILE:magrec_cli> --threads 1 --expect-step-rejection --expect-verdict suspect
                 --work ${CMAKE_CURRENT_BINARY_DIR}/realdata/suchai3_15h00_30min_step_rejection_blind --
                 --from 2023-09-04T15:00:00Z --to 2023-09-04T15:30:00Z --torque-axis 2 --bias-eclipse
                 --bias-eclipse-relax 1800 --bias-drift --search-rounds 1)
set_tests_properties(realdata.suchai3_15h00_30min_step_rejection_blind PROPERTIES LABELS realdata TIMEOUT 900 PROCESSORS 1 COST 200)
