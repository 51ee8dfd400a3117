#!/usr/bin/env bash
# The main job on the bundled example: reconstruct the simulated Aist-like session from its
# measurements and TLE alone (no initial guess), then show how the estimates compare with the
# truth the session was simulated from. Usage: examples/run-demo.sh [path/to/magrec]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
magrec="${1:-$here/../build/bin/magrec}"
session="$here/aist-2013-05-16/session"
out="${MAGREC_DEMO_OUT:-$(cd "$here/.." && pwd)/magrec-out}"

echo "== magrec fit on the simulated Aist-like session (examples/aist-2013-05-16, SIMULATED data)"
status=0
"$magrec" fit --tle "$session/satellite.tle" --measurements "$session/measurements.csv" --out "$out" || status=$?
echo
echo "== estimates against the truth of the simulation (truth.json)"
/usr/bin/python3 - "$out/report.json" "$session/truth.json" <<'PY'
import json, sys
report, truth = (json.load(open(p)) for p in sys.argv[1:3])
def value(v): return v["value"] if isinstance(v, dict) else v
print(f"  {'param':<8}{'truth':>14}{'estimate':>14}{'sigma':>12}{'(est-truth)/sigma':>20}")
for k in ["lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"]:
    t, e = value(truth["parameters"][k]), report["parameters"][k]
    s = e["sigma"]
    z = f"{(e['value'] - t) / s:+.2f}" if s else "fixed"
    print(f"  {k:<8}{t:>14.6g}{e['value']:>14.6g}{(s or float('nan')):>12.3g}{z:>20}")
print(f"  sigma of the residuals: {report['sigma_nT']:.1f} nT (simulated noise {truth['sigma_nT']} nT)")
PY
echo "== results in $out: report.json, motion.csv, fit.png, fit.pdf, correlation.png"
exit $status
