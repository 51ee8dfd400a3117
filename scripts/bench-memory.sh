#!/usr/bin/env bash
# A BENCHMARK, not a test: peak memory (RSS, /usr/bin/time -v) and wall time of `magrec fit` on a
# long session (docs/performance.md "Memory", issue 18 item 3): the example's motion sampled every
# 0.1 s over 333.3 min (ROWS = 200 000 by default), 300 nT, fitted from --initial truth.json and
# blind. Prints a markdown table with the machine and the load average before each run.
#
#   scripts/bench-memory.sh                # 200 000 rows: the blind fit takes minutes on 2 cores
#   ROWS=20000 scripts/bench-memory.sh     # a small run, to check the script
#
# Environment: ROWS, MAGREC (default build/bin/magrec), BLIND (default 1; 0 leaves the blind fit
# out), WORK (default: a new temporary directory, kept).
set -euo pipefail

cd "$(dirname "$0")/.."
ROWS=${ROWS:-200000}
MAGREC=$(realpath "${MAGREC:-build/bin/magrec}")
BLIND=${BLIND:-1}
WORK=${WORK:-$(mktemp -d /tmp/magrec-bench-memory.XXXXXX)}
mkdir -p "$WORK"
[ -x /usr/bin/time ] || { echo "needs /usr/bin/time (Debian package 'time')" >&2; exit 2; }

span_min=$(awk -v n="$ROWS" 'BEGIN { printf "%.4f", (n - 1) * 0.1 / 60 }')
sed -e "s|^tle_file = .*|tle_file = \"$PWD/examples/aist-2013-05-16/satellite-synthetic.tle\"|" \
  -e "s/^span_min = .*/span_min = $span_min/" -e 's/^steps_s = .*/steps_s = [0.1]/' -e '/^N = /d' \
  -e 's/^gaps = .*/gaps = 0/' -e 's/^sigma_nT = .*/sigma_nT = 300.0/' \
  examples/aist-2013-05-16/case.toml >"$WORK/case.toml"
"$MAGREC" simulate --config "$WORK/case.toml" --out "$WORK/session" >&2
rows=$(($(wc -l <"$WORK/session/measurements.csv") - 1))

ROWS_OUT=()
# run NAME ARGS...: `magrec fit` on the session under /usr/bin/time -v, one table row.
run() {
  local name=$1 load status=0
  shift
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  /usr/bin/time -v "$MAGREC" fit --measurements "$WORK/session/measurements.csv" --tle "$WORK/session/satellite.tle" \
    --no-plot --out "$WORK/$name" "$@" >"$WORK/$name.log" 2>"$WORK/$name.time" || status=$?
  # Exit 4 (a suspect verdict) still measures the work; anything else is a failure.
  if [ "$status" -ne 0 ] && [ "$status" -ne 4 ]; then
    echo "$name: exit $status (see $WORK/$name.log)" >&2
    exit 1
  fi
  local rss wall user sigma
  rss=$(awk -F': ' '/Maximum resident/ { printf "%.1f", $2 / 1024 }' "$WORK/$name.time")
  wall=$(awk -F': ' '/Elapsed \(wall/ { print $2 }' "$WORK/$name.time")
  user=$(awk -F': ' '/User time/ { print $2 }' "$WORK/$name.time")
  sigma=$(/usr/bin/python3 -c "import json,sys; print(round(json.load(open(sys.argv[1]))['sigma_nT'], 1))" \
    "$WORK/$name/report.json")
  ROWS_OUT+=("| $name | $rss | $wall | $user | $sigma | exit $status | $load |")
  echo "done: $name: $rss MB" >&2
}
run initial --initial "$WORK/session/truth.json"
if [ "$BLIND" -eq 1 ]; then run blind; fi

cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
echo
echo "Machine: $(nproc) cores, ${cpu:-unknown CPU}; $(date -u +%Y-%m-%d); $rows rows (0.1 s), \`magrec fit --no-plot\`."
echo
echo "| fit | peak RSS [MB] | wall | user [s] | σ [nT] | exit | load before |"
echo "|---|---|---|---|---|---|---|"
printf '%s\n' "${ROWS_OUT[@]}"
echo
echo "(work directory: $WORK)"
