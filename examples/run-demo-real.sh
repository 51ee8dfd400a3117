#!/usr/bin/env bash
# The real-data example (examples/suchai3-2023-09-04, REAL SUCHAI-3 telemetry, MIT licence of SPEL):
#  1. a blind fit, from the raw magnetometer and the TLE alone, of 10 minutes in sunlight, with the
#     magnetometer's scale / soft-iron matrix and the sun-sensor currents as bias regressors;
#  2. a blind fit of 30 minutes across the eclipse entry, with what a real CubeSat needs besides:
#     a constant torque about the spin axis, the eclipse step of the bias and its relaxation
#     (tau = 1800 s), a linear bias drift. No initial guess, no prior, no inertia held.
# Both compare the reconstructed angular velocity with the onboard gyro, which the fits do not use.
# Usage: examples/run-demo-real.sh [path/to/magrec]   (env: MAGREC_DEMO_REAL_OUT)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
magrec="${1:-$here/../build/bin/magrec}"
data="$here/suchai3-2023-09-04"
out="${MAGREC_DEMO_REAL_OUT:-$(cd "$here/.." && pwd)/magrec-out-real}"
inputs=(--config "$data/FIT.toml" --tle "$data/suchai3_tle_2023-08-29_2023-09-10.txt"
        --measurements "$data/suchai3_20230904_mag_gyro_1hz.csv")

echo "== 1. magrec fit, blind, 14:50-15:00 UTC (examples/suchai3-2023-09-04, REAL data)"
status=0
"$magrec" fit "${inputs[@]}" --out "$out/blind-10min" || status=$?
echo
echo "== 2. magrec fit, blind, 14:50-15:20 UTC: torque about the spin axis, eclipse step and relaxation, bias drift"
status2=0
"$magrec" fit "${inputs[@]}" --to 2023-09-04T15:20:00Z --torque-axis 2 --bias-eclipse --bias-eclipse-relax 1800 \
    --bias-drift --out "$out/blind-30min" || status2=$?
echo "== results in $out/blind-10min and $out/blind-30min: report.json, motion.csv, gyro-check.csv, fit.png"
exit $(( status > status2 ? status : status2 ))
