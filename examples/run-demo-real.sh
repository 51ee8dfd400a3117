#!/usr/bin/env bash
# The real-data example: reconstruct SUCHAI-3's spin from its raw onboard magnetometer and the
# TLE alone (examples/suchai3-2023-09-04, REAL telemetry, MIT licence of SPEL), with the
# magnetometer calibration and the sun-sensor bias regressors of FIT.toml; then compare the
# reconstructed angular velocity with the onboard gyro, which the fit does not use.
# Usage: examples/run-demo-real.sh [path/to/magrec]   (env: MAGREC_DEMO_REAL_OUT)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
magrec="${1:-$here/../build/bin/magrec}"
data="$here/suchai3-2023-09-04"
out="${MAGREC_DEMO_REAL_OUT:-$(cd "$here/.." && pwd)/magrec-out-real}"

echo "== magrec fit on SUCHAI-3, 2023-09-04 (examples/suchai3-2023-09-04, REAL data)"
status=0
"$magrec" fit --config "$data/FIT.toml" --tle "$data/suchai3_tle_2023-08-29_2023-09-10.txt" \
    --measurements "$data/suchai3_20230904_mag_gyro_1hz.csv" --out "$out" || status=$?
echo "== results in $out: report.json, motion.csv, fit.png, fit.pdf, correlation.png"
exit $status
